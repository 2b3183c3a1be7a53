"""Importers: a hand-written ProcTHOR house, the three shared ROS floor plans, triangle meshes."""

import json
import math
import os
from pathlib import Path

import numpy as np
import open3d as o3d
import pytest
from PIL import Image

from navcore.embodiment import PRESETS
from navcore.sim.formats.mesh import load_mesh
from navcore.sim.formats.procthor import load_procthor
from navcore.sim.formats.rosmap import load_rosmap
from navcore.sim.scene import Scene, SceneError
from navcore.sim.world import World
from navcore.types import Pose2D

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
FLOORPLANS = SHARED / "data" / "floorplans"
MAPS = ("17DRP5sb8fy", "skokloster-castle", "van-gogh-room")


def _p(x, y, z):
    return {"x": x, "y": y, "z": z}


def _wall(wid, room, a, b, h=2.5):
    return {"id": wid, "roomId": room, "polygon": [_p(a[0], 0, a[1]), _p(b[0], 0, b[1]), _p(b[0], h, b[1]), _p(a[0], h, a[1])]}


# Two rooms side by side (kitchen x 0..4, living room x 4..8, z 0..4), a door in the shared wall.
HOUSE = {
    "rooms": [
        {"id": "room|1", "roomType": "Kitchen", "floorPolygon": [_p(0, 0, 0), _p(0, 0, 4), _p(4, 0, 4), _p(4, 0, 0)]},
        {"id": "room|2", "roomType": "LivingRoom", "floorPolygon": [_p(4, 0, 0), _p(4, 0, 4), _p(8, 0, 4), _p(8, 0, 0)]},
    ],
    "walls": [
        _wall("wall|1|a", "room|1", (0, 0), (4, 0)), _wall("wall|1|b", "room|1", (0, 4), (4, 4)),
        _wall("wall|1|c", "room|1", (0, 0), (0, 4)), _wall("wall|1|d", "room|1", (4, 0), (4, 4)),
        _wall("wall|2|a", "room|2", (4, 0), (8, 0)), _wall("wall|2|b", "room|2", (4, 4), (8, 4)),
        _wall("wall|2|c", "room|2", (8, 0), (8, 4)), _wall("wall|2|d", "room|2", (4, 4), (4, 0)),  # the shared wall, listed again reversed
    ],
    "doors": [{"id": "door|1|2", "assetId": "Doorway_1", "wall0": "wall|1|d", "wall1": "wall|2|d", "room0": "room|1", "room1": "room|2",
               "holePolygon": [_p(1.5, 0, 0), _p(2.5, 2.1, 0)]}],
    "objects": [
        {"id": "Sofa|2|1", "assetId": "Sofa_208_1", "position": _p(7.4, 0.42, 2.0), "rotation": _p(0, 270, 0), "kinematic": False},
        {"id": "DiningTable|1|1", "assetId": "Dining_Table_9_1", "position": _p(2.0, 0.37, 2.0), "rotation": _p(0, 0, 0),
         "children": [{"id": "Laptop|1|2", "assetId": "Laptop_3", "position": _p(2.0, 0.86, 2.0), "rotation": _p(0, 90, 0)}]},
        {"id": "HousePlant|2|3", "assetId": "Houseplant_12", "position": _p(7.5, 0.5, 0.5), "rotation": _p(0, 0, 0)},
        {"id": "Toaster|1|4", "assetId": "Toaster_1", "position": _p(0.4, 0.1, 3.6), "rotation": _p(0, 180, 0)},
    ],
}


