"""Triangle meshes (.glb / .gltf / .ply / .obj through open3d) -> Scene.

The mesh is rendered as it is (per-triangle colour from its vertex colours,
grey if it has none). Up axis: glTF is y-up by its specification, so .glb and
.gltf default to ``up: "y"`` and are turned into our z-up frame with
``(x, y, z) = (mx, -mz, my)`` (Habitat's convention); .ply and .obj default
to ``up: "z"``. The floor is the lowest vertex unless the sidecar sets
``floor_z``.

An optional JSON sidecar (``<mesh>.json`` beside the mesh, or a path given
to ``load_mesh``) labels objects with boxes in *our* frame::

    {"up": "y", "floor_z": 0.0,
     "objects": [{"category": "chair", "center": [x, y, z], "size": [dx, dy, dz],
                  "yaw": 0.0, "color": "red", "material": "fabric", "room_id": null}],
     "rooms": [{"room_id": "r0", "room_type": "kitchen", "polygon": [[x, y], ...]}]}

Triangles whose centroid lies in a labelled box take its instance id.
Occupancy is computed once at import into the scene's occupancy layer:
a cell is blocked when there is no floor under it, when a surface lies
between ``OBSTACLE_BAND`` heights above it, or when a surface passes within
half a cell of its centre at those heights (thin walls).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import open3d as o3d

from navcore.sim.scene import OccupancyLayer, Room, Scene, SceneError, SceneObject

OBSTACLE_BAND = (0.1, 1.5)  # m above the floor: what a ground robot bumps into
PROBE_HEIGHTS = (0.3, 0.8, 1.3)  # m, where thin walls are sensed
RESOLUTION = 0.05  # m per occupancy cell


def read_mesh(path: str | Path, up: str) -> o3d.geometry.TriangleMesh:
    p = Path(path)
    if not p.exists():
        raise SceneError(f"{p}: no such file")
    if p.suffix.lower() not in (".glb", ".gltf", ".ply", ".obj"):
        raise SceneError(f"{p}: unsupported mesh type {p.suffix!r} (use .glb, .gltf, .ply or .obj)")
    mesh = o3d.io.read_triangle_mesh(str(p), True)  # post-processing: loads textures (Habitat .glb, OBJ+MTL)
    if len(mesh.triangles) == 0:
        raise SceneError(f"{p}: no triangles could be read from this mesh")
    v = np.asarray(mesh.vertices)
    if up == "y":
        mesh.vertices = o3d.utility.Vector3dVector(np.stack([v[:, 0], -v[:, 2], v[:, 1]], 1))
    elif up != "z":
        raise SceneError(f"{p}: up axis must be \"y\" or \"z\" (got {up!r})")
    return mesh


def mesh_arrays(mesh: o3d.geometry.TriangleMesh) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices float32, triangles uint32, per-triangle RGB 0..1).

    Colour: the texture at the triangle's UV centroid when the mesh is textured
    (Habitat's .glb scenes are), else the mean of its vertex colours, else grey.
    """
    v = np.asarray(mesh.vertices, np.float32)
    t = np.asarray(mesh.triangles, np.int64)
    col = np.full((len(t), 3), 0.7, np.float32)
    if mesh.has_vertex_colors():
        col = np.asarray(mesh.vertex_colors, np.float32)[t].mean(axis=1)
    if mesh.has_textures() and mesh.has_triangle_uvs() and len(mesh.triangle_uvs) == 3 * len(t):
        uv = np.asarray(mesh.triangle_uvs, np.float64).reshape(-1, 3, 2).mean(axis=1)
        mids = np.asarray(mesh.triangle_material_ids) if mesh.has_triangle_material_ids() else np.zeros(len(t), int)
        for k, tex in enumerate(mesh.textures):
            img = np.asarray(tex)
            if img.ndim != 3 or img.size == 0:
                continue
            sel = np.nonzero(mids == k)[0] if len(mesh.textures) > 1 else np.arange(len(t))
            h, w = img.shape[:2]
            cu = np.clip((np.mod(uv[sel, 0], 1.0) * w).astype(int), 0, w - 1)
            cv = np.clip((np.mod(uv[sel, 1], 1.0) * h).astype(int), 0, h - 1)
            rgb = img[cv, cu, :3].astype(np.float32)
            col[sel] = rgb / (255.0 if img.dtype == np.uint8 else 1.0)
    return v, t.astype(np.uint32), col


def _default_up(path: Path) -> str:
    return "y" if path.suffix.lower() in (".glb", ".gltf") else "z"


