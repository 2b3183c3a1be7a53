"""Episodes: every one valid, goals well formed, Habitat json.gz round trip and frame mapping."""

import gzip
import json
import math

import numpy as np
import pytest

from navcore.embodiment import PRESETS
from navcore.sim.catalog import OBJECTNAV_CATEGORIES
from navcore.sim.episodes import (
    SUCCESS_RADIUS,
    TASKS,
    EpisodeError,
    describe_instance,
    generate_episodes,
    load_episodes,
    save_episodes,
)
from navcore.sim.habitat_io import from_habitat, quaternion_to_yaw, to_habitat, yaw_to_quaternion
from navcore.sim.world import World
from navcore.types import Pose2D

SEEDS = range(0, 4)


@pytest.fixture(scope="module")
def episodes():
    return {task: generate_episodes(task, SEEDS, 3, rng_seed=0) for task in TASKS}


def test_generation_is_deterministic():
    a = generate_episodes("objectnav", range(5, 7), 2, rng_seed=3)
    b = generate_episodes("objectnav", range(5, 7), 2, rng_seed=3)
    assert [(e.start_position, e.start_yaw, e.object_category) for e in a] == [(e.start_position, e.start_yaw, e.object_category) for e in b]


def test_every_episode_is_valid(episodes):
    for task, eps in episodes.items():
        assert len(eps) >= len(SEEDS) * 2, task  # nearly every house yields its episodes
        for e in eps:
            scene = e.scene()
            world = World(scene, PRESETS["habitat"], e.start_pose)
            # the start is on the navigable floor and collision free
            assert world.is_navigable(*e.start_position), e.episode_id
            assert not world.collides(e.start_pose)
            # targets exist, have the goal's category, and their success region is near them
            assert e.target_instance_ids
            for iid in e.target_instance_ids:
                assert scene.object(iid).category == e.object_category
            assert e.success_points and all(world.is_navigable(x, y) for x, y in e.success_points[:50])
            # the shortest path is finite and what was stored
            assert math.isfinite(e.geodesic_distance) and e.geodesic_distance >= 1.0
            again = world.nav.distance_to_points(e.start_position, e.success_points)
            assert again == pytest.approx(e.geodesic_distance, rel=0.02, abs=0.05)
            assert e.max_steps == 500
            assert not e.is_success_position(*e.start_position)


def test_success_points_are_within_a_metre_of_a_target(episodes):
    e = episodes["textnav"][0]
    o = e.scene().object(e.target_instance_ids[0])
    c, s = math.cos(o.yaw), math.sin(o.yaw)
    for x, y in e.success_points:
        lx, ly = c * (x - o.position[0]) + s * (y - o.position[1]), -s * (x - o.position[0]) + c * (y - o.position[1])
        d = math.hypot(max(abs(lx) - o.size[0] / 2, 0), max(abs(ly) - o.size[1] / 2, 0))
        assert d <= SUCCESS_RADIUS + 1e-6


def test_task_specific_goals(episodes):
    for e in episodes["objectnav"]:
        assert e.object_category in OBJECTNAV_CATEGORIES
        targets = set(e.target_instance_ids)
        scene = e.scene()
        assert targets <= {o.instance_id for o in scene.objects if o.category == e.object_category}
    for e in episodes["ovon"]:
        assert e.object_category not in OBJECTNAV_CATEGORIES
    for e in episodes["textnav"]:
        scene = e.scene()
        target = scene.object(e.target_instance_ids[0])
        assert e.goal_text == describe_instance(scene, target)
        assert target.color in e.goal_text and scene.room(target.room_id).room_type.replace("_", " ") in e.goal_text
    for e in episodes["iin"]:
        scene = e.scene()
        target = scene.object(e.target_instance_ids[0])
        assert e.distractor_ids
        for d in e.distractor_ids:
            other = scene.object(d)
            assert other.category == target.category and (other.color, other.material) != (target.color, target.material)


def test_text_descriptions_single_out_one_instance(episodes):
    from navcore.sim.episodes import _matches

    for e in episodes["textnav"]:
        scene = e.scene()
        target = scene.object(e.target_instance_ids[0])
        room = scene.room(target.room_id).room_type
        # reparse what the text says and count who fits it
        words = e.goal_text
        material = target.material if f" {target.material} " in words else None
        relation = None
        for rel in ("on the ", "next to the "):
            if rel in words:
                other = words.split(rel)[1].split(" in the ")[0].replace(" ", "_")
                relation = (rel.split(" the")[0], other)
        fits = [o for o in scene.objects if _matches(scene, o, target.category, target.color, material, relation, room)]
        assert [o.instance_id for o in fits] == [target.instance_id]


def test_iin_goal_image_shows_the_target_and_is_registered(episodes):
    e = episodes["iin"][0]
    world = World(e.scene(), PRESETS["habitat"], e.start_pose)
    goal = e.goal(world).validate()
    assert goal.kind == "image" and goal.image.shape == (480, 640, 3)
    truth = world.truth.lookup(goal.image)
    assert truth is not None
    frac = (truth.instance_ids == e.target_instance_ids[0]).mean()
    assert frac >= 0.02
    # the goal image stays known for the whole episode, past the recent-frame buffer
    for _ in range(70):
        world.truth.register_frame(np.zeros((4, 4, 3), np.uint8) + _ % 200, np.zeros((4, 4), np.int32))
    assert world.truth.lookup(goal.image) is not None and world.truth.lookup(goal.image.copy()) is not None
    assert world.truth.lookup(goal.image[100:200, 100:200]).offset == (100, 100)
    cat_goal = [x for x in episodes["objectnav"]][0].goal(world)
    assert cat_goal.kind == "category" and cat_goal.category in OBJECTNAV_CATEGORIES