def test_procthor_house_imports_rooms_walls_doors_objects(tmp_path):
    path = tmp_path / "house.json"
    path.write_text(json.dumps(HOUSE))
    s = load_procthor(path)
    assert [r.room_type for r in s.rooms] == ["kitchen", "living_room"]
    assert all(r.area() == pytest.approx(16.0) for r in s.rooms)
    assert len(s.doors) == 1 and s.doors[0].width == pytest.approx(1.0)
    # the door hole is measured along wall|1|d from (4, 0): centre at (4, 2)
    assert s.doors[0].center == pytest.approx((4.0, 2.0))
    # 7 distinct wall segments, the shared one split around the door -> 8 boxes
    assert len(s.walls) == 8
    cats = [o.category for o in s.objects]
    assert cats == ["sofa", "dining_table", "laptop", "plant", "toaster"]
    sofa, table, laptop = s.objects[0], s.objects[1], s.objects[2]
    assert laptop.support == table.instance_id
    assert sofa.room_id == "room|2" and table.room_id == "room|1"
    # Unity yaw 270 deg (facing -x in the plan) is our yaw pi: the sofa faces the room, its back to the east wall
    assert math.cos(sofa.yaw) == pytest.approx(-1.0, abs=1e-6)
    # navigable across the door, blocked through the wall
    w = World(s, PRESETS["habitat"], Pose2D(1.0, 1.0, 0.0))
    d = w.geodesic_distance((3.0, 2.0), (5.0, 2.0))
    assert d == pytest.approx(2.0, rel=0.05)
    assert w.geodesic_distance((3.0, 0.6), (5.0, 0.6)) > 3.0  # goes round through the door
    res = w.render(Pose2D(1.0, 1.0, math.atan2(1.0, 1.0)))
    assert table.instance_id in np.unique(res.instance_ids)
    # the scene JSON of an import round-trips too
    s.save(tmp_path / "s.json")
    assert Scene.load(tmp_path / "s.json").to_dict() == s.to_dict()
    # and episodes can be generated in it; they find their scene again by its path
    from navcore.sim.episodes import generate_episodes_in_file

    eps = generate_episodes_in_file("ovon", tmp_path / "s.json", 2)
    assert eps and all(e.scene().to_dict() == s.to_dict() for e in eps)
    assert {e.object_category for e in eps} <= {"dining_table", "laptop", "toaster"}


def test_procthor_bad_houses_say_what_is_wrong(tmp_path):
    p = tmp_path / "h.json"
    p.write_text(json.dumps({"rooms": []}))
    with pytest.raises(SceneError, match="h.json: not a ProcTHOR house"):
        load_procthor(p)
    bad = json.loads(json.dumps(HOUSE))
    bad["doors"][0]["wall0"] = "wall|9|z"
    p.write_text(json.dumps(bad))
    with pytest.raises(SceneError, match="unknown wall 'wall\\|9\\|z'"):
        load_procthor(p)
    bad = json.loads(json.dumps(HOUSE))
    del bad["objects"][1]["children"][0]["position"]
    p.write_text(json.dumps(bad))
    with pytest.raises(SceneError, match=r"objects\[1\].children\[0\]: an object needs assetId and position"):
        load_procthor(p)


def _need_floorplans():
    if not FLOORPLANS.exists():
        if os.environ.get("CI"):
            pytest.fail(f"shared floor plans missing at {FLOORPLANS}")
        pytest.skip(f"shared floor plans not present at {FLOORPLANS}")


