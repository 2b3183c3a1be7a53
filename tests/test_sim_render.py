"""Renderer: depth is along the optical axis, instance ids match the object table, materials differ."""

import math

import numpy as np
import pytest

from navcore.geometry import body_to_world, camera_to_body, depth_to_camera_points
from navcore.sim.catalog import CATALOG, COLORS
from navcore.sim.furnish import parts_to_world
from navcore.sim.generate import generate_house
from navcore.sim.render import Renderer
from navcore.sim.scene import Room, Scene, SceneObject, Wall
from navcore.types import CameraIntrinsics, CameraSpec, Pose2D

CAM = CameraSpec(CameraIntrinsics.from_hfov(640, 480, 79.0), height=0.88)


def wall_scene(distance: float = 3.0, thickness: float = 0.1) -> Scene:
    """One tall, wide wall across +x at ``distance`` (centre line) in front of the origin."""
    return Scene(
        "wall", rooms=[Room("r", "office", [(-1, -20), (distance, -20), (distance, 20), (-1, 20)])],
        walls=[Wall((distance, -20.0), (distance, 20.0), thickness, 10.0)], bounds=(-1, -20, distance + 1, 20),
    )


def test_wall_depth_at_centre_and_corner_is_along_the_optical_axis():
    r = Renderer(wall_scene(3.0, 0.1))
    res = r.render(Pose2D(0.0, 0.0, 0.0), CAM)
    face = 3.0 - 0.05
    assert res.depth[240, 320] == pytest.approx(face, abs=1e-4)
    # a corner pixel's ray is ~45 deg off axis: its range is longer, its depth is the same
    assert res.depth[0, 0] == pytest.approx(face, abs=1e-4)
    assert res.depth[479, 639] > 0 and res.depth[479, 639] <= face + 1e-4  # floor or wall, never beyond the wall
    assert (res.instance_ids == 0).all()


def test_depth_of_a_turned_camera_and_the_floor():
    r = Renderer(wall_scene(2.0, 0.1))
    # camera at (0,0) turned 30 deg to the left: the wall plane x = 1.95 is at 1.95 / cos(30) along the axis
    res = r.render(Pose2D(0.0, 0.0, math.radians(30)), CAM)
    assert res.depth[240, 320] == pytest.approx(1.95 / math.cos(math.radians(30)), abs=2e-3)
    # looking straight down 45 deg: the centre ray meets the floor at 0.88 / sin(45) along the axis
    down = CameraSpec(CAM.intrinsics, height=0.88, pitch=-math.radians(45))
    res = Renderer(wall_scene(10.0)).render(Pose2D(0.0, 0.0, 0.0), down)
    assert res.depth[240, 320] == pytest.approx(0.88 / math.sin(math.radians(45)), abs=2e-3)


def _box_object(iid: int, category: str, x: float, y: float, color: str, material: str) -> SceneObject:
    spec = CATALOG[category]
    d, w, h = spec.size
    return SceneObject(iid, category, color, material, "medium", "r", (x, y, h / 2), (d, w, h), math.pi,
                       parts=parts_to_world(spec.builder(d, w, h, COLORS[color], material), x, y, 0.0, math.pi))


