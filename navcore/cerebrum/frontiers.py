"""Traversability, Fast Marching distance fields and scored frontiers over a BEV map.

The FMM runs on a copy of the map at ``fmm_cell`` (5 cm by default, the
map's own cells) cropped to the known area plus a margin: scikit-fmm costs
~25 ms on a 300 x 300 grid and ~100 ms on 600 x 600. A 10 cm copy is about
2x faster but changes the chosen frontier too often to be the default
(``benchmarks/bench_cerebrum.py`` measures both; docs/cerebrum.md).

Frontier utility, the paper's J(f) = I(f) / (D(p_t, f) + eps) * M_vis(f):
- I(f): unknown area (m^2) within ``info_radius`` of the frontier's
  representative cell -- what a view from there could reveal;
- D: geodesic distance (m) from the robot through the traversable map
  inflated by the body;
- M_vis: 0 when the representative cell lies in the visited area (within
  ``visited_radius`` of a past pose), else 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import skfmm

from navcore.cerebrum.bev import FREE, OCCUPIED, UNKNOWN, BEVMap
from navcore.cerebrum.config import FrontierConfig


@dataclass
class Frontier:
    """One frontier segment: its representative point (world, m), size and score."""

    x: float
    y: float
    size: int  # cells at map resolution
    info_m2: float
    distance: float  # geodesic from the robot, m (inf if unreachable)
    utility: float
    coverage: bool = False  # a coverage frontier (mapped floor the detector never looked at), not unknown space


@dataclass
class TraversableGrid:
    """A coarse traversability grid cut from a BEV map (rows = y, cols = x)."""

    free: np.ndarray  # bool (h, w): the body's centre may stand here
    known_free: np.ndarray  # bool (h, w): observed free (not just unknown)
    origin_x: float
    origin_y: float
    res: float
    clearance: np.ndarray | None = None  # m from each cell to the nearest occupied cell

    def to_cell(self, x: float, y: float) -> tuple[int, int]:
        return int(math.floor((x - self.origin_x) / self.res)), int(math.floor((y - self.origin_y) / self.res))

    def to_cells(self, xs, ys) -> tuple[np.ndarray, np.ndarray]:
        return (np.floor((np.asarray(xs) - self.origin_x) / self.res).astype(np.int64),
                np.floor((np.asarray(ys) - self.origin_y) / self.res).astype(np.int64))

    def to_world(self, ix, iy):
        return self.origin_x + (np.asarray(ix) + 0.5) * self.res, self.origin_y + (np.asarray(iy) + 0.5) * self.res

    def inside(self, ix: int, iy: int) -> bool:
        return 0 <= iy < self.free.shape[0] and 0 <= ix < self.free.shape[1]

    def line_free(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """Whether the straight segment stays on free cells (sampled every half cell)."""
        n = max(2, int(math.hypot(x1 - x0, y1 - y0) / (0.5 * self.res)) + 1)
        ix, iy = self.to_cells(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
        ok = (ix >= 0) & (ix < self.free.shape[1]) & (iy >= 0) & (iy < self.free.shape[0])
        return bool(ok.all() and self.free[iy, ix].all())


def traversable_grid(
    bev: BEVMap,
    cell: float,
    inflation: float,
    unknown_traversable: bool = True,
    keep_clear: tuple[float, float] | None = None,
    margin_m: float = 2.0,
    include: list[tuple[float, float]] | None = None,
    window: float | None = None,
) -> TraversableGrid:
    """Downsample the BEV map to ``cell`` m, inflate obstacles by ``inflation`` m.

    ``keep_clear``: a world point (the robot) whose body-sized disk is never
    marked blocked by inflation -- a robot that brushed a wall must still be
    able to plan away from it. ``include``: world points the crop must contain.
    ``window``: also cut the crop to the points' bounding box plus this margin
    (m) -- a planner needs the map between the robot and its goal, not the house.
    """
    factor = max(1, int(round(cell / bev.res)))
    iy0, iy1, ix0, ix1 = bev.known_bbox(margin_cells=int(margin_m / bev.res))
    pts = list(include or []) + ([keep_clear] if keep_clear else [])
    if window is not None and pts:
        wx0, wy0 = bev.world_to_cell(min(p[0] for p in pts) - window, min(p[1] for p in pts) - window)
        wx1, wy1 = bev.world_to_cell(max(p[0] for p in pts) + window, max(p[1] for p in pts) + window)
        iy0, iy1 = max(iy0, int(wy0)), min(iy1, int(wy1) + 1)
        ix0, ix1 = max(ix0, int(wx0)), min(ix1, int(wx1) + 1)
    for px, py in pts:
        cx, cy = bev.world_to_cell(px, py)
        m = int(1.0 / bev.res)
        iy0, iy1 = max(0, min(iy0, int(cy) - m)), min(bev.shape[0], max(iy1, int(cy) + m))
        ix0, ix1 = max(0, min(ix0, int(cx) - m)), min(bev.shape[1], max(ix1, int(cx) + m))
    # align the crop to whole coarse cells
    h = (iy1 - iy0 + factor - 1) // factor * factor
    w = (ix1 - ix0 + factor - 1) // factor * factor
    sub = np.zeros((h, w), np.uint8)
    part = bev.grid[iy0:iy0 + h, ix0:ix0 + w]
    sub[: part.shape[0], : part.shape[1]] = part
    blocks = sub.reshape(h // factor, factor, w // factor, factor)
    occ = (blocks == OCCUPIED).any(axis=(1, 3))  # conservative: any occupied fine cell blocks
    known_free = (blocks == FREE).any(axis=(1, 3)) & ~occ
    unknown = (blocks == UNKNOWN).all(axis=(1, 3))
    r = inflation / (bev.res * factor)
    # distance (cells) from each cell centre to the nearest occupied cell
    clearance = cv2.distanceTransform((~occ).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    blocked = clearance <= r
    free = ~blocked & (known_free | (unknown if unknown_traversable else False))
    grid = TraversableGrid(free, known_free, bev.origin_x + ix0 * bev.res, bev.origin_y + iy0 * bev.res, bev.res * factor)
    grid.clearance = clearance * grid.res
    if keep_clear is not None:
        cx, cy = grid.to_cell(*keep_clear)
        if grid.inside(cx, cy) and blocked[cy, cx]:
            # a robot inside the inflated zone may only move to cells no closer to
            # obstacles than it is now: a way out, never a shortcut along a wall
            here = clearance[cy, cx]
            near = disk_mask(occ.shape, cx, cy, r + 1)
            grid.free |= near & (clearance >= here - 0.25) & ~occ
    return grid


def distance_field(grid: TraversableGrid, sources: np.ndarray) -> np.ndarray:
    """Geodesic distance (m) from the ``sources`` cells (bool mask) over ``grid.free``.

    Unreachable cells are ``inf``. Sources outside the free space still seed
    the front (a goal on an object) but the front only travels through free cells.
    """
    return _front_field(grid, sources)


def route_field(grid: TraversableGrid, sources: np.ndarray, inflation: float, weight: float, reach: float) -> np.ndarray:
    """Travel cost (m) from the ``sources`` cells over ``grid.free``, a metre costing ``1 + weight (1 -
    min(c, reach) / reach)^2`` with ``c`` the clearance beyond ``inflation`` (``grid.clearance``): a path down
    it keeps off the inflated obstacles where there is room, as a costmap's inflation decay does. Unreachable
    cells are ``inf``, as in :func:`distance_field` (which it is without ``grid.clearance``)."""
    if grid.clearance is None:
        return distance_field(grid, sources)
    room = np.clip((grid.clearance - inflation) / max(reach, 1e-6), 0.0, 1.0)
    return _front_field(grid, sources, 1.0 / (1.0 + weight * (1.0 - room) ** 2))


def _front_field(grid: TraversableGrid, sources: np.ndarray, speed: np.ndarray | None = None) -> np.ndarray:
    """Fast Marching from ``sources`` over ``grid.free``: distance, or travel time at ``speed`` per cell."""
    free = grid.free | sources
    if not sources.any():
        return np.full(free.shape, np.inf)
    phi = np.where(sources, -1.0, 1.0)
    masked = np.ma.MaskedArray(phi, ~free)
    try:
        if speed is None:
            d = skfmm.distance(masked, dx=grid.res)
        else:
            speed = np.where(sources, 1.0, speed)
            d = skfmm.travel_time(masked, speed, dx=grid.res)
    except ValueError:  # no zero contour reachable (all sources masked)
        return np.full(free.shape, np.inf)
    out = np.asarray(np.ma.filled(d, np.inf), dtype=np.float64)  # a plain array when nothing is masked
    out[sources] = 0.0
    out[~free] = np.inf
    # skfmm leaves cells cut off from the front at their initial phi: mark them unreachable
    if isinstance(d, np.ma.MaskedArray):
        out[np.ma.getmaskarray(d)] = np.inf
    out = np.where(out > 0, out, 0.0)
    out[~free] = np.inf
    return out


def disk_mask(shape: tuple[int, int], cx: int, cy: int, radius_cells: float) -> np.ndarray:
    m = np.zeros(shape, np.uint8)
    cv2.circle(m, (int(cx), int(cy)), max(0, int(round(radius_cells))), 1, -1)
    return m.astype(bool)


def extract_frontiers(
    bev: BEVMap,
    grid: TraversableGrid,
    robot_field: np.ndarray,
    cfg: FrontierConfig,
    use_utility: bool = True,
    blacklist: list[tuple[float, float]] | None = None,
    coverage: bool = False,
) -> list[Frontier]:
    """Frontier segments of ``bev`` scored against a distance field from the robot, best first.

    ``use_utility=False`` scores by 1 / (D + eps) alone (nearest frontier, the
    classic baseline). Unreachable and blacklisted frontiers are dropped.

    ``coverage=True`` gives the coverage frontiers instead: free cells the
    detector has looked at (``bev.looked``) bordering free cells it never
    looked at, with I(f) the unlooked free area within ``info_radius``
    (at least ``coverage_min_m2``) and no M_vis (the robot has often driven
    past them facing the other way).
    """
    iy0, iy1, ix0, ix1 = bev.known_bbox(margin_cells=2)
    g = bev.grid[iy0:iy1, ix0:ix1]
    if coverage:
        looked = bev.looked[iy0:iy1, ix0:ix1]
        free = ((g == FREE) & looked).astype(np.uint8)
        unknown = ((g == FREE) & ~looked).astype(np.uint8)  # floor only: walls seen edge-on are no area
    else:
        free = (g == FREE).astype(np.uint8)
        unknown = (g == UNKNOWN).astype(np.uint8)
    cross = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)
    frontier = free & cv2.dilate(unknown, cross)
    n, labels, stats, cents = cv2.connectedComponentsWithStats(frontier, connectivity=8)
    if n <= 1:
        return []
    # unknown area around each cell: a box filter stands in for the view's footprint
    # (outside the known box everything is unknown: pad with ones, not zeros)
    half = int(cfg.info_radius / bev.res)
    padded = np.pad(unknown.astype(np.float32), half, constant_values=0.0 if coverage else 1.0)
    info = cv2.boxFilter(padded, -1, (2 * half + 1, 2 * half + 1), normalize=False,
                         borderType=cv2.BORDER_CONSTANT)[half:-half or None, half:-half or None]
    ys, xs = np.nonzero(labels)
    lab = labels[ys, xs]
    order = np.argsort(lab, kind="stable")
    ys, xs, lab = ys[order], xs[order], lab[order]
    starts = np.searchsorted(lab, np.arange(1, n))
    ends = np.searchsorted(lab, np.arange(1, n), side="right")
    out: list[Frontier] = []
    bl = blacklist or []
    for i, (a, b) in enumerate(zip(starts, ends, strict=True), start=1):
        size = int(stats[i, cv2.CC_STAT_AREA])
        if size < cfg.min_segment_cells:
            continue
        cx, cy = cents[i]
        j = a + int(np.argmin((xs[a:b] - cx) ** 2 + (ys[a:b] - cy) ** 2))
        fx, fy = int(xs[j]) + ix0, int(ys[j]) + iy0
        wx, wy = bev.cell_to_world(fx, fy)
        wx, wy = float(wx), float(wy)
        if any(math.hypot(wx - bx, wy - by) < cfg.reached_radius * 2 for bx, by in bl):
            continue
        # geodesic distance: best over the segment's cells, read on the coarse grid
        gx, gy = grid.to_cells(*bev.cell_to_world(xs[a:b] + ix0, ys[a:b] + iy0))
        ok = (gx >= 0) & (gx < robot_field.shape[1]) & (gy >= 0) & (gy < robot_field.shape[0])
        if not ok.any():
            continue
        dseg = robot_field[gy[ok], gx[ok]]
        dist = float(robot_field[min(max(grid.to_cell(wx, wy)[1], 0), robot_field.shape[0] - 1),
                                 min(max(grid.to_cell(wx, wy)[0], 0), robot_field.shape[1] - 1)])
        if not math.isfinite(dist):
            dist = float(dseg.min()) if np.isfinite(dseg).any() else math.inf
        if not math.isfinite(dist):
            continue
        info_m2 = float(info[fy - iy0, fx - ix0]) * bev.res * bev.res
        if coverage and info_m2 < cfg.coverage_min_m2:
            continue
        m_vis = 0.0 if bev.visited[fy, fx] and not coverage else 1.0
        if use_utility:
            utility = info_m2 / (dist + cfg.eps) * m_vis
        else:
            utility = 1.0 / (dist + cfg.eps)
        if utility <= 0:
            continue
        out.append(Frontier(wx, wy, size, info_m2, dist, utility, coverage))
    out.sort(key=lambda f: -f.utility)
    return out