@pytest.mark.parametrize("name", MAPS)
def test_shared_ros_floor_plans_import(name):
    _need_floorplans()
    s = load_rosmap(FLOORPLANS / f"{name}.yaml")
    img = np.asarray(Image.open(FLOORPLANS / f"{name}.pgm"))
    h, w = img.shape
    assert s.occupancy.shape == (h, w)
    assert s.bounds == pytest.approx((0.0, 0.0, w * 0.1, h * 0.1))
    # white 254 is free, and image row 0 is the top of the map (largest y)
    assert s.meta["free_fraction"] == pytest.approx((img == 254).mean(), abs=1e-4)
    rows, cols = np.nonzero(img == 254)
    for r, c in list(zip(rows, cols, strict=True))[:: max(1, len(rows) // 50)]:
        assert s.occupancy.rows[h - 1 - r][c] == "0"
    world = World(s, PRESETS["habitat"], Pose2D(0, 0, 0))
    x, y = world.sample_navigable(np.random.default_rng(0))
    assert world.is_navigable(x, y) and img[h - 1 - int(y / 0.1), int(x / 0.1)] == 254
    sizes = np.bincount(world.nav.labels.ravel())[1:]
    assert sizes.max() >= 0.9 * sizes.sum()  # the floor stays one piece after inflating by the body
    res = world.render(Pose2D(x, y, 0.0))
    assert (res.depth > 0).mean() > 0.9  # extruded walls, floor and ceiling around


def test_bad_ros_maps(tmp_path):
    p = tmp_path / "m.yaml"
    p.write_text("image: missing.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(SceneError, match="m.yaml: map image .*missing.pgm not found"):
        load_rosmap(p)
    p.write_text("resolution: 0.05\n")
    with pytest.raises(SceneError, match="lacks image, origin"):
        load_rosmap(p)
    Image.fromarray(np.full((4, 4), 254, np.uint8)).save(tmp_path / "ok.pgm")
    p.write_text("image: ok.pgm\nresolution: -1\norigin: [0, 0, 0]\n")
    with pytest.raises(SceneError, match="resolution must be a positive"):
        load_rosmap(p)
    p.write_text("image: ok.pgm\nresolution: 0.1\norigin: [0, 0, 0.5]\n")
    with pytest.raises(SceneError, match="rotated maps"):
        load_rosmap(p)


def _room_mesh() -> o3d.geometry.TriangleMesh:
    """A 4 x 3 m room in our z-up frame: floor, four walls, a 0.6 x 0.6 x 1.2 m box at (2.5, 1.5)."""
    parts = []
    floor = o3d.geometry.TriangleMesh.create_box(4.0, 3.0, 0.02).translate((0, 0, -0.02))
    parts.append(floor)
    for (x, y, sx, sy) in ((0, 0, 4, 0.1), (0, 2.9, 4, 0.1), (0, 0, 0.1, 3), (3.9, 0, 0.1, 3)):
        parts.append(o3d.geometry.TriangleMesh.create_box(sx, sy, 2.5).translate((x, y, 0)))
    parts.append(o3d.geometry.TriangleMesh.create_box(0.6, 0.6, 1.2).translate((2.2, 1.2, 0)))
    mesh = parts[0]
    for m in parts[1:]:
        mesh += m
    mesh.paint_uniform_color((0.6, 0.5, 0.4))
    return mesh


def write_glb(path: Path, mesh: o3d.geometry.TriangleMesh) -> None:
    """A minimal glTF 2.0 binary (positions, colours, indices), as exporters write them.

    (open3d 0.20 writes .glb files that its own reader rejects, so the test writes its own.)
    """
    import struct

    pos = np.asarray(mesh.vertices, np.float32)
    col = np.asarray(mesh.vertex_colors, np.float32)
    idx = np.asarray(mesh.triangles, np.uint32).ravel()
    blobs = [pos.tobytes(), col.tobytes(), idx.tobytes()]
    offsets = np.cumsum([0] + [len(b) for b in blobs])
    doc = {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "COLOR_0": 1}, "indices": 2}]}],
        "buffers": [{"byteLength": int(offsets[-1])}],
        "bufferViews": [{"buffer": 0, "byteOffset": int(offsets[k]), "byteLength": len(blobs[k])} for k in range(3)],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": len(pos), "type": "VEC3", "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
            {"bufferView": 1, "componentType": 5126, "count": len(col), "type": "VEC3"},
            {"bufferView": 2, "componentType": 5125, "count": len(idx), "type": "SCALAR"},
        ],
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    binary += b"\0" * (-len(binary) % 4)
    total = 12 + 8 + len(js) + 8 + len(binary)
    path.write_bytes(struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(js), b"JSON") + js
                     + struct.pack("<I4s", len(binary), b"BIN\0") + binary)


