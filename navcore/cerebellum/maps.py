"""Occupancy grids for training and benchmarking the local planner.

A map is a boolean grid (True = obstacle) with a cell size and the world
position of its lower-left corner. Row ``i`` is world ``y``, column ``j`` is
world ``x``: the centre of cell (i, j) is ``origin + ((j + .5) res, (i + .5) res)``.

Generators (all from one ``numpy.random.Generator``): a walled room with
random clutter, corridors carved out of solid rock, and rooms split by walls
with doorways. Their difficulty comes from a :class:`MapSpec` (the curriculum
stage) and the body width, so "narrow" means narrow for *this* body.
Real floor plans load from ROS ``map_server`` YAML + PGM (254 = free).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import skfmm
import yaml


class MapError(ValueError):
    """A map file that cannot be used (missing, unreadable, no free space)."""


@dataclass
class GridMap:
    occ: np.ndarray  # (H, W) bool, True = obstacle
    res: float  # metres per cell
    origin: tuple[float, float] = (0.0, 0.0)  # world (x, y) of the grid's lower-left corner
    name: str = ""
    edt: np.ndarray | None = None  # (H, W) metres to the nearest obstacle surface, < 0 inside

    @property
    def shape(self) -> tuple[int, int]:
        return self.occ.shape

    def ensure_edt(self) -> np.ndarray:
        if self.edt is None:
            self.edt = distance_field(self.occ, self.res)
        return self.edt

    def world_to_cell(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        j = np.floor((np.asarray(x) - self.origin[0]) / self.res).astype(np.int64)
        i = np.floor((np.asarray(y) - self.origin[1]) / self.res).astype(np.int64)
        return i, j

    def cell_to_world(self, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (self.origin[0] + (np.asarray(j) + 0.5) * self.res, self.origin[1] + (np.asarray(i) + 0.5) * self.res)


def distance_field(occ: np.ndarray, res: float) -> np.ndarray:
    """Signed distance (m) to the obstacle boundary: > 0 in free space, < 0 inside.

    OpenCV's exact Euclidean distance transform between cell centres, shifted
    by half a cell so it approximates the distance to the obstacle surface. A
    border of obstacle is implied around the grid.
    """
    import cv2

    occ = occ.copy()
    occ[0, :] = occ[-1, :] = True
    occ[:, 0] = occ[:, -1] = True
    free = (~occ).astype(np.uint8)
    d_out = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    d_in = cv2.distanceTransform(occ.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return np.where(occ, -(d_in - 0.5) * res, (d_out - 0.5) * res).astype(np.float32)


def geodesic_from(grid: GridMap, goal_ij: tuple[int, int], clearance: float) -> np.ndarray:
    """Geodesic distance (m) from a goal cell over cells with ``edt >= clearance``; inf elsewhere."""
    return _front_from(grid, goal_ij, clearance)


def route_field(grid: GridMap, goal_ij: tuple[int, int], clearance: float, weight: float, reach: float) -> np.ndarray:
    """Travel cost from a goal cell over the cells :func:`geodesic_from` allows (inf elsewhere): a metre
    costs ``1 + weight (1 - min(c, reach) / reach)^2`` metres, with ``c = edt - clearance`` the room beyond
    what the drive centre needs, so that paths descended on it keep off walls and round corners wide, as a
    costmap's inflation decay does (ROS costmap_2d, Nav2's inflation layer); ``weight`` 0 is the geodesic."""
    room = np.clip((grid.ensure_edt() - clearance) / max(reach, 1e-6), 0.0, 1.0)
    return _front_from(grid, goal_ij, clearance, 1.0 / (1.0 + weight * (1.0 - room) ** 2))


def _front_from(grid: GridMap, goal_ij: tuple[int, int], clearance: float, speed: np.ndarray | None = None) -> np.ndarray:
    """Fast Marching from a goal cell over cells with ``edt >= clearance`` (inf elsewhere): distance, or
    travel time at ``speed`` per cell."""
    blocked = grid.ensure_edt() < clearance
    blocked[goal_ij] = False
    phi = np.ones(grid.shape)
    phi[goal_ij] = -1.0
    masked = np.ma.MaskedArray(phi, blocked)
    if speed is None:
        d = skfmm.distance(masked, dx=grid.res)
    else:
        speed = speed.copy()
        speed[goal_ij] = 1.0
        d = skfmm.travel_time(masked, speed, dx=grid.res)
    out = np.asarray(np.ma.filled(d, np.inf), dtype=np.float64)
    out[goal_ij] = 0.0
    return out


_NBR = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)])


def descend_path(geo: np.ndarray, start_ij: tuple[int, int], max_cells: int = 20000) -> np.ndarray | None:
    """Cells from start to the geodesic field's zero by steepest 8-neighbour descent; None if unreachable."""
    h, w = geo.shape
    i, j = start_ij
    if not np.isfinite(geo[i, j]):
        return None
    path = [(i, j)]
    for _ in range(max_cells):
        if geo[i, j] <= 0.0:
            return np.array(path)
        ni = np.clip(i + _NBR[:, 0], 0, h - 1)
        nj = np.clip(j + _NBR[:, 1], 0, w - 1)
        vals = geo[ni, nj]
        k = int(np.argmin(vals))
        if not vals[k] < geo[i, j]:
            return np.array(path)  # flat minimum next to the goal
        i, j = int(ni[k]), int(nj[k])
        path.append((i, j))
    return None


