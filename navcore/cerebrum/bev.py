"""The bird's-eye-view occupancy map, built from depth and pose only.

Cells are ``cell_size`` m squares; ``grid[iy, ix]`` covers world x in
``[origin_x + ix*res, origin_x + (ix+1)*res)`` and likewise for y (rows grow
with +y, so a PNG of the grid is flipped vertically for display). Each cell
is UNKNOWN (0), FREE (1) or OCCUPIED (2), decided from hit counts:

- obstacle hits: depth points whose height lies in the obstacle band
  ``[obstacle_min_z, obstacle_max_z]``;
- free hits: depth points on the floor (``|z| < floor_band``) and cells along
  each image column's horizontal ray from the camera up to its first obstacle
  (minus a margin). This ray tracing is what marks the floor right in front of
  the robot free: a 0.88 m camera with 62 deg vertical FOV never sees the
  floor closer than 1.4 m.

A cell is occupied once it has an obstacle hit, unless free hits outnumber
its obstacle hits ``occupied_to_free_hits`` to one (depth noise at edges).

Besides free / occupied / unknown, the map keeps ``looked``: the cells that
were within ``look_range`` of the camera in a frame the detector was run on.
Depth is integrated every step, but detection only in VLM rounds, which the
cooldown spaces out; the difference (floor mapped but never looked at) is where a
target can still hide once the geometric frontiers are gone.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from navcore.cerebrum.config import MapConfig
from navcore.geometry import body_to_world, camera_to_body, pixel_rays
from navcore.types import Observation, Pose2D

UNKNOWN, FREE, OCCUPIED = 0, 1, 2


class BEVMap:
    """Free / occupied / unknown grid in the world (odometry) frame; grows as needed."""

    def __init__(self, config: MapConfig | None = None, center: tuple[float, float] = (0.0, 0.0)) -> None:
        self.cfg = config or MapConfig()
        self.res = self.cfg.cell_size
        n = int(math.ceil(self.cfg.initial_extent / self.res))
        self.origin_x = center[0] - n * self.res / 2
        self.origin_y = center[1] - n * self.res / 2
        self.grid = np.zeros((n, n), np.uint8)
        self.occ_hits = np.zeros((n, n), np.int32)
        self.free_hits = np.zeros((n, n), np.int32)
        self.visited = np.zeros((n, n), bool)
        self.looked = np.zeros((n, n), bool)  # seen within look range in a frame the detector ran on
        self._last_frame: tuple[np.ndarray, tuple[float, float]] | None = None  # flat cells, camera xy
        self.version = 0  # bumped on every change; caches key on it
        self._ray_cache: dict[tuple, np.ndarray] = {}

    # ------------------------------------------------------------ coordinates
    @property
    def shape(self) -> tuple[int, int]:
        return self.grid.shape  # (rows = y, cols = x)

    def world_to_cell(self, x, y):
        """World (x, y) -> integer (ix, iy); arrays welcome. No bounds check."""
        ix = np.floor((np.asarray(x) - self.origin_x) / self.res).astype(np.int64)
        iy = np.floor((np.asarray(y) - self.origin_y) / self.res).astype(np.int64)
        return ix, iy

    def cell_to_world(self, ix, iy):
        """Cell index -> world (x, y) of the cell centre."""
        return self.origin_x + (np.asarray(ix) + 0.5) * self.res, self.origin_y + (np.asarray(iy) + 0.5) * self.res

    def in_bounds(self, ix, iy) -> np.ndarray:
        h, w = self.shape
        return (np.asarray(ix) >= 0) & (np.asarray(ix) < w) & (np.asarray(iy) >= 0) & (np.asarray(iy) < h)

    def state_at(self, x: float, y: float) -> int:
        ix, iy = self.world_to_cell(x, y)
        if not self.in_bounds(ix, iy):
            return UNKNOWN
        return int(self.grid[iy, ix])

    # ------------------------------------------------------------ growth
    def ensure_contains(self, xmin: float, ymin: float, xmax: float, ymax: float) -> None:
        """Pad the grid so that the world box fits, with ``grow_margin`` to spare."""
        h, w = self.shape
        m = self.cfg.grow_margin
        pad_l = max(0, int(math.ceil((self.origin_x - xmin + (m if xmin < self.origin_x else 0)) / self.res)))
        pad_b = max(0, int(math.ceil((self.origin_y - ymin + (m if ymin < self.origin_y else 0)) / self.res)))
        x_end, y_end = self.origin_x + w * self.res, self.origin_y + h * self.res
        pad_r = max(0, int(math.ceil((xmax - x_end + (m if xmax >= x_end else 0)) / self.res)))
        pad_t = max(0, int(math.ceil((ymax - y_end + (m if ymax >= y_end else 0)) / self.res)))
        if not (pad_l or pad_b or pad_r or pad_t):
            return
        widths = ((pad_b, pad_t), (pad_l, pad_r))
        self.grid = np.pad(self.grid, widths)
        self.occ_hits = np.pad(self.occ_hits, widths)
        self.free_hits = np.pad(self.free_hits, widths)
        self.visited = np.pad(self.visited, widths)
        self.looked = np.pad(self.looked, widths)
        self._last_frame = None  # its flat indices belong to the old shape
        self.origin_x -= pad_l * self.res
        self.origin_y -= pad_b * self.res
        self.version += 1

    # ------------------------------------------------------------ updates
    def _rays(self, camera, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera-frame rays (z = 1) of the subsampled pixel grid; cached per camera."""
        intr = camera.intrinsics
        key = (intr, stride)
        if key not in self._ray_cache:
            vs, us = np.mgrid[0:intr.height:stride, 0:intr.width:stride]
            rays = pixel_rays(intr, us.ravel() + stride / 2, vs.ravel() + stride / 2).reshape(vs.shape + (3,))
            self._ray_cache[key] = rays
        rays = self._ray_cache[key]
        cols = (np.arange(0, intr.width, stride) + stride / 2 - intr.cx) / intr.fx
        return rays, cols, np.arange(0, self.cfg.max_depth, self.res * 0.7)

    def update(self, obs: Observation, visited_radius: float = 0.3) -> None:
        """Integrate one depth image taken at ``obs.pose``; mark the pose visited."""
        cfg = self.cfg
        s = cfg.pixel_stride
        rays, cols, ts = self._rays(obs.camera, s)
        off = s // 2
        depth = obs.depth[off::s, off::s][: rays.shape[0], : rays.shape[1]].astype(np.float64)
        valid = depth > 0
        pts_cam = rays * depth[..., None]
        pts_w = body_to_world(camera_to_body(pts_cam, obs.camera), obs.pose)
        cam_w = body_to_world(camera_to_body(np.zeros((1, 3)), obs.camera), obs.pose)[0]
        x, y, z = pts_w[..., 0], pts_w[..., 1], pts_w[..., 2]
        r = np.hypot(x - cam_w[0], y - cam_w[1])
        in_range = valid & (r <= cfg.max_depth)
        floor = in_range & (np.abs(z) < cfg.floor_band)
        obst = in_range & (z >= cfg.obstacle_min_z) & (z <= cfg.obstacle_max_z)

        # free space along each column: up to its first obstacle, or as far as it saw
        r_obs = np.where(obst, r, np.inf).min(axis=0)
        r_any = np.where(valid, r, 0.0).max(axis=0)
        cap = np.where(r_any >= cfg.max_depth, cfg.max_depth, r_any)
        extent = np.clip(np.minimum(r_obs - cfg.free_ray_margin, cap), 0.0, None)
        bearing = obs.pose.yaw - np.arctan(cols)  # column u right of centre looks to the right
        use = ts[None, :] < extent[:, None]
        tt = np.broadcast_to(ts[None, :], use.shape)[use]
        bb = np.broadcast_to(bearing[:, None], use.shape)[use]
        fx_, fy_ = cam_w[0] + tt * np.cos(bb), cam_w[1] + tt * np.sin(bb)

        ox, oy = x[obst], y[obst]
        flx, fly = x[floor], y[floor]
        all_x = np.concatenate([ox, flx, fx_, [obs.pose.x]])
        all_y = np.concatenate([oy, fly, fy_, [obs.pose.y]])
        self.ensure_contains(all_x.min(), all_y.min(), all_x.max(), all_y.max())

        h, w = self.shape
        occ_idx = self._flat(ox, oy)
        free_idx = np.concatenate([self._flat(flx, fly), self._flat(fx_, fy_)])
        free_idx = np.unique(free_idx)  # one free hit per cell per frame
        occ_idx = np.unique(occ_idx)
        self.free_hits.ravel()[free_idx] += 1
        self.occ_hits.ravel()[occ_idx] += 1
        touched = np.union1d(free_idx, occ_idx)
        self._decide(touched)
        self._last_frame = (touched, (float(cam_w[0]), float(cam_w[1])))
        self.mark_visited(obs.pose, visited_radius)
        self.version += 1

    def _flat(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        ix, iy = self.world_to_cell(xs, ys)
        ok = self.in_bounds(ix, iy)
        return iy[ok] * self.shape[1] + ix[ok]

    def _decide(self, flat_idx: np.ndarray) -> None:
        occ = self.occ_hits.ravel()[flat_idx]
        free = self.free_hits.ravel()[flat_idx]
        state = np.where(
            (occ > 0) & (free < self.cfg.occupied_to_free_hits * occ), OCCUPIED, np.where(free > 0, FREE, UNKNOWN)
        )
        self.grid.ravel()[flat_idx] = state.astype(np.uint8)

    def mark_visited(self, pose: Pose2D, radius: float = 0.3) -> None:
        ix, iy = self.world_to_cell(pose.x, pose.y)
        r = max(1, int(radius / self.res))
        if self.in_bounds(ix, iy):
            cv2.circle(self.visited.view(np.uint8), (int(ix), int(iy)), r, 1, -1)

    def _frame_near(self, look_range: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(iy, ix, x, y) of the cells the last :meth:`update` saw within ``look_range`` m of the camera."""
        if self._last_frame is None:
            e = np.zeros(0, np.int64)
            return e, e, np.zeros(0), np.zeros(0)
        flat, (cx, cy) = self._last_frame
        iy, ix = np.divmod(flat, self.shape[1])
        x, y = self.cell_to_world(ix, iy)
        keep = np.hypot(x - cx, y - cy) <= look_range
        return iy[keep], ix[keep], x[keep], y[keep]

    def frame_cells(self, look_range: float) -> tuple[np.ndarray, np.ndarray]:
        """World (x, y) centres of the cells the last :meth:`update` saw within ``look_range`` m of the camera.

        World coordinates, so that a VLM round that finishes after the grid
        grew can still mark what its frame covered (:meth:`mark_looked`).
        """
        _, _, x, y = self._frame_near(look_range)
        return x, y

    def frame_novelty(self, look_range: float) -> float:
        """Share of the last frame's cells within ``look_range`` the detector has not looked at yet (1 if none)."""
        iy, ix, _, _ = self._frame_near(look_range)
        return 1.0 - float(self.looked[iy, ix].mean()) if len(iy) else 1.0

    def mark_looked(self, xs: np.ndarray, ys: np.ndarray) -> None:
        """The detector ran on a frame that covered these world points (from :meth:`frame_cells`)."""
        if len(xs) == 0:
            return
        ix, iy = self.world_to_cell(xs, ys)
        ok = self.in_bounds(ix, iy)
        self.looked[iy[ok], ix[ok]] = True  # no version bump: traversability did not change

    def unlooked_free(self) -> np.ndarray:
        """Free cells mapped from depth but never looked at by the detector."""
        return (self.grid == FREE) & ~self.looked

    def mark_obstacle(self, x: float, y: float) -> None:
        """A bump: one obstacle hit in the cell at (x, y).

        Only one hit, so that later free rays through the cell clear it
        (``occupied_to_free_hits``) when the depth shows nothing there: a bump
        against a door frame must not close the door for good.
        """
        self.ensure_contains(x, y, x, y)
        ix, iy = self.world_to_cell(x, y)
        self.occ_hits[iy, ix] += 1
        self._decide(np.array([iy * self.shape[1] + ix]))
        self.version += 1

    # ------------------------------------------------------------ views
    def known_bbox(self, margin_cells: int = 0) -> tuple[int, int, int, int]:
        """(iy0, iy1, ix0, ix1) half-open box of the known cells, plus a margin, clipped."""
        known = self.grid != UNKNOWN
        rows = np.flatnonzero(known.any(axis=1))
        cols = np.flatnonzero(known.any(axis=0))
        h, w = self.shape
        if rows.size == 0:
            return 0, h, 0, w
        return (
            max(0, rows[0] - margin_cells), min(h, rows[-1] + 1 + margin_cells),
            max(0, cols[0] - margin_cells), min(w, cols[-1] + 1 + margin_cells),
        )

    def explored_m2(self) -> float:
        return float(np.count_nonzero(self.grid != UNKNOWN)) * self.res * self.res

    def to_png(self, crop: bool = True) -> tuple[bytes, dict]:
        """PNG of the map (grey unknown, white free, black occupied) and its placement.

        Row 0 of the PNG is the map's top (largest y), as an image viewer expects.
        Returns (png bytes, dict with origin_x, origin_y, resolution, width, height).
        """
        iy0, iy1, ix0, ix1 = self.known_bbox(margin_cells=10) if crop else (0, self.shape[0], 0, self.shape[1])
        sub = self.grid[iy0:iy1, ix0:ix1]
        lut = np.array([128, 255, 0], np.uint8)
        img = lut[sub][::-1]
        ok, buf = cv2.imencode(".png", img)
        if not ok:  # cv2 only fails on an empty image
            raise RuntimeError("could not encode the BEV map")
        meta = dict(
            origin_x=self.origin_x + ix0 * self.res, origin_y=self.origin_y + iy0 * self.res,
            resolution=self.res, width=int(ix1 - ix0), height=int(iy1 - iy0),
        )
        return buf.tobytes(), meta
