"""Moving-obstacle tracking in the scan and the guard that steps out of a walker's way."""

import math

import numpy as np
import pytest

from navcore.cerebellum.crowd import CrowdConfig, CrowdGuard, ScanTracker, segment_scan, segments

BEAMS = np.linspace(-math.pi, math.pi, 180, endpoint=False)


def scan(pose, discs=(), walls_y=(), walls_x=(), max_range=8.0):
    """Robot-frame points of a 180-beam lidar at ``pose`` among discs ((x, y, r) world) and walls y = c
    and x = c."""
    x0, y0, yaw = pose
    ang = yaw + BEAMS
    dx, dy = np.cos(ang), np.sin(ang)
    t = np.full(len(BEAMS), np.inf)
    for cx, cy, r in discs:
        ox, oy = x0 - cx, y0 - cy
        b = ox * dx + oy * dy
        c = ox * ox + oy * oy - r * r
        disc = b * b - c
        hit = np.where(disc >= 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
        t = np.minimum(t, np.where(hit > 0, hit, np.inf))
    for wy in walls_y:
        with np.errstate(divide="ignore", invalid="ignore"):
            hit = (wy - y0) / dy
        t = np.minimum(t, np.where(hit > 0, hit, np.inf))
    for wx in walls_x:
        with np.errstate(divide="ignore", invalid="ignore"):
            hit = (wx - x0) / dx
        t = np.minimum(t, np.where(hit > 0, hit, np.inf))
    ok = t < max_range
    return np.stack([t[ok] * np.cos(BEAMS[ok]), t[ok] * np.sin(BEAMS[ok])], axis=1)


def test_segments_split_at_range_jumps_and_join_across_the_back():
    pts = scan((0.0, 0.0, 0.0), discs=[(2.0, 0.0, 0.25)], walls_x=[-1.5])
    segs = segments(pts, CrowdConfig())
    assert segment_scan(pts, CrowdConfig())[2] == pytest.approx(2 * math.pi / 180)
    assert sorted(np.concatenate(segs).tolist()) == list(range(len(pts)))  # every point in one segment
    on_disc = np.flatnonzero(np.hypot(pts[:, 0] - 2.0, pts[:, 1]) < 0.26)
    assert any(set(s.tolist()) == set(on_disc.tolist()) for s in segs)  # the disc is one segment, alone
    behind = int(np.argmin(np.hypot(pts[:, 0] + 1.5, pts[:, 1])))
    wall = next(s for s in segs if behind in s)
    assert pts[wall, 1].min() < -1.0 and pts[wall, 1].max() > 1.0  # one segment across the beams' +-pi seam


def test_tracker_finds_a_walker_and_its_velocity_but_not_the_wall_or_a_box():
    tr = ScanTracker()
    v_true = np.array([0.3, 0.8])
    for k in range(10):
        t = 0.1 * k
        person = (2.0 + v_true[0] * t, -1.0 + v_true[1] * t, 0.25)
        box = (1.0, 1.5, 0.3)  # standing still
        moving, mask = tr.update(scan((0.0, 0.0, 0.0), [person, box], walls_y=[-2.5]), (0.0, 0.0, 0.0), t)
    assert len(moving) == 1
    x, y, vx, vy, r = moving[0]
    assert math.hypot(x - person[0], y - person[1]) < 0.1  # the centre, not the visible side
    assert np.allclose([vx, vy], v_true, atol=0.1)
    assert 0.15 < r < 0.35
    assert 0 < mask.sum() < 20  # only the walker's points


def test_tracker_on_a_moving_robot_reports_world_motion_in_the_robot_frame():
    """Odometry is taken out: a robot driving and turning past a standing box sees no moving obstacle, and a
    walker's velocity comes back in the current robot axes."""
    tr = ScanTracker()
    for k in range(12):
        t = 0.1 * k
        pose = (0.05 * k, 0.0, 0.04 * k)  # 0.5 m/s, turning left
        moving, _ = tr.update(scan(pose, [(2.5, 0.8, 0.3)], walls_y=[-2.0]), pose, t)
        assert len(moving) == 0
    tr = ScanTracker()
    for k in range(12):
        t = 0.1 * k
        pose = (0.0, 0.05 * k, math.pi / 2)  # driving forward, facing +y
        moving, _ = tr.update(scan(pose, [(1.5 - 0.8 * t, 3.0, 0.25)]), pose, t)  # a walker crossing ahead
    assert len(moving) == 1
    # world velocity (-0.8, 0) is (0, +0.8) in a frame facing +y
    assert np.allclose(moving[0, 2:4], [0.0, 0.8], atol=0.12)


def _guard_after(walker_start, walker_v, pose=(0.0, 0.0, 0.0), frames=8):
    g = CrowdGuard(np.array([0.3, 0.3, 0.2]), np.array([0.8, 1.5, 1.0, 2.0]), 0.1, v_min=-0.3)
    for k in range(frames):
        t = 0.1 * k
        person = (walker_start[0] + walker_v[0] * t, walker_start[1] + walker_v[1] * t, 0.25)
        g.observe(scan(pose, [person], walls_y=[-3.0, 3.0]), pose, t)
    return g


def test_guard_passes_a_command_that_keeps_clear():
    g = _guard_after((3.0, 2.5), (0.0, -0.8))  # a walker crossing 3 m ahead
    assert len(g.moving) == 1
    desired = np.array([0.0, 0.0])  # standing well short of its line
    assert np.array_equal(g.guard(desired, np.zeros(2), np.array([5.0, 0.0])), desired)
    assert g.interventions == 0


def test_guard_steps_out_of_a_walkers_line_instead_of_standing_in_it():
    # a walker 1.9 m to the left, coming straight at the robot at 1 m/s; the planner wants to stand still
    g = _guard_after((0.0, 2.6), (0.0, -1.0))
    assert len(g.moving) == 1
    out = g.guard(np.zeros(2), np.zeros(2), np.array([5.0, 0.0]))
    assert g.interventions == 1
    assert abs(out[0]) > 0.1  # it moves along x, out of the walker's line
    from navcore.cerebellum.world import execute_then_brake as rollout

    xs, ys, ths = rollout(np.array([out, [0.0, 0.0]]), np.zeros(2), g.limits, 0.1, g.v_min, 2.0, 1.0)
    clear = g._moving_clearance(xs, ys, ths)
    assert clear[0] > clear[1] + 0.1 and clear[1] < 0.0  # standing would be a hit; the chosen move is not


def test_guard_never_steps_into_a_wall_to_dodge():
    # the same walker, but a wall 0.35 m ahead and one 0.35 m behind: only sideways-free moves are allowed
    g = CrowdGuard(np.array([0.3, 0.3, 0.2]), np.array([0.8, 1.5, 1.0, 2.0]), 0.1, v_min=-0.3)
    for k in range(8):
        t = 0.1 * k
        pts = scan((0.0, 0.0, 0.0), [(0.0, 2.6 - 1.0 * t, 0.25)])
        wall = np.array([[x, y] for x in (0.65, -0.65) for y in np.linspace(-1.0, 1.0, 21)])
        g.observe(np.concatenate([pts, wall]), (0.0, 0.0, 0.0), t)
    out = g.guard(np.zeros(2), np.zeros(2), np.array([5.0, 0.0]))
    from navcore.cerebellum.world import execute_then_brake as rollout

    xs, ys, ths = rollout(out[None], np.zeros(2), g.limits, 0.1, g.v_min, 2.0, 1.0)
    _, static = g._static_clearance(xs, ys, ths)
    assert static[0] > 0.02


def test_rollout_matches_stepping_the_acceleration_limits():
    from navcore.cerebellum.world import accel_limited
    from navcore.cerebellum.world import execute_then_brake as rollout

    limits = np.array([0.8, 1.5, 1.0, 2.0])
    rng = np.random.default_rng(3)
    cmds = np.stack([rng.uniform(-0.5, 1.0, 20), rng.uniform(-2.0, 2.0, 20)], axis=1)
    vel = np.array([0.5, -0.7])
    xs, ys, ths = rollout(cmds, vel, limits, 0.1, -0.3, 2.0, 1.0)
    for i, cmd in enumerate(cmds):
        v, pose = vel.copy(), np.zeros(3)
        for k in range(20):
            v = accel_limited(cmd if k < 10 else np.zeros(2), v, limits, 0.1, -0.3)
            mid = pose[2] + 0.5 * v[1] * 0.1
            pose += [v[0] * 0.1 * math.cos(mid), v[0] * 0.1 * math.sin(mid), v[1] * 0.1]
            assert np.allclose([xs[i, k], ys[i, k], ths[i, k]], pose, atol=1e-9)


def test_planners_carry_the_guard_where_documented():
    from navcore.cerebellum.planner import make_planner
    from navcore.embodiment import PRESETS

    go2 = PRESETS["go2"]
    assert make_planner("drl", go2).crowd is not None  # the shipped planner
    assert make_planner("drl", go2, shield=False).crowd is None  # the policy alone (drl-raw)
    assert make_planner("dwa", go2).crowd is None  # the classical baseline
    assert make_planner("dwa", go2, crowd=True).crowd is not None
    assert make_planner("drl", go2, crowd=False).crowd is None


def _drive_past_walker(planner, walker_x=1.6, steps=80):
    """The robot drives to (5, 0) while a walker comes down x = walker_x at 1 m/s, timed to meet it; returns
    the smallest footprint-to-walker distance over the run."""
    from navcore.cerebellum.world import point_rect_distance
    from navcore.types import Observation, Pose2D

    lf, lr, wh = planner.dims
    pose, vel, worst = np.zeros(3), np.zeros(2), np.inf
    cam = planner.embodiment.camera()
    for k in range(steps):
        t = 0.1 * k
        walker = (walker_x, 2.6 - 1.0 * t, 0.25)
        pts = scan(tuple(pose), [walker], walls_y=[-2.5, 3.5])
        obs = Observation(np.zeros((1, 1, 3), np.uint8), np.zeros((1, 1), np.float32), Pose2D(*pose), cam, t,
                          points=pts, velocity=(float(vel[0]), float(vel[1])))
        cmd = planner.plan(obs, (5.0, 0.0))
        vel = np.array([cmd.v, cmd.w])
        mid = pose[2] + 0.5 * cmd.w * 0.1
        pose = pose + [cmd.v * 0.1 * math.cos(mid), cmd.v * 0.1 * math.sin(mid), cmd.w * 0.1]
        w_now = (walker_x, 2.6 - 1.0 * (t + 0.1))
        dx, dy = w_now[0] - pose[0], w_now[1] - pose[1]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        worst = min(worst, float(point_rect_distance(c * dx + s * dy, -s * dx + c * dy, lf, lr, wh)) - 0.25)
    return worst


@pytest.mark.parametrize("name", ["drl", "dwa"])
def test_with_the_guard_a_walker_timed_to_meet_the_robot_does_not(name):
    from navcore.cerebellum.planner import make_planner
    from navcore.embodiment import PRESETS

    body = PRESETS["go2"]
    assert _drive_past_walker(make_planner(name, body, crowd=False)) < 0.0  # unguarded, the walker hits it
    guarded = make_planner(name, body, crowd=True)
    assert _drive_past_walker(guarded) > 0.05
    assert guarded.crowd.interventions > 0


def test_closed_loop_result_files_record_the_guard():
    from navcore.evaluate import planner_provenance

    drl, dwa = planner_provenance("drl"), planner_provenance("dwa")
    assert drl["crowd"] is True and drl["crowd_config"]["safe"] == CrowdConfig().safe
    assert dwa["crowd"] is False and "crowd_config" not in dwa


def test_a_forward_depth_band_tracks_a_walker_inside_its_view_only():
    """A 120 deg sensor: bearings outside its view are unknown (not free), so nothing there counts as moved."""
    tr = ScanTracker()
    for k in range(10):
        t = 0.1 * k
        pts = scan((0.0, 0.0, 0.0), [(2.5, 1.2 - 0.8 * t, 0.25)], walls_x=[4.0])
        pts = pts[np.abs(np.arctan2(pts[:, 1], pts[:, 0])) < math.radians(60)]
        moving, mask = tr.update(pts, (0.0, 0.0, 0.0), t)
    assert len(moving) == 1 and np.allclose(moving[0, 2:4], [0.0, -0.8], atol=0.12)


def test_tracker_takes_bad_scans_without_complaint():
    tr = ScanTracker()
    for t, pts in enumerate([None, np.zeros((0, 2)), np.array([[np.nan, 1.0], [np.inf, 0.0], [1.0, 0.0]]),
                             np.array([[1.0, 0.0]] * 5)]):
        moving, mask = tr.update(pts, (0.0, 0.0, 0.0), 0.1 * t)
        assert moving.shape[1] == 5 and len(mask) == (0 if pts is None else len(pts))
    moving, _ = tr.update(np.array([[1.0, 0.0]]), (0.0, 0.0, 0.0), 0.0)  # a clock that went back: one period on
    assert tr.last_time > 0.3


@pytest.mark.parametrize("name", ["drl", "dwa"])
def test_a_command_the_guard_picks_still_passes_the_footprint_filter(name):
    # The guard's static check leaves out the points it tracks as moving; a wall piece taken for a walker
    # once let it send a 1.2x0.8 body into a door frame. Whatever it picks is filtered against the whole scan.
    from navcore.cerebellum.planner import make_planner
    from navcore.embodiment import PRESETS
    from navcore.types import Observation, Pose2D

    body = PRESETS["go2"]
    planner = make_planner(name, body, crowd=True)
    v_max = float(planner.limits[0])

    def reckless(desired, vel, goal):  # a guard whose pick drives on at full speed
        planner.crowd.interventions += 1
        return np.array([v_max, 0.0])

    planner.crowd.guard = reckless
    lf = float(planner.dims[0])
    vel = (0.6 * v_max, 0.0)
    pts = scan((0.0, 0.0, 0.0), walls_x=[lf + 0.15])  # a wall 0.15 m ahead of the front, the robot driving at it
    obs = Observation(np.zeros((1, 1, 3), np.uint8), np.zeros((1, 1), np.float32), Pose2D(0.0, 0.0, 0.0),
                      body.camera(), 0.0, points=pts, velocity=vel)
    cmd = planner.plan(obs, (5.0, 0.0))
    assert planner.crowd.interventions >= 1
    from navcore.cerebellum.shield import SafetyShield, ShieldConfig

    check = SafetyShield(planner.dims, planner.limits, 0.1, v_min=body.v_min)
    _, clear = check.clearances(pts, np.array([[cmd.v, cmd.w], [v_max, 0.0]]), np.array(vel))
    assert clear[0] > ShieldConfig().margin  # what goes out keeps the filter's margin ...
    assert clear[1] < ShieldConfig().margin  # ... which the guard's own pick would not have
