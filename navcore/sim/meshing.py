"""Scene -> one triangle soup with per-triangle instance id, colour and material.

Walls, door lintels, floors (per room), an optional ceiling and every object
part become boxes or polygons. Occupancy-only scenes (ROS maps) are extruded:
occupied cells are merged into rectangles and raised to wall height. The
result is what the renderer ray-casts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navcore.sim.scene import MATERIALS, OccupancyLayer, Scene

# Material ids: the scene's object materials, then the structure's own.
MATERIAL_IDS: dict[str, int] = {m: i for i, m in enumerate(MATERIALS)}
for _extra in ("plaster", "floor_wood", "floor_tile", "ceiling", "mesh"):
    MATERIAL_IDS[_extra] = len(MATERIAL_IDS)

WALL_COLOR_DEFAULT = (225, 220, 210)
CEILING_COLOR = (240, 240, 236)
LINTEL_HEIGHT = 2.1  # m, top of a door opening (standard interior door height 2.03-2.1 m)
TILED_ROOMS = ("bathroom", "kitchen")

_BOX_TRIS = np.array(
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
     [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]], dtype=np.int64,
)


@dataclass
class TriangleSoup:
    vertices: np.ndarray  # (V, 3) float32
    triangles: np.ndarray  # (T, 3) uint32
    instance: np.ndarray  # (T,) int32, 0 = structure
    color: np.ndarray  # (T, 3) float32 in 0..1
    material: np.ndarray  # (T,) int16


class _Builder:
    def __init__(self) -> None:
        self.v: list[np.ndarray] = []
        self.t: list[np.ndarray] = []
        self.inst: list[np.ndarray] = []
        self.col: list[np.ndarray] = []
        self.mat: list[np.ndarray] = []
        self.nv = 0

    def add(self, verts: np.ndarray, tris: np.ndarray, instance: int, color, material: str) -> None:
        n = len(tris)
        self.v.append(np.asarray(verts, np.float64))
        self.t.append(np.asarray(tris, np.int64) + self.nv)
        self.nv += len(verts)
        self.inst.append(np.full(n, instance, np.int32))
        self.col.append(np.tile(np.asarray(color, np.float32) / 255.0, (n, 1)))
        self.mat.append(np.full(n, MATERIAL_IDS.get(material, MATERIAL_IDS["plastic"]), np.int16))

    def add_raw(self, verts: np.ndarray, tris: np.ndarray, instance: np.ndarray, color: np.ndarray, material: str) -> None:
        """Many triangles with per-triangle instance ids and colours (0..1)."""
        self.v.append(np.asarray(verts, np.float64))
        self.t.append(np.asarray(tris, np.int64) + self.nv)
        self.nv += len(verts)
        self.inst.append(np.asarray(instance, np.int32))
        self.col.append(np.asarray(color, np.float32))
        self.mat.append(np.full(len(tris), MATERIAL_IDS.get(material, MATERIAL_IDS["plastic"]), np.int16))

    def add_box(self, center, size, yaw: float, instance: int, color, material: str) -> None:
        cx, cy, cz = center
        sx, sy, sz = (max(float(s), 1e-3) for s in size)
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], np.float64) * (sx / 2, sy / 2)
        xy = np.stack([cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1]], 1)
        lo = np.column_stack([xy, np.full(4, cz - sz / 2)])
        hi = np.column_stack([xy, np.full(4, cz + sz / 2)])
        self.add(np.vstack([lo, hi]), _BOX_TRIS, instance, color, material)

    def add_polygon(self, polygon, z: float, instance: int, color, material: str) -> None:
        pts = np.asarray(polygon, np.float64)
        tris = triangulate(pts)
        if len(tris):
            self.add(np.column_stack([pts, np.full(len(pts), z)]), tris, instance, color, material)

    def build(self) -> TriangleSoup:
        if not self.t:
            self.add_box((0, 0, -1), (0.01, 0.01, 0.01), 0.0, 0, (0, 0, 0), "plaster")
        return TriangleSoup(
            np.vstack(self.v).astype(np.float32), np.vstack(self.t).astype(np.uint32),
            np.concatenate(self.inst), np.vstack(self.col), np.concatenate(self.mat),
        )


def triangulate(pts: np.ndarray) -> np.ndarray:
    """Ear-clipping triangulation of a simple polygon (either winding)."""
    n = len(pts)
    if n < 3:
        return np.zeros((0, 3), np.int64)
    area = 0.5 * sum(pts[i, 0] * pts[(i + 1) % n, 1] - pts[(i + 1) % n, 0] * pts[i, 1] for i in range(n))
    idx = list(range(n)) if area > 0 else list(range(n))[::-1]
    out = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    guard = 0
    while len(idx) > 3 and guard < 10 * n:
        guard += 1
        for k in range(len(idx)):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
            a, b, c = pts[i0], pts[i1], pts[i2]
            if cross(a, b, c) <= 1e-12:
                continue
            if any(cross(a, b, pts[j]) > 0 and cross(b, c, pts[j]) > 0 and cross(c, a, pts[j]) > 0 for j in idx if j not in (i0, i1, i2)):
                continue
            out.append((i0, i1, i2))
            idx.pop(k)
            break
        else:
            break
    if len(idx) == 3:
        out.append(tuple(idx))
    return np.asarray(out, np.int64).reshape(-1, 3)


def occupancy_rectangles(blocked: np.ndarray) -> list[tuple[int, int, int, int]]:
    """Greedy merge of blocked cells into (row0, col0, row1, col1) rectangles (end exclusive)."""
    rects = []
    open_runs: dict[tuple[int, int], int] = {}  # (c0, c1) -> first row
    rows = blocked.shape[0]
    for r in range(rows + 1):
        runs = set()
        if r < rows:
            row = np.concatenate([[0], blocked[r].astype(np.int8), [0]])
            d = np.diff(row)
            starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0]
            runs = set(zip(starts.tolist(), ends.tolist(), strict=True))
        for key in list(open_runs):
            if key not in runs:
                rects.append((open_runs.pop(key), key[0], r, key[1]))
        for key in runs:
            open_runs.setdefault(key, r)
    return rects


def add_occupancy(b: _Builder, layer: OccupancyLayer, height: float, color) -> None:
    blocked = np.array([[ch == "1" for ch in row] for row in layer.rows], bool)
    res = layer.resolution
    ox, oy = layer.origin
    for r0, c0, r1, c1 in occupancy_rectangles(blocked):
        cx, cy = ox + (c0 + c1) / 2 * res, oy + (r0 + r1) / 2 * res
        b.add_box((cx, cy, height / 2), ((c1 - c0) * res, (r1 - r0) * res, height), 0.0, 0, color, "plaster")


def scene_soup(scene: Scene, ceiling: bool = True) -> TriangleSoup:
    b = _Builder()
    if scene.mesh_path:  # a mesh scene renders its own mesh; objects are labels on it
        from navcore.sim.formats.mesh import mesh_soup_parts

        v, t, col, inst = mesh_soup_parts(scene)
        b.add_raw(v, t, inst, col, "mesh")
        return b.build()
    xmin, ymin, xmax, ymax = scene.bounds
    wall_h = max((w.height for w in scene.walls), default=2.5)
    for w in scene.walls:
        (ax, ay), (bx, by) = w.a, w.b
        length = math.hypot(bx - ax, by - ay)
        if length < 1e-6:
            continue
        b.add_box(((ax + bx) / 2, (ay + by) / 2, w.height / 2), (length, w.thickness, w.height),
                  math.atan2(by - ay, bx - ax), 0, w.color, "plaster")
    for d in scene.doors:
        if wall_h > LINTEL_HEIGHT:
            b.add_box((d.center[0], d.center[1], (LINTEL_HEIGHT + wall_h) / 2), (d.width + 0.02, 0.1, wall_h - LINTEL_HEIGHT),
                      d.yaw, 0, WALL_COLOR_DEFAULT, "plaster")
    if scene.rooms:
        for r in scene.rooms:
            tiled = r.room_type in TILED_ROOMS
            color = (200, 200, 196) if tiled else scene.floor_color
            b.add_polygon(r.polygon, 0.0, 0, color, "floor_tile" if tiled else "floor_wood")
    else:
        b.add_polygon([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)], 0.0, 0, scene.floor_color, "floor_wood")
    if scene.occupancy is not None:
        add_occupancy(b, scene.occupancy, wall_h, WALL_COLOR_DEFAULT)
    if ceiling and (scene.walls or scene.occupancy is not None):
        b.add_polygon([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)], wall_h, 0, CEILING_COLOR, "ceiling")
    for o in scene.objects:
        for p in o.parts:
            b.add_box(p.center, p.size, p.yaw, o.instance_id, p.color, p.material)
        if not o.parts:  # an imported labelled box without parts
            b.add_box(o.position, o.size, o.yaw, o.instance_id, (180, 180, 180), o.material)
    return b.build()
