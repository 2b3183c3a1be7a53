"""World: footprint collisions, actions, limits, lidar, geodesics, the Robot protocol."""

import math

import numpy as np
import pytest

from navcore.embodiment import PRESETS, Embodiment
from navcore.sim.generate import generate_house
from navcore.sim.scene import Room, Scene, Wall
from navcore.sim.world import SimRobot, World
from navcore.types import DiscreteAction, Pose2D, Robot, VelocityCommand

HABITAT = PRESETS["habitat"]
GO2 = PRESETS["go2"]
TINY = Embodiment("tiny", 0.01, 0.01, 0.02, v_max=1.0, w_max=1.0, a_v_max=1.0, a_w_max=1.0)


def box_room(w: float = 6.0, h: float = 4.0, inner: list[Wall] | None = None) -> Scene:
    """A closed rectangular room with walls on its outline (0.1 m thick, centred on the outline)."""
    walls = [Wall((0, 0), (w, 0)), Wall((w, 0), (w, h)), Wall((0, h), (w, h)), Wall((0, 0), (0, h))] + (inner or [])
    return Scene("box", rooms=[Room("r", "office", [(0, 0), (w, 0), (w, h), (0, h)])], walls=walls, bounds=(-0.5, -0.5, w + 0.5, h + 0.5))


def test_forward_steps_stop_at_a_wall_and_count_one_collision():
    # wall centre line x = 1.6 -> face at 1.55; Habitat disc radius 0.18
    scene = box_room(inner=[Wall((1.6, 0.0), (1.6, 4.0))])
    w = World(scene, HABITAT, Pose2D(0.5, 2.0, 0.0))
    for _ in range(3):
        r = w.step_discrete(DiscreteAction.MOVE_FORWARD)
        assert not r.collided and r.moved == pytest.approx(0.25)
    assert w.pose.x == pytest.approx(1.25)
    r = w.step_discrete(DiscreteAction.MOVE_FORWARD)  # 1.50 + 0.18 > 1.55: blocked
    assert r.collided and w.collisions == 1
    # it stopped at the last free 5 cm sub-step: front edge short of the wall face
    assert 1.25 <= w.pose.x <= 1.55 - 0.18 + 1e-9
    assert w.path_length == pytest.approx(w.pose.x - 0.5)
    w.step_discrete(DiscreteAction.TURN_LEFT)
    assert w.pose.yaw == pytest.approx(math.radians(30))


def test_a_long_body_cannot_turn_in_a_corridor_a_disc_can():
    # corridor 0.6 m wide between walls at y = 1.7 and y = 2.3 (faces at 1.75 / 2.25)
    scene = box_room(inner=[Wall((0.5, 1.7), (5.5, 1.7)), Wall((0.5, 2.3), (5.5, 2.3))])
    go2 = World(scene, GO2, Pose2D(3.0, 2.0, 0.0))  # 0.70 x 0.31: fits lengthwise
    assert not go2.collides(go2.pose)
    r = go2.step_discrete(DiscreteAction.TURN_LEFT)
    assert r.collided and go2.pose.yaw == pytest.approx(0.0) and go2.collisions == 1
    disc = World(scene, HABITAT, Pose2D(3.0, 2.0, 0.0))
    assert not disc.step_discrete(DiscreteAction.TURN_LEFT).collided


def test_velocity_commands_respect_speed_and_acceleration_limits():
    w = World(box_room(), HABITAT, Pose2D(1.0, 2.0, 0.0), dt=0.1)
    w.step_velocity(10.0, 0.0)
    assert w.velocity[0] == pytest.approx(HABITAT.a_v_max * 0.1)  # accelerating from rest
    for _ in range(30):
        w.step_velocity(10.0, 0.0)
    assert w.velocity[0] == pytest.approx(HABITAT.v_max)
    w.step_velocity(-1.0, 0.0)  # no reversing: v_min = 0, and braking is limited too
    assert w.velocity[0] == pytest.approx(HABITAT.v_max - HABITAT.a_v_max * 0.1)
    # a pure turn follows w = a_w * t and does not move the centre
    w2 = World(box_room(), HABITAT, Pose2D(3.0, 2.0, 0.0), dt=0.1)
    w2.step_velocity(0.0, 5.0)
    assert w2.pose.yaw == pytest.approx(HABITAT.a_w_max * 0.1 * 0.1) and w2.pose.x == pytest.approx(3.0)