@pytest.mark.parametrize("ext,up", [(".ply", "z"), (".obj", "z"), (".glb", "y")])
def test_mesh_import_with_labelled_boxes(tmp_path, ext, up):
    mesh = _room_mesh()
    if up == "y":  # glTF is y-up: store it the way a glb exporter would
        v = np.asarray(mesh.vertices)
        mesh.vertices = o3d.utility.Vector3dVector(np.stack([v[:, 0], v[:, 2], -v[:, 1]], 1))
    path = tmp_path / f"room{ext}"
    if ext == ".glb":
        write_glb(path, mesh)
    else:
        assert o3d.io.write_triangle_mesh(str(path), mesh)
    (tmp_path / "room.json").write_text(json.dumps({"objects": [
        {"category": "cabinet", "center": [2.5, 1.5, 0.6], "size": [0.62, 0.62, 1.22], "color": "brown", "material": "wood"}]}))
    s = load_mesh(path)
    assert s.source == "mesh" and len(s.objects) == 1 and s.objects[0].category == "cabinet"
    w = World(s, PRESETS["habitat"], Pose2D(1.0, 1.5, 0.0))
    assert w.is_navigable(1.0, 1.5) and not w.is_navigable(2.5, 1.5)  # free floor vs the box
    assert w.occupancy.is_blocked(np.array([0.05]), np.array([1.5]))[0]  # the west wall
    res = w.render(Pose2D(1.0, 1.5, 0.0))
    assert res.depth[240, 320] == pytest.approx(1.2, abs=0.03)  # the box's west face at x = 2.2
    assert res.instance_ids[240, 320] == 1
    assert w.geodesic_distance((1.0, 1.5), (3.3, 1.5)) > 2.3  # around the box


def test_bad_meshes(tmp_path):
    with pytest.raises(SceneError, match="no such file"):
        load_mesh(tmp_path / "nope.ply")
    p = tmp_path / "x.stl"
    p.write_text("solid x\nendsolid x\n")
    with pytest.raises(SceneError, match="unsupported mesh type"):
        load_mesh(p)
    q = tmp_path / "empty.ply"
    q.write_text("ply\nformat ascii 1.0\nelement vertex 0\nelement face 0\nend_header\n")
    with pytest.raises(SceneError, match="no triangles"):
        load_mesh(q)


def test_textured_obj_takes_its_colours_from_the_texture_and_sidecar_rooms_label_it(tmp_path):
    # texture: left half red, right half blue; the floor's UVs sit in the red half, the wall's in the blue
    Image.fromarray(np.array([[[200, 30, 30], [30, 30, 200]]], np.uint8).repeat(8, 0).repeat(8, 1)).save(tmp_path / "tex.png")
    (tmp_path / "m.mtl").write_text("newmtl mat\nKd 1 1 1\nmap_Kd tex.png\n")
    verts = [(0, 0, 0), (4, 0, 0), (4, 3, 0), (0, 3, 0), (3, 0, 0), (3, 3, 0), (3, 3, 2.5), (3, 0, 2.5)]
    uvs = [(0.1, 0.5), (0.2, 0.5), (0.2, 0.6), (0.8, 0.5), (0.9, 0.5), (0.9, 0.6)]
    faces = [((1, 1), (2, 2), (3, 3)), ((1, 1), (3, 3), (4, 1)), ((5, 4), (6, 5), (7, 6)), ((5, 4), (7, 6), (8, 4))]
    lines = ["mtllib m.mtl"] + [f"v {a} {b} {c}" for a, b, c in verts] + [f"vt {a} {b}" for a, b in uvs] + ["usemtl mat"]
    lines += ["f " + " ".join(f"{a}/{b}" for a, b in tri) for tri in faces]
    (tmp_path / "room.obj").write_text("\n".join(lines) + "\n")
    (tmp_path / "room.json").write_text(json.dumps({
        "rooms": [{"room_id": "k", "room_type": "kitchen", "polygon": [[0, 0], [3, 0], [3, 3], [0, 3]]}],
        "objects": [{"category": "plant", "center": [2.0, 2.5, 0.3], "size": [0.3, 0.3, 0.6]}]}))
    s = load_mesh(tmp_path / "room.obj")
    assert s.room_at(1.0, 1.0).room_type == "kitchen" and s.objects[0].room_id == "k"
    w = World(s, PRESETS["habitat"], Pose2D(1.0, 1.5, 0.0))
    assert w.is_navigable(1.0, 1.5)  # room labels do not re-block the mesh's own free floor
    res = w.render(Pose2D(1.0, 1.5, 0.0))
    wall, floor = res.rgb[240, 320].astype(int), res.rgb[470, 320].astype(int)
    assert wall[2] > wall[0] + 80 and floor[0] > floor[2] + 80
    assert res.depth[240, 320] == pytest.approx(2.0, abs=0.01)