def resample_polyline(xy: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres along a polyline (first and last kept)."""
    if len(xy) < 2:
        return xy.astype(np.float64)
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(2, int(math.ceil(s[-1] / spacing)) + 1)
    t = np.linspace(0.0, s[-1], n)
    return np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], axis=1)


# --------------------------------------------------------------------------- procedural maps


@dataclass(frozen=True)
class MapSpec:
    """How hard a procedural map is. Gaps are metres of free width beyond the body width."""

    clutter: tuple[int, int] = (0, 4)  # number of obstacles in a room
    obstacle_size: tuple[float, float] = (0.2, 0.9)  # m, side or diameter
    corridor_gap: tuple[float, float] = (0.8, 1.4)  # corridor width - body width
    door_gap: tuple[float, float] = (0.6, 1.0)  # doorway width - body width
    kinds: tuple[str, ...] = ("room",)  # which generators this stage draws from
    people: tuple[int, int] = (0, 1)  # moving obstacles when the episode is dynamic


MAP_SIZE_CELLS = 256  # 12.8 m at 0.05 m: room for 3-10 m start/goal pairs
MAP_RES = 0.05  # m; half the floor plans' 0.1 m so narrow gaps are resolved


class _Canvas:
    def __init__(self, n: int, res: float, fill: bool):
        self.occ = np.full((n, n), fill, dtype=bool)
        self.res = res
        c = (np.arange(n) + 0.5) * res
        self.xx, self.yy = np.meshgrid(c, c)

    def box(self, cx: float, cy: float, sx: float, sy: float, yaw: float, value: bool) -> None:
        c, s = math.cos(yaw), math.sin(yaw)
        dx, dy = self.xx - cx, self.yy - cy
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        self.occ[(np.abs(lx) <= sx / 2) & (np.abs(ly) <= sy / 2)] = value

    def disc(self, cx: float, cy: float, r: float, value: bool) -> None:
        self.occ[(self.xx - cx) ** 2 + (self.yy - cy) ** 2 <= r * r] = value

    def rect(self, x0: float, y0: float, x1: float, y1: float, value: bool) -> None:
        self.box((x0 + x1) / 2, (y0 + y1) / 2, abs(x1 - x0), abs(y1 - y0), 0.0, value)


WALL = 0.1  # m, wall thickness of the generated maps (typical interior wall)


def _room(rng: np.random.Generator, spec: MapSpec, body_width: float, n: int, res: float) -> _Canvas:
    cv = _Canvas(n, res, True)
    size = n * res
    wx, wy = rng.uniform(6.0, size - 0.4, size=2)
    x0, y0 = (size - wx) / 2, (size - wy) / 2
    cv.rect(x0, y0, x0 + wx, y0 + wy, False)
    _clutter(cv, rng, spec, (x0, y0, x0 + wx, y0 + wy))
    return cv


def _clutter(cv: _Canvas, rng: np.random.Generator, spec: MapSpec, bounds: tuple[float, float, float, float]) -> None:
    x0, y0, x1, y1 = bounds
    for _ in range(int(rng.integers(spec.clutter[0], spec.clutter[1] + 1))):
        a = rng.uniform(*spec.obstacle_size)
        cx, cy = rng.uniform(x0, x1), rng.uniform(y0, y1)
        if rng.random() < 0.35:
            cv.disc(cx, cy, a / 2, True)
        else:
            b = a * rng.uniform(0.3, 1.8)  # tables, shelves, sofas: not only squares
            cv.box(cx, cy, a, b, rng.uniform(0, math.pi), True)


def _corridors(rng: np.random.Generator, spec: MapSpec, body_width: float, n: int, res: float) -> _Canvas:
    """Axis-aligned corridors between random junctions, with a few small rooms on them."""
    cv = _Canvas(n, res, True)
    size = n * res
    margin = 0.6
    pts = rng.uniform(margin + 1.0, size - margin - 1.0, size=(int(rng.integers(4, 8)), 2))
    width_of = lambda: body_width + rng.uniform(*spec.corridor_gap)  # noqa: E731
    for k in range(len(pts) - 1):
        (ax, ay), (bx, by) = pts[k], pts[k + 1]
        w = width_of()
        if rng.random() < 0.5:  # L-shaped: horizontal then vertical, or the other way
            cv.rect(min(ax, bx) - w / 2, ay - w / 2, max(ax, bx) + w / 2, ay + w / 2, False)
            cv.rect(bx - w / 2, min(ay, by) - w / 2, bx + w / 2, max(ay, by) + w / 2, False)
        else:
            cv.rect(ax - w / 2, min(ay, by) - w / 2, ax + w / 2, max(ay, by) + w / 2, False)
            cv.rect(min(ax, bx) - w / 2, by - w / 2, max(ax, bx) + w / 2, by + w / 2, False)
    for _ in range(int(rng.integers(1, 4))):
        cx, cy = pts[rng.integers(len(pts))]
        rx, ry = rng.uniform(1.5, 3.5, size=2)
        cv.rect(max(margin, cx - rx / 2), max(margin, cy - ry / 2), min(size - margin, cx + rx / 2), min(size - margin, cy + ry / 2), False)
    free_bounds = (margin, margin, size - margin, size - margin)
    sparse = MapSpec(clutter=(spec.clutter[0] // 3, spec.clutter[1] // 3), obstacle_size=spec.obstacle_size)
    _clutter(cv, rng, sparse, free_bounds)
    return cv


def _doorways(rng: np.random.Generator, spec: MapSpec, body_width: float, n: int, res: float) -> _Canvas:
    """A walled area split into rooms by walls, each wall with one or two doorways."""
    cv = _Canvas(n, res, True)
    size = n * res
    wx, wy = rng.uniform(7.0, size - 0.4, size=2)
    x0, y0 = (size - wx) / 2, (size - wy) / 2
    cv.rect(x0, y0, x0 + wx, y0 + wy, False)
    vertical = rng.random() < 0.5
    n_walls = int(rng.integers(1, 4))
    span = wx if vertical else wy
    for k in range(n_walls):
        pos = (x0 if vertical else y0) + span * (k + 1) / (n_walls + 1) + rng.uniform(-0.4, 0.4)
        if vertical:
            cv.rect(pos - WALL / 2, y0, pos + WALL / 2, y0 + wy, True)
        else:
            cv.rect(x0, pos - WALL / 2, x0 + wx, pos + WALL / 2, True)
        for _ in range(int(rng.integers(1, 3))):
            d = body_width + rng.uniform(*spec.door_gap)
            along = rng.uniform(0.3 + d / 2, (wy if vertical else wx) - 0.3 - d / 2)
            if vertical:
                cv.rect(pos - WALL, y0 + along - d / 2, pos + WALL, y0 + along + d / 2, False)
            else:
                cv.rect(x0 + along - d / 2, pos - WALL, x0 + along + d / 2, pos + WALL, False)
    _clutter(cv, rng, MapSpec(clutter=(spec.clutter[0] // 2, spec.clutter[1] // 2), obstacle_size=spec.obstacle_size), (x0, y0, x0 + wx, y0 + wy))
    return cv


GENERATORS = {"room": _room, "corridor": _corridors, "doorway": _doorways}


def procedural_map(rng: np.random.Generator, spec: MapSpec, body_width: float, kind: str | None = None,
                   n: int = MAP_SIZE_CELLS, res: float = MAP_RES) -> GridMap:
    """One procedural map for a body of ``body_width`` metres at the difficulty ``spec``."""
    kind = kind or str(rng.choice(spec.kinds))
    cv = GENERATORS[kind](rng, spec, body_width, n, res)
    return GridMap(cv.occ, res, (0.0, 0.0), name=kind)


# --------------------------------------------------------------------------- ROS maps


def load_rosmap(path: str | Path, upsample: int = 2) -> GridMap:
    """A ROS ``map_server`` map (YAML + PGM). Free = pixel value above ``free_thresh`` as in
    map_server (the floor plans use 254 for navigable); everything else is an obstacle.
    ``upsample`` splits each cell so the grid matches the training cell size (0.1 -> 0.05 m)."""
    path = Path(path)
    if not path.is_file():
        raise MapError(f"map file {path} does not exist")
    try:
        meta = yaml.safe_load(path.read_text())
        image = path.parent / meta["image"]
        res = float(meta["resolution"])
        origin = meta.get("origin", [0.0, 0.0, 0.0])
    except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
        raise MapError(f"{path} is not a ROS map YAML (needs image and resolution): {exc}") from exc
    from PIL import Image

    try:
        img = np.asarray(Image.open(image).convert("L"), dtype=np.float64)
    except (OSError, ValueError) as exc:
        raise MapError(f"cannot read the map image {image}: {exc}") from exc
    if int(meta.get("negate", 0)):
        img = 255.0 - img
    occ_prob = (255.0 - img) / 255.0
    free = occ_prob < float(meta.get("free_thresh", 0.196))
    occ = np.flipud(~free)  # PGM row 0 is the top of the map (largest y)
    if upsample > 1:
        occ = np.repeat(np.repeat(occ, upsample, axis=0), upsample, axis=1)
        res = res / upsample
    pad = 4  # a closed border so rays and paths never leave the grid
    occ = np.pad(occ, pad, constant_values=True)
    if not (~occ).any():
        raise MapError(f"{path} has no free cell")
    ox, oy = float(origin[0]) - pad * res, float(origin[1]) - pad * res
    return GridMap(np.ascontiguousarray(occ), res, (ox, oy), name=path.stem)


# --------------------------------------------------------------------------- simulator houses

TRAIN_HOUSE_SEEDS = range(5000, 5040)  # never a benchmark house (house:A:B uses small seeds) nor a cerebrum eval seed


def house_grid(seed: int, res: float = MAP_RES) -> GridMap:
    """The simulator's generated house ``seed`` (walls and furniture) rasterised at ``res``."""
    from navcore.sim.generate import generate_house
    from navcore.sim.navgrid import build_occupancy

    occ = build_occupancy(generate_house(seed), res)
    return GridMap(np.pad(occ.blocked, 4, constant_values=True), res,
                   (occ.origin[0] - 4 * res, occ.origin[1] - 4 * res), name=f"house:{seed}")


def house_window(rng: np.random.Generator, house: GridMap, n: int = MAP_SIZE_CELLS, min_free: float = 0.25) -> GridMap:
    """A random n x n window of a house (walled where it leaves the house), with at least ``min_free`` floor."""
    occ = house.occ
    h, w = occ.shape
    ph, pw = max(0, n - h), max(0, n - w)
    occ = np.pad(occ, ((0, ph), (0, pw)), constant_values=True)
    h, w = occ.shape
    best = None
    for _ in range(8):
        i0, j0 = int(rng.integers(0, h - n + 1)), int(rng.integers(0, w - n + 1))
        win = occ[i0:i0 + n, j0:j0 + n]
        free = 1.0 - float(win.mean())
        if best is None or free > best[0]:
            best = (free, i0, j0)
        if free >= min_free:
            break
    _, i0, j0 = best
    origin = (house.origin[0] + j0 * house.res, house.origin[1] + i0 * house.res)
    return GridMap(occ[i0:i0 + n, j0:j0 + n].copy(), house.res, origin, name=f"{house.name}@{i0},{j0}")