def load_mesh(path: str | Path, sidecar: str | Path | None = None) -> Scene:
    p = Path(path)
    side_path = Path(sidecar) if sidecar else p.with_suffix(".json")
    side: dict = {}
    if sidecar or side_path.exists():
        try:
            side = json.loads(side_path.read_text())
        except FileNotFoundError:
            raise SceneError(f"{side_path}: no such sidecar file") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SceneError(f"{side_path}: sidecar is not valid JSON ({exc})") from None
        if not isinstance(side, dict):
            raise SceneError(f"{side_path}: sidecar must be a JSON object")
    up = side.get("up", _default_up(p))
    mesh = read_mesh(p, up)
    v = np.asarray(mesh.vertices)
    floor_z = float(side.get("floor_z", v[:, 2].min()))
    if abs(floor_z) > 1e-9:  # put the floor at z = 0
        v = v - np.array([0.0, 0.0, floor_z])
        mesh.vertices = o3d.utility.Vector3dVector(v)
    lo, hi = v.min(axis=0), v.max(axis=0)
    objects = []
    for k, o in enumerate(side.get("objects", []) or []):
        try:
            center = tuple(float(c) for c in o["center"])
            size = tuple(float(c) for c in o["size"])
            if len(center) != 3 or len(size) != 3:
                raise ValueError("center and size need 3 numbers")
            objects.append(SceneObject(
                instance_id=k + 1, category=str(o["category"]), color=str(o.get("color", "gray")),
                material=str(o.get("material", "plastic")), size_class=str(o.get("size_class", "medium")),
                room_id=o.get("room_id"), position=center, size=size, yaw=float(o.get("yaw", 0.0)),
            ))
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"{side_path}: objects[{k}] is malformed ({type(exc).__name__}: {exc})") from None
    rooms = []
    for k, r in enumerate(side.get("rooms", []) or []):
        try:
            rooms.append(Room(str(r["room_id"]), str(r["room_type"]), [tuple(map(float, q)) for q in r["polygon"]]))
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"{side_path}: rooms[{k}] is malformed ({exc})") from None
    bounds = (float(lo[0]) - 0.2, float(lo[1]) - 0.2, float(hi[0]) + 0.2, float(hi[1]) + 0.2)
    occupancy = mesh_occupancy(mesh, bounds, RESOLUTION)
    scene = Scene(
        scene_id=p.stem, objects=objects, bounds=bounds, source="mesh", occupancy=occupancy,
        mesh_path=str(p.resolve()), meta={"up": up, "floor_z": floor_z},
    )
    scene.rooms = rooms  # labels only: with an occupancy layer, rooms do not decide what is free
    for o in scene.objects:
        if o.room_id is None:
            r = scene.room_at(o.position[0], o.position[1])
            o.room_id = r.room_id if r else None
    return scene


def mesh_occupancy(mesh: o3d.geometry.TriangleMesh, bounds, res: float) -> OccupancyLayer:
    rs = o3d.t.geometry.RaycastingScene(nthreads=1)
    rs.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(mesh))
    xmin, ymin, xmax, ymax = bounds
    cols, rows = int(math.ceil((xmax - xmin) / res)), int(math.ceil((ymax - ymin) / res))
    ys, xs = np.mgrid[0:rows, 0:cols]
    cx = (xmin + (xs + 0.5) * res).ravel().astype(np.float32)
    cy = (ymin + (ys + 0.5) * res).ravel().astype(np.float32)
    n = cx.size
    top = OBSTACLE_BAND[1]
    rays = np.zeros((n, 6), np.float32)
    rays[:, 0], rays[:, 1], rays[:, 2], rays[:, 5] = cx, cy, top, -1.0
    t = rs.cast_rays(o3d.core.Tensor.from_numpy(rays), nthreads=1)["t_hit"].numpy()
    hit_z = top - t
    no_floor = ~np.isfinite(t)
    raised = np.isfinite(t) & (hit_z > OBSTACLE_BAND[0])
    thin = np.zeros(n, bool)
    for h in PROBE_HEIGHTS:
        q = np.stack([cx, cy, np.full(n, h, np.float32)], 1)
        d = rs.compute_distance(o3d.core.Tensor.from_numpy(q), nthreads=1).numpy()
        thin |= d < res * 0.71
    blocked = (no_floor | raised | thin).reshape(rows, cols)
    return OccupancyLayer(res, (xmin, ymin), ["".join("1" if b else "0" for b in row) for row in blocked])


def mesh_soup_parts(scene: Scene):
    """(vertices, triangles, colours, instance ids) of a mesh scene's mesh, for the renderer."""
    if not scene.mesh_path:
        return None
    p = Path(scene.mesh_path)
    mesh = read_mesh(p, scene.meta.get("up", _default_up(p)))
    floor_z = float(scene.meta.get("floor_z", 0.0))
    v, t, col = mesh_arrays(mesh)
    v = v - np.array([0.0, 0.0, floor_z], np.float32)
    inst = np.zeros(len(t), np.int32)
    cent = v[t.astype(np.int64)].mean(axis=1)
    for o in scene.objects:
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        dx, dy, dz = cent[:, 0] - o.position[0], cent[:, 1] - o.position[1], cent[:, 2] - o.position[2]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        inside = (np.abs(lx) <= o.size[0] / 2) & (np.abs(ly) <= o.size[1] / 2) & (np.abs(dz) <= o.size[2] / 2)
        inst[inside] = o.instance_id
    return v, t, col, inst