def test_instance_ids_match_the_object_table_and_its_geometry():
    scene = generate_house(2)
    r = Renderer(scene)
    rng = np.random.default_rng(0)
    from navcore.embodiment import PRESETS
    from navcore.sim.world import World

    world = World(scene, PRESETS["habitat"], Pose2D(0, 0, 0))
    seen = set()
    for _ in range(6):
        x, y = world.sample_navigable(rng)
        pose = Pose2D(x, y, float(rng.uniform(-math.pi, math.pi)))
        res = r.render(pose, CAM)
        ids = set(np.unique(res.instance_ids).tolist()) - {0}
        assert ids <= {o.instance_id for o in scene.objects}
        # every pixel of instance k back-projects into k's bounding box (so ids, depth and geometry agree)
        pts, vu = depth_to_camera_points(res.depth, CAM.intrinsics, stride=4)
        world_pts = body_to_world(camera_to_body(pts, CAM), pose)
        inst = res.instance_ids[vu[:, 0], vu[:, 1]]
        for k in ids:
            o = scene.object(k)
            p = world_pts[inst == k]
            if not len(p):
                continue
            c, s = math.cos(o.yaw), math.sin(o.yaw)
            dx, dy = p[:, 0] - o.position[0], p[:, 1] - o.position[1]
            lx, ly = c * dx + s * dy, -s * dx + c * dy
            tol = 0.03
            assert (np.abs(lx) <= o.size[0] / 2 + tol).all() and (np.abs(ly) <= o.size[1] / 2 + tol).all(), o.category
            assert (np.abs(p[:, 2] - o.position[2]) <= o.size[2] / 2 + tol).all(), o.category
            seen.add(k)
    assert len(seen) >= 5


def test_fabric_and_wood_chairs_of_one_colour_look_different():
    def crop_of(material: str) -> np.ndarray:
        obj = _box_object(1, "chair", 1.2, 0.0, "red", material)
        scene = Scene("one", rooms=[Room("r", "office", [(-2, -2), (3, -2), (3, 2), (-2, 2)])], objects=[obj], bounds=(-2, -2, 3, 2))
        res = Renderer(scene).render(Pose2D(0.0, 0.0, 0.0), CAM)
        mask = res.instance_ids == 1
        assert mask.sum() > 2000
        return res.rgb[mask].astype(np.float64)

    fabric, wood = crop_of("fabric"), crop_of("wood")
    # both read as red ...
    for px in (fabric, wood):
        mean = px.mean(axis=0)
        assert mean[0] > mean[1] + 40 and mean[0] > mean[2] + 40
    # ... but their surfaces differ: pixel statistics are not the same
    assert abs(fabric.std(axis=0).mean() - wood.std(axis=0).mean()) > 3 or np.abs(fabric.mean(0) - wood.mean(0)).max() > 8
    a = np.sort(fabric[:, 0])[:: max(1, len(fabric) // 500)][:400]
    b = np.sort(wood[:, 0])[:: max(1, len(wood) // 500)][:400]
    assert np.abs(a - b).mean() > 3


def test_adaptive_ray_casting_matches_one_ray_per_pixel():
    """The 2x2 adaptive cast (the default, for speed) must give the same images as casting every pixel."""
    from navcore.embodiment import PRESETS
    from navcore.sim.render import RenderConfig
    from navcore.sim.world import World

    scene = generate_house(5)
    fast, exact = Renderer(scene), Renderer(scene, RenderConfig(adaptive=False))
    world = World(scene, PRESETS["habitat"], Pose2D(0, 0, 0))
    rng = np.random.default_rng(3)
    for _ in range(4):
        pose = Pose2D(*world.sample_navigable(rng), float(rng.uniform(-math.pi, math.pi)))
        a, b = fast.render(pose, CAM), exact.render(pose, CAM)
        assert fast.last_recast_fraction < 0.5  # it really cast fewer rays
        assert (np.abs(a.depth - b.depth) > 0.005).mean() < 0.002
        assert (a.instance_ids != b.instance_ids).mean() < 0.002
        assert (np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max(axis=2) > 20).mean() < 0.005


def test_concurrent_renders_of_one_scene_do_not_mix():
    """Missions in threads share a scene's renderer; frames must come out as if rendered alone."""
    import threading

    scene = generate_house(1)
    r = Renderer(scene)
    poses = [Pose2D(3.0, 3.0, 0.5 * k) for k in range(6)]
    ref = [r.render(p, CAM).depth.copy() for p in poses]
    out: list = [None] * len(poses)

    def job(k: int) -> None:
        out[k] = r.render(poses[k], CAM).depth

    threads = [threading.Thread(target=job, args=(k,)) for k in range(len(poses))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(a, b) for a, b in zip(ref, out, strict=True))
