"""The 2-D occupancy grid of a scene, navigability per body size, and geodesics.

Grid layout: ``blocked[row, col]``, row along +y, col along +x; cell (0, 0)'s
lower-left corner is at ``origin`` (world metres), cells are ``resolution``
metres. (Not image-flipped: row 0 is the smallest y.)

What blocks: walls, occupancy layers, and every object part whose bottom is
below ``BLOCKING_MAX_BOTTOM`` and whose top is above ``BLOCKING_MIN_TOP`` (so a
table blocks with its whole top footprint: a robot cannot drive under it
without hitting its head, and rugs are driven over). Outside every room
polygon is blocked when the scene has rooms.

Navigable for a body: cells whose centre is at least the body's *inscribed*
radius from any blocked cell edge. That is necessary for the body to be
there at some heading (it is exactly the Habitat agent's disc test), not
sufficient for every heading of a long body; the world's footprint test
decides collisions. Geodesics run Fast Marching (scikit-fmm, second order) on
that navigable mask.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import cv2
import numpy as np
import skfmm

from navcore.sim.catalog import BLOCKING_MAX_BOTTOM, BLOCKING_MIN_TOP
from navcore.sim.scene import Scene

DEFAULT_RESOLUTION = 0.05  # m; a 0.25 m Habitat step is 5 cells, fine enough for 0.31 m wide bodies


@dataclass
class OccupancyGrid:
    blocked: np.ndarray  # bool (rows, cols)
    origin: tuple[float, float]  # world (x, y) of cell (0, 0)'s corner
    resolution: float
    _free_dist: np.ndarray | None = field(default=None, repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        return self.blocked.shape

    def world_to_cell(self, x, y):
        """World metres -> (row, col) integer cell indices (may be out of range)."""
        col = np.floor((np.asarray(x) - self.origin[0]) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y) - self.origin[1]) / self.resolution).astype(np.int64)
        return row, col

    def cell_center(self, row, col):
        return (self.origin[0] + (np.asarray(col) + 0.5) * self.resolution,
                self.origin[1] + (np.asarray(row) + 0.5) * self.resolution)

    def is_blocked(self, x, y) -> np.ndarray:
        """Blocked (or off the grid) at world points."""
        row, col = self.world_to_cell(x, y)
        h, w = self.blocked.shape
        inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
        out = np.ones(np.shape(row), bool)
        out[inside] = self.blocked[row[inside], col[inside]]
        return out

    def clearance(self) -> np.ndarray:
        """Metres from each cell centre to the nearest blocked cell's edge (0 inside obstacles)."""
        if self._free_dist is None:
            free = np.pad((~self.blocked).astype(np.uint8), 1)  # the border counts as blocked
            d = cv2.distanceTransform(free, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)[1:-1, 1:-1]
            self._free_dist = np.maximum(d * self.resolution - self.resolution / 2, 0.0).astype(np.float32)
        return self._free_dist


def _fill_rect(blocked: np.ndarray, origin, res: float, cx: float, cy: float, sx: float, sy: float, yaw: float, value: bool) -> None:
    c, s = math.cos(yaw), math.sin(yaw)
    pts = []
    for dx, dy in ((-sx / 2, -sy / 2), (sx / 2, -sy / 2), (sx / 2, sy / 2), (-sx / 2, sy / 2)):
        pts.append(((cx + c * dx - s * dy - origin[0]) / res - 0.5, (cy + s * dx + c * dy - origin[1]) / res - 0.5))
    fill_poly(blocked, pts, value)


def fill_poly(blocked: np.ndarray, pts_cells, value: bool) -> None:
    """Fill cells whose centres fall inside a polygon given in cell coordinates (col, row)."""
    shift = 4
    arr = np.round(np.asarray(pts_cells, np.float64) * (1 << shift)).astype(np.int32)
    mask = np.zeros(blocked.shape, np.uint8)
    cv2.fillPoly(mask, [arr], 1, lineType=cv2.LINE_8, shift=shift)
    blocked[mask.astype(bool)] = value


def build_occupancy(scene: Scene, resolution: float = DEFAULT_RESOLUTION) -> OccupancyGrid:
    xmin, ymin, xmax, ymax = scene.bounds
    cols = int(math.ceil((xmax - xmin) / resolution))
    rows = int(math.ceil((ymax - ymin) / resolution))
    origin = (xmin, ymin)
    if scene.rooms and scene.occupancy is None:  # rooms are the floor; with an occupancy layer they only label it
        blocked = np.ones((rows, cols), bool)
        for r in scene.rooms:
            fill_poly(blocked, [((x - xmin) / resolution - 0.5, (y - ymin) / resolution - 0.5) for x, y in r.polygon], False)
    else:
        blocked = np.zeros((rows, cols), bool)
    if scene.occupancy is not None:
        layer = scene.occupancy
        lr, lc = layer.shape
        layer_blocked = np.frombuffer("".join(layer.rows).encode(), np.uint8).reshape(lr, lc) == ord("1")
        ys, xs = np.mgrid[0:rows, 0:cols]
        cx = xmin + (xs + 0.5) * resolution
        cy = ymin + (ys + 0.5) * resolution
        li = np.floor((cy - layer.origin[1]) / layer.resolution).astype(np.int64)
        lj = np.floor((cx - layer.origin[0]) / layer.resolution).astype(np.int64)
        inside = (li >= 0) & (li < lr) & (lj >= 0) & (lj < lc)
        sampled = np.ones((rows, cols), bool)
        sampled[inside] = layer_blocked[li[inside], lj[inside]]
        blocked |= sampled
    for w in scene.walls:
        (ax, ay), (bx, by) = w.a, w.b
        length = math.hypot(bx - ax, by - ay)
        _fill_rect(blocked, origin, resolution, (ax + bx) / 2, (ay + by) / 2, length, w.thickness, math.atan2(by - ay, bx - ax), True)
    for o in scene.objects:
        parts = o.parts
        if parts:
            for p in parts:
                bottom, top = p.center[2] - p.size[2] / 2, p.center[2] + p.size[2] / 2
                if bottom < BLOCKING_MAX_BOTTOM and top > BLOCKING_MIN_TOP:
                    _fill_rect(blocked, origin, resolution, p.center[0], p.center[1], p.size[0], p.size[1], p.yaw, True)
        else:
            bottom, top = o.position[2] - o.size[2] / 2, o.position[2] + o.size[2] / 2
            if bottom < BLOCKING_MAX_BOTTOM and top > BLOCKING_MIN_TOP:
                _fill_rect(blocked, origin, resolution, o.position[0], o.position[1], o.size[0], o.size[1], o.yaw, True)
    return OccupancyGrid(blocked, origin, resolution)