def test_habitat_frame_mapping():
    # our +y (north) is Habitat's -z; heights go to Habitat's y
    assert to_habitat(1.0, 2.0, 0.5) == [1.0, 0.5, -2.0]
    assert from_habitat([1.0, 0.5, -2.0]) == (1.0, 2.0, 0.5)
    # yaw = pi/2 (facing our +y) is Habitat's identity rotation (facing -z)
    assert yaw_to_quaternion(math.pi / 2) == pytest.approx([0.0, 0.0, 0.0, 1.0])
    for yaw in np.linspace(-math.pi + 0.01, math.pi - 0.01, 13):
        q = yaw_to_quaternion(yaw)
        assert np.linalg.norm(q) == pytest.approx(1.0)
        assert quaternion_to_yaw(q) == pytest.approx(yaw, abs=1e-9)
        # the agent's forward (-z rotated by q about y) is our heading
        theta = 2 * math.atan2(q[1], q[3])
        fwd_hab = (-math.sin(theta), 0.0, -math.cos(theta))
        fx, fy, _ = from_habitat(fwd_hab)
        assert (fx, fy) == pytest.approx((math.cos(yaw), math.sin(yaw)), abs=1e-9)


def test_json_gz_round_trip_in_habitat_layout(tmp_path, episodes):
    eps = [e for t in TASKS for e in episodes[t][:2]]
    path = tmp_path / "eps.json.gz"
    save_episodes(path, eps)
    with gzip.open(path, "rt") as fh:
        raw = json.load(fh)
    assert {"episodes", "goals_by_category", "category_to_task_category_id"} <= set(raw)
    d = raw["episodes"][0]
    for key in ("episode_id", "scene_id", "start_position", "start_rotation", "object_category", "info"):
        assert key in d
    assert len(d["start_rotation"]) == 4 and d["start_position"][1] == 0.0
    assert "geodesic_distance" in d["info"]
    # every goal object has its position, in Habitat's y-up frame (height in y)
    goal = raw["goals_by_category"][f"{d['scene_id']}_{d['object_category']}"][0]
    obj = eps[0].scene().object(goal["object_id"])
    assert goal["position"] == pytest.approx([obj.position[0], obj.position[2], -obj.position[1]])
    back = load_episodes(path)
    assert len(back) == len(eps)
    for a, b in zip(eps, back, strict=True):
        assert b.start_position == pytest.approx(a.start_position, abs=1e-9)
        assert math.remainder(a.start_yaw - b.start_yaw, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
        assert (a.task, a.object_category, a.target_instance_ids, a.goal_text) == (b.task, b.object_category, b.target_instance_ids, b.goal_text)
        assert b.success_points == a.success_points and b.geodesic_distance == a.geodesic_distance
        assert b.goal_image_pose == a.goal_image_pose and b.distractor_ids == a.distractor_ids


def test_reads_a_plain_habitat_objectnav_file(tmp_path):
    data = {
        "episodes": [{
            "episode_id": "7", "scene_id": "hm3d/xyz.basis.glb", "start_position": [1.0, 0.1, -2.0],
            "start_rotation": [0.0, 0.0, 0.0, 1.0], "info": {"geodesic_distance": 4.2}, "goals": [],
            "object_category": "chair",
        }],
        "goals_by_category": {"hm3d/xyz.basis.glb_chair": [{
            "object_id": 42, "object_category": "chair", "position": [3.0, 0.5, -4.0],
            "view_points": [{"agent_state": {"position": [3.5, 0.1, -4.0], "rotation": [0, 0, 0, 1]}}],
        }]},
    }
    path = tmp_path / "h.json.gz"
    with gzip.open(path, "wt") as fh:
        json.dump(data, fh)
    (e,) = load_episodes(path)
    assert e.task == "objectnav" and e.start_position == pytest.approx((1.0, 2.0))
    assert e.start_yaw == pytest.approx(math.pi / 2)
    assert e.target_instance_ids == [42] and e.success_points == [pytest.approx((3.5, 4.0))]
    assert e.geodesic_distance == 4.2 and e.start_pose == Pose2D(1.0, 2.0, e.start_yaw)


def test_bad_episode_files_name_the_file_and_problem(tmp_path):
    p = tmp_path / "x.json.gz"
    p.write_text("not gzip")
    with pytest.raises(EpisodeError, match="x.json.gz: not a readable"):
        load_episodes(p)
    q = tmp_path / "y.json"
    q.write_text('{"foo": 1}')
    with pytest.raises(EpisodeError, match="y.json: not an episode file"):
        load_episodes(q)
    q.write_text('{"episodes": [{"episode_id": 1}]}')
    with pytest.raises(EpisodeError, match="episode 0 is malformed"):
        load_episodes(q)
    with pytest.raises(EpisodeError, match="unknown task"):
        generate_episodes("pointnav", range(1), 1)


def test_iin_goal_images_are_pictures_of_their_target(episodes):
    """The target is not only visible: it covers more of the picture's centre than any neighbour."""
    from navcore.sim.vlm_perception import dominant_id

    for e in episodes["iin"]:
        world = World(e.scene(), PRESETS["habitat"], e.start_pose)
        goal = e.goal(world)
        truth = world.truth.lookup(goal.image)
        assert dominant_id(truth.instance_ids) == e.target_instance_ids[0], e.episode_id