def test_driving_into_a_wall_with_velocity_is_a_collision_and_zeroes_speed():
    w = World(box_room(), HABITAT, Pose2D(5.0, 2.0, 0.0), dt=0.5)
    hits = 0
    for _ in range(10):
        hits += w.step_velocity(0.5, 0.0).collided
    assert hits >= 1 and w.collisions == hits
    assert w.pose.x + 0.18 <= 5.95 + 1e-9  # never inside the wall (face at 5.95)
    assert w.velocity == (0.0, 0.0) or w.velocity[0] < 0.5


def test_lidar_sees_the_walls_at_their_distance():
    w = World(box_room(), HABITAT, Pose2D(2.0, 1.0, 0.0))
    angles, ranges = w.lidar_scan()
    assert len(angles) == HABITAT.lidar_beams
    ahead = ranges[np.argmin(np.abs(angles))]
    assert ahead == pytest.approx(5.95 - 2.0, abs=0.06)  # east wall face, within a cell
    right = ranges[np.argmin(np.abs(angles + math.pi / 2))]
    assert right == pytest.approx(1.0 - 0.05, abs=0.06)
    pts = w.lidar_points()
    assert pts.shape[1] == 2 and len(pts) == len(angles)  # closed room: every beam returns
    # robot frame: the wall ahead is at +x, the wall to the right at -y
    assert pts[np.argmin(np.abs(angles))][0] > 3.8 and pts[np.argmin(np.abs(angles + math.pi / 2))][1] < -0.8


def test_geodesic_distance_around_a_wall_matches_hand_computation():
    # wall x = 3 from y = 0 to y = 3 (faces 2.95 / 3.05); gap above it up to y = 4
    scene = box_room(inner=[Wall((3.0, 0.0), (3.0, 3.0))])
    w = World(scene, TINY, Pose2D(1.0, 1.0, 0.0))
    a, b = (1.0, 1.0), (5.0, 1.0)
    # a tiny body hugs the wall end: A -> (2.95, 3) -> (3.05, 3) -> B
    hand = math.hypot(2.95 - 1.0, 3.0 - 1.0) + 0.1 + math.hypot(5.0 - 3.05, 3.0 - 1.0)
    assert w.geodesic_distance(a, b) == pytest.approx(hand, rel=0.03)
    # in free space geodesic = Euclidean
    assert w.geodesic_distance((0.5, 3.5), (5.5, 3.5)) == pytest.approx(5.0, rel=0.01)
    # a Habitat disc also passes, on a longer path
    hw = World(scene, HABITAT, Pose2D(1.0, 1.0, 0.0))
    assert hand < hw.geodesic_distance(a, b) < hand + 1.0


def test_a_gap_narrower_than_the_body_is_not_a_path():
    # a wall across the room with a 0.3 m gap: the tiny body passes, the 0.36 m disc does not
    scene = box_room(inner=[Wall((3.0, 0.0), (3.0, 1.85)), Wall((3.0, 2.15), (3.0, 4.0))])
    assert math.isfinite(World(scene, TINY, Pose2D(1, 1, 0)).geodesic_distance((1, 2), (5, 2)))
    hw = World(scene, HABITAT, Pose2D(1, 1, 0))
    assert hw.geodesic_distance((1, 2), (5, 2)) == math.inf
    field, meta = hw.geodesic_field([(5.0, 2.0)])
    assert meta["resolution"] == pytest.approx(0.05)
    row, col = hw.occupancy.world_to_cell(1.0, 2.0)
    assert field[row, col] == math.inf


def test_sim_robot_is_a_robot_and_observes_without_truth():
    scene = generate_house(0)
    world = World(scene, HABITAT, Pose2D(0, 0, 0))
    x, y = world.sample_navigable(np.random.default_rng(1))
    world = World(scene, HABITAT, Pose2D(x, y, 0.0))
    robot = SimRobot(world)
    assert isinstance(robot, Robot)
    obs = robot.observe()
    assert obs.rgb.shape == (480, 640, 3) and obs.rgb.dtype == np.uint8
    assert obs.depth.shape == (480, 640) and obs.depth.dtype == np.float32
    assert obs.points is not None and obs.points.shape[1] == 2
    assert not hasattr(obs, "instance_ids")
    # the frame is registered with the truth handle, crops resolve to it
    truth = world.truth.lookup(obs.rgb[100:200, 100:300])
    assert truth is not None and truth.offset == (100, 100) and truth.instance_ids.shape == (100, 200)
    robot.act(VelocityCommand(0.3, 0.0))
    assert world.time == pytest.approx(0.1)
    robot.act(DiscreteAction.STOP)
    assert world.stopped
    with pytest.raises(TypeError):
        robot.act("forward")