class NavGrid:
    """Navigable cells for one body radius, the main connected floor, and FMM geodesics."""

    def __init__(self, occupancy: OccupancyGrid, radius: float, cache_size: int = 16) -> None:
        self.occupancy = occupancy
        self.radius = float(radius)
        self.navigable = ~occupancy.blocked & (occupancy.clearance() >= self.radius)
        n, labels = cv2.connectedComponents(self.navigable.astype(np.uint8), connectivity=8)
        self.labels = labels
        sizes = np.bincount(labels.ravel(), minlength=max(n, 2))
        sizes[0] = 0
        self.main_label = int(np.argmax(sizes)) if n > 1 else 0
        self._cells = np.argwhere(self.navigable)
        self._main_cells = np.argwhere(labels == self.main_label) if self.main_label else np.zeros((0, 2), np.int64)
        self._fields: OrderedDict[tuple, np.ndarray] = OrderedDict()
        self._cache_size = cache_size

    # ---------------------------------------------------------------- queries
    def is_navigable(self, x: float, y: float) -> bool:
        row, col = self.occupancy.world_to_cell(x, y)
        h, w = self.navigable.shape
        return bool(0 <= row < h and 0 <= col < w and self.navigable[row, col])

    def snap(self, x: float, y: float, max_dist: float = 0.5) -> tuple[int, int] | None:
        """Nearest navigable cell (row, col) within ``max_dist`` m, or None."""
        row, col = self.occupancy.world_to_cell(x, y)
        h, w = self.navigable.shape
        if 0 <= row < h and 0 <= col < w and self.navigable[row, col]:
            return int(row), int(col)
        if not len(self._cells):
            return None
        d2 = (self._cells[:, 0] - row) ** 2 + (self._cells[:, 1] - col) ** 2
        k = int(np.argmin(d2))
        if math.sqrt(d2[k]) * self.occupancy.resolution > max_dist:
            return None
        return int(self._cells[k, 0]), int(self._cells[k, 1])

    def sample(self, rng: np.random.Generator, main_only: bool = True) -> tuple[float, float]:
        cells = self._main_cells if main_only else self._cells
        if not len(cells):
            raise ValueError("the scene has no navigable floor for this body")
        r, c = cells[int(rng.integers(len(cells)))]
        x, y = self.occupancy.cell_center(r, c)
        return float(x), float(y)

    # ---------------------------------------------------------------- geodesics
    def field(self, sources: list[tuple[int, int]]) -> np.ndarray:
        """Geodesic distance (m) from every cell to the nearest source cell; inf where unreachable."""
        key = tuple(sorted(set(sources)))
        cached = self._fields.get(key)
        if cached is not None:
            self._fields.move_to_end(key)
            return cached
        res = self.occupancy.resolution
        out = np.full(self.navigable.shape, np.inf, np.float32)
        if key:
            phi = np.ones(self.navigable.shape, np.float64)
            rows, cols = np.array(key).T
            phi[rows, cols] = -1.0
            masked = np.ma.MaskedArray(phi, mask=~self.navigable)
            try:
                d = skfmm.distance(masked, dx=res)
            except ValueError:  # no zero contour reachable (a source with no navigable neighbour)
                d = np.ma.MaskedArray(np.full(phi.shape, np.inf), mask=~self.navigable)
            dist = np.ma.filled(d, np.inf).astype(np.float32)
            # the zero level set sits half a cell from a source cell's centre
            dist = np.where(dist > 0, dist + res / 2, 0.0).astype(np.float32)
            reach = np.isin(self.labels, np.unique(self.labels[rows, cols]))
            out = np.where(self.navigable & reach, dist, np.inf).astype(np.float32)
            out[rows, cols] = 0.0
        self._fields[key] = out
        while len(self._fields) > self._cache_size:
            self._fields.popitem(last=False)
        return out

    def distance(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """Shortest navigable path length a -> b (m); inf when there is none."""
        ca, cb = self.snap(*a), self.snap(*b)
        if ca is None or cb is None:
            return math.inf
        if ca == cb:
            return float(math.hypot(a[0] - b[0], a[1] - b[1]))
        return float(self.field([cb])[ca])

    def distance_to_points(self, a: tuple[float, float], goals: list[tuple[float, float]]) -> float:
        ca = self.snap(*a)
        cells = [c for c in (self.snap(*g, max_dist=0.1) for g in goals) if c is not None]
        if ca is None or not cells:
            return math.inf
        return float(self.field(cells)[ca])
