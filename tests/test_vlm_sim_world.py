"""The simulated VLM over a real rendered World: frames from the renderer, goals
from the episode generator's own text descriptions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navcore.embodiment import PRESETS as BODIES
from navcore.geometry import pixel_to_world
from navcore.sim.episodes import describe_instance
from navcore.sim.generate import generate_house
from navcore.sim.vlm import SimulatedVLM
from navcore.sim.world import World
from navcore.types import Goal, Pose2D, TargetProfile


@pytest.fixture(scope="module")
def world_and_view():
    scene = generate_house(3)
    world = World(scene, BODIES["habitat"], Pose2D(0, 0, 0), seed=0)
    rng = np.random.default_rng(0)
    best = None
    for _ in range(12):  # a view with several objects and some floor
        x, y = world.sample_navigable(rng)
        world.pose = Pose2D(x, y, float(rng.uniform(-math.pi, math.pi)))
        obs = world.observe()
        ids = world.truth.lookup(obs.rgb).instance_ids
        n = len([i for i in np.unique(ids) if i > 0 and (ids == i).sum() > 400])
        if best is None or n > best[0]:
            best = (n, obs)
    assert best[0] >= 2, "no view with two objects in 12 tries"
    return world, best[1]


def test_perfect_boxes_match_the_rendered_instances(world_and_view):
    world, obs = world_and_view
    ids = world.truth.lookup(obs.rgb).instance_ids
    iid = max((i for i in np.unique(ids) if i > 0), key=lambda i: (ids == i).sum())
    obj = world.truth.object(iid)
    vlm = SimulatedVLM(world.truth, "perfect")
    dets, call = vlm.detect(obs.rgb, TargetProfile(obj.category))
    rows, cols = np.nonzero(ids == iid)
    want = (float(cols.min()), float(rows.min()), float(cols.max() + 1), float(rows.max() + 1))
    assert call.ok and want in [d.box for d in dets]
    assert vlm.verify_scene(obs.rgb, TargetProfile(obj.category))[0].answer == "yes"


def test_waypoints_are_floor_the_robot_can_reach(world_and_view):
    world, obs = world_and_view
    vlm = SimulatedVLM(world.truth, "default", seed=1)
    points = [vlm.propose_waypoint(obs.rgb, TargetProfile(c))[0] for c in ("bed", "toilet", "sofa", "sink") * 10]
    points = [p for p in points if p is not None]
    if not points:
        pytest.skip("no visible floor in the chosen view")
    for u, v in points:
        p = pixel_to_world(u, v, float(obs.depth[int(v), int(u)]), obs.camera, obs.pose)
        assert abs(p[2]) < 0.06  # on the floor
        assert world.is_navigable(float(p[0]), float(p[1]))  # and reachable by the body


def test_generated_text_goals_parse_back_to_their_instance(world_and_view):
    world, _ = world_and_view
    vlm = SimulatedVLM(world.truth, "perfect")
    scene = world.scene
    checked = 0
    for o in scene.objects:
        text = describe_instance(scene, o)
        if text is None:
            continue
        profile, call = vlm.parse_goal(Goal("text", text=text))
        assert call.ok and profile.core == o.category, text
        assert profile.attributes["color"] == o.color, text
        if o.material in text.split():
            assert profile.attributes["material"] == o.material, text
        room = scene.room(o.room_id)
        assert profile.room == (room.room_type if room else None), text
        checked += 1
    assert checked >= 5