def test_world_steps_are_fast_enough_for_benchmarks():
    """Regression guard, generous on a busy machine; the benchmark measures the real figure."""
    import time

    scene = generate_house(1)
    w = World(scene, HABITAT, Pose2D(0, 0, 0))
    x, y = w.sample_navigable(np.random.default_rng(0))
    w = World(scene, HABITAT, Pose2D(x, y, 0.0))
    t = time.perf_counter()
    for k in range(300):
        w.step_discrete(DiscreteAction.MOVE_FORWARD if k % 4 else DiscreteAction.TURN_LEFT)
    assert (time.perf_counter() - t) / 300 < 0.005


def test_free_poses_for_long_bodies_and_backing_out_of_an_overlap():
    scene = generate_house(3)
    rng = np.random.default_rng(0)
    w = World(scene, GO2, Pose2D(0, 0, 0))
    for _ in range(20):
        assert not w.collides(w.sample_free_pose(rng))
    # a Go2 whose rear overlaps a wall (rear edge at 6.0, face at 5.95), facing away from it:
    # it can drive off; driving further into the wall stays blocked
    box = box_room()
    stuck = World(box, GO2, Pose2D(5.65, 2.0, math.pi))
    assert stuck.collides(stuck.pose)
    r = stuck.step_discrete(DiscreteAction.MOVE_FORWARD)
    assert not r.collided and stuck.pose.x == pytest.approx(5.4) and not stuck.collides(stuck.pose)
    nose_in = World(box, GO2, Pose2D(5.65, 2.0, 0.0))
    assert nose_in.step_discrete(DiscreteAction.MOVE_FORWARD).collided and nose_in.pose.x == pytest.approx(5.65)


def test_sliding_along_a_wall_is_opt_in():
    from navcore.sim.world import WorldConfig

    # heading 30 deg into the north wall (face at y = 3.95): blocked, or sliding east along it
    start = Pose2D(2.0, 3.6, math.radians(30))
    plain = World(box_room(), HABITAT, start)
    for _ in range(3):
        plain.step_discrete(DiscreteAction.MOVE_FORWARD)
    slide = World(box_room(), HABITAT, start, config=WorldConfig(allow_sliding=True))
    for _ in range(3):
        slide.step_discrete(DiscreteAction.MOVE_FORWARD)
    assert plain.collisions >= 1 and slide.collisions >= 1  # a slide is still a collision
    assert slide.pose.x > plain.pose.x + 0.2  # it kept going along the wall
    assert not slide.collides(slide.pose) and slide.pose.y <= 3.95 - 0.18 + 1e-9


def test_sensor_noise_is_seeded_and_off_by_default():
    from navcore.sim.world import WorldConfig

    scene = generate_house(0)
    base = World(scene, HABITAT, Pose2D(0, 0, 0))
    x, y = base.sample_navigable(np.random.default_rng(2))
    clean = World(scene, HABITAT, Pose2D(x, y, 0.0)).observe()
    cfg = WorldConfig(depth_noise=0.02, rgb_noise=4.0)
    a = World(scene, HABITAT, Pose2D(x, y, 0.0), seed=5, config=cfg)
    oa = a.observe()
    ob = World(scene, HABITAT, Pose2D(x, y, 0.0), seed=5, config=cfg).observe()
    assert np.array_equal(oa.depth, ob.depth) and np.array_equal(oa.rgb, ob.rgb)
    rel = (oa.depth[clean.depth > 0] / clean.depth[clean.depth > 0]) - 1
    assert abs(rel.std() - 0.02) < 0.004 and (oa.depth[clean.depth == 0] == 0).all()
    assert 2.0 < np.abs(oa.rgb.astype(int) - clean.rgb.astype(int)).mean() < 6.0
    assert a.truth.lookup(oa.rgb) is not None  # the noisy image is what the truth knows
