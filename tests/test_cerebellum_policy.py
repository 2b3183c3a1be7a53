"""PointNet invariances, the numpy inference pass, and the planners' limits."""

import math
import time

import numpy as np
import pytest
import torch

from navcore.cerebellum.features import sector_points, state_vector
from navcore.cerebellum.planner import DRLPlanner, DWAPlanner, PlannerConfig, StraightPlanner
from navcore.cerebellum.policy import Actor, NetConfig, NumpyPolicy, PointEncoder, export_actor
from navcore.cerebellum.world import accel_limited
from navcore.embodiment import PRESETS, parse_body
from navcore.types import CameraIntrinsics, CameraSpec, Observation, Pose2D

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def weights(tmp_path_factory):
    torch.manual_seed(3)
    cfg = NetConfig()
    enc, actor = PointEncoder(cfg), Actor(cfg)
    path = tmp_path_factory.mktemp("w") / "policy.npz"
    export_actor(enc, actor, path, cfg)
    return enc, actor, path


def room_scan(n_beams: int, fov_deg: float = 360.0) -> np.ndarray:
    """Robot at (1, 0.5) in a 4 x 3 m room with a 0.4 m box; exact ray casts, robot-frame points."""
    ang = np.linspace(-math.pi, math.pi, n_beams, endpoint=False) + math.pi / n_beams
    ang = ang[np.abs(ang) <= math.radians(fov_deg) / 2]
    ox, oy = 1.0, 0.5
    c, s = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 0, (4.0 - ox) / c, np.where(c < 0, (0.0 - ox) / c, np.inf))
        ty = np.where(s > 0, (3.0 - oy) / s, np.where(s < 0, (0.0 - oy) / s, np.inf))
        t = np.minimum(tx, ty)
        # box [2, 2.4] x [0.3, 0.7]: slab test
        t1x, t2x = (2.0 - ox) / c, (2.4 - ox) / c
        t1y, t2y = (0.3 - oy) / s, (0.7 - oy) / s
        tmin = np.maximum(np.minimum(t1x, t2x), np.minimum(t1y, t2y))
        tmax = np.minimum(np.maximum(t1x, t2x), np.maximum(t1y, t2y))
    hit = (tmax >= tmin) & (tmin > 0)
    t = np.where(hit, np.minimum(t, tmin), t)
    return np.stack([t * c, t * s], 1)


def test_encoder_invariant_to_point_order_and_duplicates(weights):
    enc, _, path = weights
    rng = np.random.default_rng(0)
    phi = torch.tensor(rng.uniform(-3, 3, (1, 90)), dtype=torch.float32)
    d = torch.tensor(rng.uniform(0.3, 6, (1, 90)), dtype=torch.float32)
    dims = torch.tensor([[0.3, 0.2, 0.25]])
    base = enc(phi, d, dims)
    perm = torch.randperm(90)
    assert torch.allclose(enc(phi[:, perm], d[:, perm], dims), base, atol=1e-6)
    # 720 points: the same 90 repeated 8 times -> the same feature
    assert torch.allclose(enc(phi.repeat(1, 8), d.repeat(1, 8), dims), base, atol=1e-6)
    pol = NumpyPolicy(path)
    f = pol.encode(phi[0].numpy().astype(np.float64), d[0].numpy().astype(np.float64), dims[0].numpy().astype(np.float64))
    np.testing.assert_allclose(f, base[0].detach().numpy(), atol=1e-4)


def test_numpy_policy_equals_torch_actor(weights):
    enc, actor, path = weights
    pol = NumpyPolicy(path)
    rng = np.random.default_rng(2)
    phi, d = rng.uniform(-3, 3, 40), rng.uniform(0.2, 7, 40)
    dims = np.array([0.4, 0.3, 0.3])
    state = state_vector(np.array([2.0, 1.0]), np.array([0.2, 0.1]), np.array([0.8, 1.2, 1.0, 2.0]), dims)
    with torch.no_grad():
        t = lambda a: torch.tensor(a[None], dtype=torch.float32)  # noqa: E731
        mean, _ = actor(enc(t(phi), t(d), t(dims)), t(state))
    np.testing.assert_allclose(pol.act(phi, d, dims, state), torch.tanh(mean)[0].numpy(), atol=1e-4)


def test_scan_density_and_field_of_view(weights):
    """A 90-beam and a 720-beam scan of one room give (nearly) the same action; a 120 deg FOV works."""
    _, _, path = weights
    pol = NumpyPolicy(path)
    dims = np.array([0.35, 0.35, 0.155])
    state = state_vector(np.array([2.0, 0.0]), np.zeros(2), np.array([0.6, 1.2, 1.0, 2.5]), dims)
    acts = {}
    for beams, fov in ((90, 360), (720, 360), (720, 120), (90, 120)):
        phi, d = sector_points(room_scan(beams, fov))
        assert len(phi) <= 90
        if fov == 120:
            assert np.abs(phi).max() <= math.radians(60) + 1e-9 and len(phi) <= 31
        acts[beams, fov] = pol.act(phi, d, dims, state)
        assert np.isfinite(acts[beams, fov]).all() and (np.abs(acts[beams, fov]) <= 1).all()
    assert np.abs(acts[90, 360] - acts[720, 360]).max() < 0.1
    assert np.abs(acts[90, 120] - acts[720, 120]).max() < 0.1


def _obs(points, v=0.0, w=0.0, pose=Pose2D(0.0, 0.0, 0.0)):
    cam = CameraSpec(CameraIntrinsics.from_hfov(8, 8, 79.0))
    return Observation(np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.float32), pose, cam, 0.0,
                       points=points, velocity=(v, w))


@pytest.mark.parametrize("name", ["g1", "go2", "wheeled", "0.9x0.6", "1.4x0.9"])
def test_planner_commands_respect_speed_and_acceleration_limits(weights, name):
    body = parse_body(name)
    pts = room_scan(180)
    for planner in (DRLPlanner(body, weights[2]), DWAPlanner(body), StraightPlanner(body)):
        for v0, w0 in ((0.0, 0.0), (body.v_max, body.w_max), (0.5 * body.v_max, -body.w_max)):
            cmd = planner.plan(_obs(pts, v0, w0), (3.0, -1.0))
            assert 0.0 <= cmd.v <= body.v_max + 1e-9 and abs(cmd.w) <= body.w_max + 1e-9
            assert abs(cmd.v - v0) <= body.a_v_max * 0.1 + 1e-9
            assert abs(cmd.w - w0) <= body.a_w_max * 0.1 + 1e-9


def test_planner_brakes_at_the_target_without_ending_the_episode(weights):
    p = DRLPlanner(PRESETS["go2"], weights[2])
    cmd = p.plan(_obs(room_scan(180), v=0.5, w=0.5, pose=Pose2D(1.0, 1.0, 0.3)), (1.1, 1.1))
    assert not cmd.stop  # only the navigator calls stop
    assert cmd.v == pytest.approx(0.4) and cmd.w == pytest.approx(0.25)  # braking at a_v_max, a_w_max
    cmd = p.plan(_obs(room_scan(180), pose=Pose2D(1.0, 1.0, 0.3)), (1.1, 1.1))
    assert (cmd.v, cmd.w) == (0.0, 0.0)
    p.reset()


def test_accel_limited_reaches_the_window_edge_from_rest():
    lim = np.array([1.0, 1.5, 0.5, 2.0])
    np.testing.assert_allclose(accel_limited(np.array([1.0, -1.5]), np.zeros(2), lim, 0.1), [0.05, -0.2])
    np.testing.assert_allclose(accel_limited(np.array([0.0, 0.0]), np.array([1.0, 1.5]), lim, 0.1), [0.95, 1.3])


def test_drl_step_latency_is_sub_millisecond(weights):
    """Planner compute per step (features + network) on one thread; the target is <= 0.5 ms median."""
    p = DRLPlanner(PRESETS["go2"], weights[2])
    obs = _obs(room_scan(180))
    for _ in range(20):
        p.plan(obs, (3.0, 0.0))
    times = []
    for _ in range(200):
        t0 = time.perf_counter()
        p.plan(obs, (3.0, 0.0))
        times.append(time.perf_counter() - t0)
    # generous bound: the test machine is shared; benchmarks/bench_cerebellum.py measures the real figure
    assert np.median(times) < 2e-3


def _wall_ahead(x: float, half: float = 2.0, step: float = 0.02) -> np.ndarray:
    ys = np.arange(-half, half + 1e-9, step)
    return np.stack([np.full_like(ys, x), ys], 1)


def test_shield_passes_safe_commands_and_brakes_before_a_wall():
    from navcore.cerebellum.shield import SafetyShield

    body = PRESETS["go2"]  # l_front 0.35 m, a_v_max limits the stopping distance
    from navcore.cerebellum.features import BodyLimits

    lim = BodyLimits.from_embodiment(body)
    shield = SafetyShield(lim.dims, lim.limits, 0.1)
    fast = np.array([body.v_max, 0.0])
    # open space: unchanged
    np.testing.assert_allclose(shield.filter(_wall_ahead(20.0), fast, fast), fast)
    # a wall just beyond the front overhang plus the stopping distance v^2 / (2 a) at full speed
    stop = body.v_max * 0.1 + body.v_max ** 2 / (2 * body.a_v_max)
    wall = _wall_ahead(body.l_front + 0.8 * stop)
    out = shield.filter(wall, fast, fast)
    assert out[0] < fast[0]
    # the returned command, executed and then braked, keeps the footprint off the wall
    assert shield._clearance(wall, out[None, :], fast)[0] > 0.0
    far = _wall_ahead(body.l_front + stop + 0.1)
    np.testing.assert_allclose(shield.filter(far, fast, fast), fast)
    # already closer than the margin: turning away in place is allowed, driving on is not
    tight = _wall_ahead(body.l_front + 0.01)
    out = shield.filter(tight, np.array([0.3, 0.0]), np.zeros(2))
    assert out[0] == 0.0
    assert shield.interventions >= 2


def test_shield_in_contact_lets_the_body_move_away_but_not_slide_along():
    """A post 5 mm inside the left side near the front (a scan point in the footprint is contact): driving
    straight on, which slides the side along it at the same overlap, is refused; an arc that swings the
    side off it passes. Outside the footprint but inside the margin, sliding along still passes, but not
    closer than the filter's floor (6 mm), where only moving away does."""
    from navcore.cerebellum.features import BodyLimits
    from navcore.cerebellum.shield import SafetyShield

    body = PRESETS["go2"]
    lim = BodyLimits.from_embodiment(body)
    shield = SafetyShield(lim.dims, lim.limits, 0.1)
    post = np.array([[body.l_front - 0.05, body.width / 2 - 0.005]])
    slow = np.array([0.1, 0.0])
    assert shield.filter(post, slow, slow)[0] == 0.0
    away = np.array([0.1, -0.5 * body.w_max])  # the right turn swings the front of the left side outward
    np.testing.assert_allclose(shield.filter(post, away, slow), away)
    now, rollout = shield.clearances(post, np.stack([slow, away]), slow)
    assert now < 0.0 and rollout[0] <= now + 1e-6 < rollout[1]
    near = post + np.array([0.0, 0.015])  # 10 mm outside the side
    np.testing.assert_allclose(shield.filter(near, slow, slow), slow)
    closer = post + np.array([0.0, 0.009])  # 4 mm outside, under the floor: no slide, but away passes
    assert shield.filter(closer, slow, slow)[0] == 0.0
    np.testing.assert_allclose(shield.filter(closer, away, slow), away)


def test_the_habitat_disc_turns_in_place_where_its_bounding_square_could_not():
    from navcore.cerebellum.dwa import DWA
    from navcore.cerebellum.features import BodyLimits
    from navcore.cerebellum.shield import SafetyShield

    body = PRESETS["habitat"]  # a disc of radius 0.18 m in the simulator (habitat-lab's cylinder agent)
    lim = BodyLimits.from_embodiment(body)
    r = body.width / 2
    # a post 0.225 m from the centre, 45 deg to the front right: clear of the disc and of the square's
    # right face, but inside the circle the square's corners (0.255 m) sweep when it turns
    post = 0.225 * np.array([[np.cos(-0.6), np.sin(-0.6)]])
    turn = np.array([0.0, body.w_max])
    square = SafetyShield(lim.dims, lim.limits, 0.1)
    disc = SafetyShield(lim.dims, lim.limits, 0.1, disc=r)
    assert disc.filter(post, turn, np.zeros(2))[1] == turn[1]  # the disc turns freely
    assert square.filter(post, turn, np.zeros(2))[1] < turn[1]  # the square model would not let it
    # a post inside the disc's radius still stops the disc from driving into it
    ahead = np.array([[r + 0.05, 0.0]])
    assert disc.filter(ahead, np.array([body.v_max, 0.0]), np.array([body.v_max, 0.0]))[0] < body.v_max
    # DWA's footprint samples: on or inside the disc, reaching its edge
    d = DWA(lim.dims, lim.limits, disc=r)
    pts = d._body_samples()
    assert np.hypot(pts[:, 0], pts[:, 1]).max() == pytest.approx(r) and np.all(np.hypot(pts[:, 0], pts[:, 1]) <= r + 1e-9)
    assert DWAPlanner(body).dwa.disc == r and DWAPlanner(PRESETS["go2"]).dwa.disc is None


def test_drl_recovery_turns_in_place_after_a_stall(weights):
    body = PRESETS["go2"]
    p = DRLPlanner(body, weights[2])
    p.command = lambda points, goal, vel: np.zeros(2)  # a policy that parks
    obs = _obs(room_scan(180), pose=Pose2D(1.0, 0.5, 0.0))
    cmds = [p.plan(obs, (3.5, 2.0)) for _ in range(25)]
    assert p.recoveries == 1
    # the recovery turns toward the side of the target (left here), within the limits
    assert cmds[-1].v == 0.0 and cmds[-1].w > 0.0
    raw = DRLPlanner(body, weights[2], shield=False)
    raw.command = lambda points, goal, vel: np.zeros(2)
    assert all(raw.plan(obs, (3.5, 2.0)).w == 0.0 for _ in range(25)) and raw.recoveries == 0


def test_drl_arrival_hands_a_near_target_on_and_brakes_on_the_profile(weights):
    body = PRESETS["go2"]
    p = DRLPlanner(body, weights[2], shield=False)
    seen = []
    p.command = lambda points, goal, vel: (seen.append(np.array(goal)), np.array([body.v_max, 0.0]))[1]
    v, w = p.policy_command(None, np.array([0.6, 0.8]), np.array([body.v_max, 0.0]), 1.0)
    # the policy sees the target at arrival_extend m on the same bearing
    assert np.linalg.norm(seen[-1]) == pytest.approx(p.cfg.arrival_extend) and seen[-1][1] / seen[-1][0] == pytest.approx(0.8 / 0.6)
    cap = math.sqrt(2 * body.a_v_max * (1.0 - p.cfg.goal_tolerance / 2))
    assert v == pytest.approx(min(body.v_max, cap)) and w == 0.0
    near = p.policy_command(None, np.array([0.32, 0.0]), np.zeros(2), 0.32)[0]
    slow = math.sqrt(2 * body.a_v_max * (0.32 - p.cfg.goal_tolerance / 2))
    assert slow < body.v_max and near == pytest.approx(slow)
    # a target beyond arrival_extend goes to the policy as given, uncapped
    assert p.policy_command(None, np.array([2.0, 0.0]), np.zeros(2), 2.0)[0] == body.v_max
    assert np.array_equal(seen[-1], [2.0, 0.0])
    off = DRLPlanner(body, weights[2], cfg=PlannerConfig(arrival_extend=None), shield=False)
    off.command = p.command
    off.policy_command(None, np.array([0.6, 0.8]), np.zeros(2), 1.0)
    assert np.array_equal(seen[-1], [0.6, 0.8])


def test_drl_arrival_never_hands_a_near_target_on_through_a_wall(weights):
    """A goal just in front of a wall used to be handed to the policy 1.5 m out, behind the wall, and the
    policy circled away from it. The extension now ends ``arrival_free`` short of the scan's free run
    along the bearing, and never before the target itself."""
    body = PRESETS["go2"]  # l_front 0.35 m
    p = DRLPlanner(body, weights[2], shield=False)
    seen = []
    p.command = lambda points, goal, vel: (seen.append(np.array(goal)), np.array([body.v_max, 0.0]))[1]
    goal = np.array([1.0, 0.0])
    for wall, reach in ((3.0, p.cfg.arrival_extend),  # open on: the full extension
                        (1.7, 1.7 - body.l_front - p.cfg.arrival_free),  # stops short of the wall
                        (1.4, 1.0)):  # the free run ends before the extension would start: the target as given
        p.policy_command(_wall_ahead(wall), goal, np.zeros(2), 1.0)
        assert seen[-1][1] == 0.0 and seen[-1][0] == pytest.approx(reach), wall
    # the braking cap is the same whatever the policy was shown
    cap = math.sqrt(2 * body.a_v_max * (1.0 - p.cfg.goal_tolerance / 2))
    assert p.policy_command(_wall_ahead(1.4), goal, np.zeros(2), 1.0)[0] == pytest.approx(min(body.v_max, cap))
    # off: extended regardless of the scan
    off = DRLPlanner(body, weights[2], cfg=PlannerConfig(arrival_free=None), shield=False)
    off.command = p.command
    off.policy_command(_wall_ahead(1.4), goal, np.zeros(2), 1.0)
    assert seen[-1][0] == pytest.approx(p.cfg.arrival_extend)


def _dead_end(ahead: float = 0.3, width: float = 1.0, step: float = 0.02) -> np.ndarray:
    """Robot-frame points of a dead end: walls left, right and ahead; open behind and toward +y at the back."""
    xs = np.arange(-0.2, ahead + 1e-9, step)
    left = np.stack([xs, np.full_like(xs, width / 2)], 1)
    right = np.stack([xs, np.full_like(xs, -width / 2)], 1)
    ys = np.arange(-width / 2, width / 2 + 1e-9, step)
    front = np.stack([np.full_like(ys, ahead), ys], 1)
    return np.vstack([left, right, front])


def test_open_heading_prefers_the_way_out_nearest_the_target():
    body = PRESETS["g1"]
    d = DRLPlanner.open_heading
    pts = _dead_end()
    # the target is ahead, beyond the wall: the only open way is back out of the dead end
    h = d(_AsPlanner(body), pts, 0.0)
    assert h is not None and abs(h) > 2.0  # backward (the walls end just behind the robot)
    # nothing around: the target's own bearing
    assert d(_AsPlanner(body), np.zeros((0, 2)), 0.7) == 0.7
    # boxed in on every side: no open heading
    ring = 0.35 * np.stack([np.cos(np.linspace(0, 2 * np.pi, 90)), np.sin(np.linspace(0, 2 * np.pi, 90))], 1)
    assert d(_AsPlanner(body), ring, 0.0) is None
    # a wall farther ahead leaves the way on open: it wins over backing out
    assert d(_AsPlanner(body), _dead_end(ahead=1.0), 0.0) == 0.0



def test_open_heading_takes_the_short_way_on_over_the_long_way_back():
    """A wall ahead and on the right, a short open way to the left (0.6 m to a wall) and the empty
    corridor behind: the way on to the left is nearer the target's bearing and wins, although the way
    back is emptier (with 0.5 m traded per rad, as before, the robot turned back down the corridor)."""
    from dataclasses import replace

    body = PRESETS["g1"]  # l_front 0.1 m, 0.45 m wide
    xs = np.arange(-3.0, 1.0, 0.02)  # the corridor the robot came down, behind it
    ys = np.arange(-1.0, 1.0, 0.02)
    pts = np.vstack([np.stack([np.full_like(ys, 0.3), ys], 1),  # ahead
                     np.stack([xs, np.full_like(xs, 0.7)], 1),  # left, 0.6 m from the front
                     np.stack([xs, np.full_like(xs, -0.3)], 1)])  # right, close
    planner = _AsPlanner(body)
    h = DRLPlanner.open_heading(planner, pts, 0.0)
    assert math.pi / 2 - 0.05 < h < math.pi / 2 + 0.2  # left, set a little into the open way
    assert DRLPlanner.free_runs(planner, pts, np.array([h]))[0] >= planner.cfg.escape_free
    planner.cfg = replace(planner.cfg, escape_bias=0.5)
    assert abs(DRLPlanner.open_heading(planner, pts, 0.0)) > 2.5  # the old trade: back the way it came


def _door(body, angle: float, spare: float, dist: float = 0.6) -> np.ndarray:
    """Robot-frame points of a wall ``dist`` m ahead along ``angle`` with a door in it, centred on that
    line, ``spare`` m wider than the corridor the open heading needs (the body's width plus 2 cm); a wall
    along each side of the robot, and open space behind it."""
    g = body.width / 2 + 0.02 + spare
    t = np.arange(-3.0, 3.0, 0.01)
    t = t[np.abs(t) > g]
    c, s = math.cos(angle), math.sin(angle)
    wall = np.stack([dist * c - t * s, dist * s + t * c], 1)
    xs = np.arange(-3.0, 0.3, 0.02)
    sides = np.vstack([np.stack([xs, np.full_like(xs, 0.6)], 1), np.stack([xs, np.full_like(xs, -0.6)], 1)])
    return np.vstack([wall, sides])


def test_open_heading_finds_a_door_only_a_few_degrees_wide():
    """A 0.5x0.7 robot stalled in front of a door at 23 deg from its heading, which it fits within a few
    degrees (bench procedural:145): searched every 15 deg the door was missed and it turned round to the
    corridor behind it; now it looks through the door, from its middle."""
    body = parse_body("0.5x0.7")
    planner = _AsPlanner(body)
    pts = _door(body, math.radians(23), spare=0.03, dist=0.5)
    h, room = DRLPlanner.open_way(planner, pts, 0.0)
    assert abs(h - math.radians(23)) < math.radians(1.5) and 0.0 < room < math.radians(5)
    assert DRLPlanner.free_runs(planner, pts, np.array([h]))[0] > 1.5  # through the door
    assert min(DRLPlanner.free_runs(planner, pts, np.radians([15.0, 30.0]))) < planner.cfg.escape_free  # the old grid's
    from dataclasses import replace

    planner.cfg = replace(planner.cfg, escape_step_deg=15.0, escape_inset_deg=0.0)
    assert abs(DRLPlanner.open_heading(planner, pts, 0.0)) > 2.5  # the old search: back down the corridor


class _AsPlanner:
    """The attributes DRLPlanner.open_heading reads, without loading weights."""

    def __init__(self, body):
        from navcore.cerebellum.features import BodyLimits
        from navcore.cerebellum.planner import PlannerConfig

        lim = BodyLimits.from_embodiment(body)
        self.dims, self.limits, self.cfg, self.disc = lim.dims, lim.limits, PlannerConfig(), None

    free_runs = DRLPlanner.free_runs
    open_way = DRLPlanner.open_way


def test_drl_recovery_turns_to_the_open_heading_then_drives_out(weights):
    from dataclasses import replace

    body = PRESETS["g1"]
    p = DRLPlanner(body, weights[2], replace(PlannerConfig(), lattice_reach=0.0))  # the open heading alone
    p.command = lambda points, goal, vel: np.zeros(2)  # a policy that parks in the dead end
    pts = _dead_end()
    obs = _obs(pts, pose=Pose2D(0.0, 0.0, 0.0))
    cmds = [p.plan(obs, (3.0, 0.0)) for _ in range(21)]
    assert p.recoveries == 1 and p._escape_yaw is not None
    assert abs(math.remainder(p._escape_yaw, 2 * math.pi)) > 2.0  # back out of the dead end
    assert cmds[-1].v == 0.0 and cmds[-1].w != 0.0  # turning in place toward it
    # once it faces the way out (the scan turns with the robot), it drives it
    c, s = math.cos(p._escape_yaw), math.sin(p._escape_yaw)
    turned = pts @ np.array([[c, -s], [s, c]])  # the same walls seen from the escape heading
    obs2 = _obs(turned, pose=Pose2D(0.0, 0.0, p._escape_yaw))
    out = [p.plan(obs2, (3.0, 0.0)) for _ in range(5)]
    assert p._creep_left > 0 and all(o.v > 0.0 for o in out[1:])
    assert max(o.v for o in out) <= p.cfg.creep_v * body.v_max + 1e-9



def _turning(p, world: np.ndarray, target, steps: int, yaw0: float = 0.0, blocked=None, until_drive=False):
    """Drive planner ``p`` in place for ``steps`` periods (or ``until_drive``, its first forward command):
    the scan of ``world`` (points in the world frame, robot at the origin) turns with the executed
    commands; ``blocked(yaw, w)`` may refuse turns (a fake shield). Returns the commands and the yaws."""
    yaw, vel, cmds, yaws = yaw0, (0.0, 0.0), [], []
    if blocked is not None:
        real = p.shield.filter

        def fake(points, desired, v, strict=False):
            out = real(points, desired, v, strict=strict)
            if out[0] == 0.0 and out[1] != 0.0 and blocked(yaw, out[1]):
                return np.zeros(2)
            return out
        p.shield.filter = fake
    for _ in range(steps):
        c, s_ = math.cos(yaw), math.sin(yaw)
        pts = np.stack([c * world[:, 0] + s_ * world[:, 1], -s_ * world[:, 0] + c * world[:, 1]], 1)
        cmd = p.plan(_obs(pts, *vel, pose=Pose2D(0.0, 0.0, yaw)), target)
        yaw, vel = yaw + cmd.w * p.cfg.dt, (0.0, cmd.w)  # turns only: the creep is not driven here
        cmds.append(cmd)
        yaws.append(yaw)
        if until_drive and cmd.v > 0.0:
            break
    return cmds, yaws


def test_drl_recovery_turns_all_the_way_to_the_open_heading(weights):
    """g1 turns at 1 rad/s in a recovery: the way out of a dead end, behind it, takes over 3 s, and the 2 s
    allowance used to end part way round, where the policy parked again. The allowance now covers the
    turn."""
    body = PRESETS["g1"]
    p = DRLPlanner(body, weights[2])
    p.command = lambda points, goal, vel: np.zeros(2)  # a policy that parks in the dead end
    stall = int(round(p.cfg.stall_s / p.cfg.dt))
    cmds, yaws = _turning(p, _dead_end(), (3.0, 0.0), stall + 80, until_drive=True)
    assert p.recoveries == 1 and p._escape_yaw is not None  # one recovery, and it ends driving
    need = abs(math.remainder(p._escape_yaw, 2 * math.pi)) / (p.cfg.recovery_w * body.w_max)
    assert need > p.cfg.recovery_s  # the case: one allowance of recovery_s is not enough
    # the creep along the open heading, or the lattice plan's drive the same way (w braking to 0)
    assert cmds[-1].v > 0.0 and (p._creep_left > 0 or p._drive is not None)
    assert abs(math.remainder(yaws[-1] - p._escape_yaw, 2 * math.pi)) < math.radians(10)  # facing it


def test_drl_recovery_blocked_in_its_extra_time_hands_back_to_the_policy(weights):
    """The extra time is for an unobstructed turn: blocked past recovery_s, the recovery ends where it
    would have ended without it, and the policy drives on; no back-up, no turn the long way round (that
    left a go2 by a wall in the closed loop)."""
    body = PRESETS["g1"]  # may back up, sees behind it
    p = DRLPlanner(body, weights[2])
    calls, state = [], []
    p.command = lambda points, goal, vel: (calls.append(1), np.zeros(2))[1]
    plan = p.plan

    def traced(obs, target, bev_map=None):  # the recovery count and the policy's calls after each step
        cmd = plan(obs, target)
        state.append((p.recoveries, len(calls), p.backups))
        return cmd
    p.plan = traced
    stall = int(round(p.cfg.stall_s / p.cfg.dt))
    # blocked 20 deg short of the way out (behind it): at recovery_w x w_max that is past recovery_s
    block = abs(p.open_heading(_dead_end(), 0.0)) - math.radians(20)
    cmds, yaws = _turning(p, _dead_end(), (3.0, 0.0), stall + 40, blocked=lambda yaw, w: abs(yaw) >= block and w * yaw > 0)
    k = next(i for i, y in enumerate(yaws) if abs(y) >= block)  # where the turn to the way out (behind) is blocked
    assert k - stall > p.cfg.recovery_s / p.cfg.dt  # the block comes in the extra time
    # up to the next stall (the parked policy stalls again: a new recovery, which may back up)
    end = next((i for i, st in enumerate(state) if st[0] > 1), len(state))
    assert end - k > 3  # a few of the policy's steps in between
    side = math.copysign(1.0, yaws[k])
    assert state[end - 1][2] == 0 and all(c.w * side >= 0.0 for c in cmds[:end])  # no back-up, no turn back
    # the policy drives from the block on: called on every step before the stall and every step after the block
    assert state[end - 1][1] >= (stall - 1) + (end - 1 - k)


def test_drl_recovery_does_not_swing_to_and_fro_when_both_turns_end_blocked(weights):
    """A slot that lets the body turn 0.1 rad either way and no farther: the recovery turns one way until
    blocked, then the other way until blocked, then drives out ahead. It used to turn back again at every
    block, swinging to and fro on the spot for the rest of the recovery."""
    from dataclasses import replace

    body = replace(PRESETS["g1"], v_min=0.0)  # no back-up: straight to the other turn
    p = DRLPlanner(body, weights[2])
    p.command = lambda points, goal, vel: np.zeros(2)
    world = _wall_ahead(3.0)  # nothing near: only the fake shield blocks
    cmds, yaws = _turning(p, world, (-3.0, 0.5), int(round(p.cfg.stall_s / p.cfg.dt)) + 40,
                          blocked=lambda yaw, w: (w > 0 and yaw >= 0.1) or (w < 0 and yaw <= -0.1), until_drive=True)
    turns = [math.copysign(1.0, c.w) for c in cmds if c.v == 0.0 and abs(c.w) > 1e-9]
    flips = sum(a != b for a, b in zip(turns[:-1], turns[1:], strict=True))
    assert p.recoveries == 1 and flips == 1  # one way, then the other, once
    assert cmds[-1].v > 0.0 and p._creep_left > 0  # and then the creep ahead

def test_shield_rolls_a_reversing_command_out_backwards():
    from dataclasses import replace

    from navcore.cerebellum.features import BodyLimits
    from navcore.cerebellum.shield import SafetyShield

    body = PRESETS["go2"]  # l_rear 0.35 m, may reverse at 0.3 m/s
    lim = BodyLimits.from_embodiment(body)
    shield = SafetyShield(lim.dims, lim.limits, 0.1, v_min=body.v_min)
    back = np.array([body.v_min, 0.0])
    # how far the braking rollout of a full reverse from rest travels; a wall behind at the margin plus half that
    travel = 1.0 - shield._clearance(-_wall_ahead(body.l_rear + 1.0), back[None, :], np.zeros(2))[0]
    behind = -_wall_ahead(body.l_rear + shield.cfg.margin + 0.5 * travel)
    out = shield.filter(behind, back, np.zeros(2))
    assert back[0] < out[0] < 0.0  # slowed before the wall behind
    assert shield._clearance(behind, out[None, :], np.zeros(2))[0] > shield.cfg.margin
    np.testing.assert_allclose(shield.filter(-_wall_ahead(5.0), back, back), back)  # open behind: unchanged
    # a wall ahead does not stop a robot backing away from it
    np.testing.assert_allclose(shield.filter(_wall_ahead(body.l_front + 0.01), back, np.zeros(2)), back)
    # inside the margin already: backing away passes; strict, only what keeps the full margin does
    tight = -_wall_ahead(body.l_rear + 0.005)
    assert shield.filter(tight, np.array([0.0, 0.0]), np.zeros(2), strict=True)[0] == 0.0
    assert shield.filter(tight, back, np.zeros(2), strict=True)[0] == 0.0
    # a forward-only body's shield never rolls out a reverse (the command is clipped at 0 first)
    fwd = SafetyShield(lim.dims, lim.limits, 0.1)
    assert fwd._clearance(behind, back[None, :], np.zeros(2))[0] == pytest.approx(
        fwd._clearance(behind, np.zeros((1, 2)), np.zeros(2))[0])
    assert replace(body, v_min=0.0).v_min == 0.0


def _wedge(body) -> np.ndarray:
    """A wall just beyond the shield's margin in front of the body: turning either way swings a front
    corner into the margin; open behind."""
    from navcore.cerebellum.shield import ShieldConfig

    return _wall_ahead(body.l_front + ShieldConfig().margin + 0.001, half=1.5, step=0.01)


def test_drl_recovery_backs_out_when_neither_turn_is_free(weights):
    from dataclasses import replace

    body = PRESETS["g1"]  # 0.2 m deep, 0.45 m wide: its front corners swing 0.15 m forward in a 45 deg turn
    assert body.v_min < 0.0
    # the fallback when no place along the axis is searched for a turn that fits (reposition_max=0)
    p = DRLPlanner(body, weights[2], replace(PlannerConfig(), reposition_max=0.0))
    p.command = lambda points, goal, vel: np.array([body.v_max, 0.0])  # a policy that pushes into the wall
    obs = _obs(_wedge(body))
    cmds = [p.plan(obs, (3.0, 0.5)) for _ in range(int(round(p.cfg.stall_s / p.cfg.dt)) + 10)]  # stall, 1 s of recovery
    assert all(c.v <= 1e-9 for c in cmds)  # the shield never lets it drive on
    assert p.recoveries == 1 and p.backups == 1
    back = [c for c in cmds if c.v < 0.0]
    assert back and min(c.v for c in back) >= -p.cfg.backup_v - 1e-9 and all(c.w == 0.0 for c in back)
    # the same body without reverse: it turns (blocked) and waits, it never backs up
    q = DRLPlanner(replace(body, v_min=0.0), weights[2])
    q.command = p.command
    assert all(q.plan(obs, (3.0, 0.5)).v >= 0.0 for _ in range(60)) and q.backups == 0
    # a forward-looking sensor (a depth band, 120 deg) cannot see behind: no back-up either
    f = DRLPlanner(replace(body, lidar_fov_deg=120.0), weights[2])
    f.command = p.command
    assert all(f.plan(obs, (3.0, 0.5)).v >= 0.0 for _ in range(60)) and f.backups == 0
    # a wall right behind as well: no back-up move is made
    r = DRLPlanner(body, weights[2])
    r.command = p.command
    boxed = np.vstack([_wedge(body), -_wall_ahead(body.l_rear + 0.01, half=1.5, step=0.01)])
    assert all(r.plan(_obs(boxed), (3.0, 0.5)).v >= 0.0 for _ in range(60))


def _rect_clearance(body, pose, pts) -> float:
    """Distance (m) from the body's rectangle at ``pose`` (x, y, yaw) to the nearest world point (0 inside)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = pts - np.array(pose[:2])
    x, y = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    dx = np.maximum.reduce([x - body.l_front, -body.l_rear - x, np.zeros_like(x)])
    dy = np.maximum(np.abs(y) - body.width / 2, 0.0)
    return float(np.hypot(dx, dy).min())


def _drive(p, body, world_pts, pose, target, steps):
    """Run ``p`` on a unicycle that executes its commands exactly; the poses it passes through."""
    poses, vel = [tuple(pose)], (0.0, 0.0)
    for k in range(steps):
        x, y, yaw = poses[-1]
        c, s = math.cos(yaw), math.sin(yaw)
        d = world_pts - np.array([x, y])
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], 1)
        obs = Observation(np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.float32), Pose2D(x, y, yaw),
                          CameraSpec(CameraIntrinsics.from_hfov(8, 8, 79.0)), k * p.cfg.dt, points=local, velocity=vel)
        cmd = p.plan(obs, target)
        vel = (cmd.v, cmd.w)
        poses.append((x + cmd.v * c * p.cfg.dt, y + cmd.v * s * p.cfg.dt, yaw + cmd.w * p.cfg.dt))
    return poses


def test_drl_recovery_moves_along_its_axis_to_where_a_blocked_turn_fits(weights):
    """A 1.2x0.8 robot whose quarter turn toward the target sweeps its front corner into a post, either way
    round: it backs out along its axis just as far as the turn needs (found by sweeping the footprint), turns
    the whole way there and never comes inside the shield's margin."""
    from dataclasses import replace

    from navcore.cerebellum.shield import ShieldConfig

    body = parse_body("1.2x0.8")  # the turn sweeps a 0.72 m circle
    a = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    post = np.array([0.45, -0.62]) + 0.05 * np.stack([np.cos(a), np.sin(a)], 1)  # inside that circle, right front
    p = DRLPlanner(body, weights[2])
    assert not p.turn_clear(post, 0.0, -math.pi / 2) and not p.turn_clear(post, 0.0, 1.5 * math.pi)
    offset, turn = p.turn_plan(post, -math.pi / 2)
    assert -p.cfg.reposition_max <= offset < 0.0 and turn == pytest.approx(-math.pi / 2)
    assert p.turn_clear(post, offset, turn) and not p.turn_clear(post, offset + 0.05, turn)  # the nearest place
    p.command = lambda points, goal, vel: np.zeros(2)  # a policy that parks
    poses = _drive(p, body, post, (0.0, 0.0, 0.0), (0.0, -3.0), 80)
    assert p.recoveries >= 1 and p.repositions == 1
    facing = [k for k, q in enumerate(poses) if abs(math.remainder(q[2] + math.pi / 2, 2 * math.pi)) < math.radians(10)]
    assert facing, "it never turned to the target's side"
    x_turn = poses[facing[0]][0]
    assert x_turn == pytest.approx(offset, abs=0.03)  # backed out as far as planned, no farther
    assert min(_rect_clearance(body, q, post) for q in poses) >= ShieldConfig().margin - 0.005
    # without the search it backs out blindly for the whole back-up (1.5 s), farther than the turn needs
    q = DRLPlanner(body, weights[2], replace(PlannerConfig(), reposition_max=0.0))
    q.command = p.command
    blind = _drive(q, body, post, (0.0, 0.0, 0.0), (0.0, -3.0), 80)
    assert q.repositions == 0 and min(b[0] for b in blind) < offset - 0.1


def test_shield_inside_the_margin_samples_a_turn_finely_enough_to_see_a_corner_graze():
    """A go2 3 mm from a point beside its rear corner (inside the 3 cm margin, where a command passes if it
    comes no closer): a turn sweeps the corner 2 cm between 0.1 s samples, past the point. At 0.1 s the
    filter let that turn through (it grazed furniture in the closed loop); it now samples every 0.005 s
    there and what it sends never touches the point."""
    from dataclasses import replace

    from navcore.cerebellum.features import BodyLimits
    from navcore.cerebellum.shield import SafetyShield, ShieldConfig

    body = PRESETS["go2"]
    lim = BodyLimits.from_embodiment(body)
    a = math.radians(155.0)
    pt = np.array([[0.374 * math.cos(a), 0.374 * math.sin(a)]])
    cmd, vel = np.array([0.1, -0.5]), np.zeros(2)  # from standing: a slow turn forward

    def shield(**kw):
        return SafetyShield(lim.dims, lim.limits, 0.1, cfg=replace(ShieldConfig(), **kw), v_min=body.v_min)

    exact = shield(sim_dt=0.002, fine_dt=0.002)  # the sweep, nearly continuous
    now = float(exact._distance(pt[:, 0], pt[:, 1]).min())
    assert 0.0 < now < ShieldConfig().margin
    assert exact._clearance(pt, cmd[None], vel)[0] < 0.0  # the turn would touch it
    coarse = shield(fine_dt=0.1, floor=0.0)  # the old sampling, with the old fixed 1 mm of slack, missed it
    coarse._need = lambda now: min(ShieldConfig().margin, now - 1e-3)
    np.testing.assert_allclose(coarse.filter(pt, cmd, vel), cmd)
    sent = shield().filter(pt, cmd, vel)
    assert exact._clearance(pt, sent[None], vel)[0] > now - 2e-3  # what goes out comes no closer


def test_world_reverses_only_bodies_that_may():
    from navcore.cerebellum.world import BatchWorld

    w = BatchWorld(2, (8, 8), 0.05)
    w.limits[:] = (1.0, 1.0, 1.0, 1.0)
    w.v_min[:] = (0.0, -0.3)
    w.vel[:] = 0.0
    cmd = w.limit_command(np.array([[-1.0, 0.0], [-1.0, 0.0]]))
    np.testing.assert_allclose(cmd[:, 0], [0.0, -0.1])  # forward only; reverse within a_v * dt


def test_spin_command_refuses_a_turn_that_would_sweep_a_corner_into_the_scan(weights):
    from navcore.planners import SubgoalPlanner

    go2 = PRESETS["go2"]  # 0.70 x 0.31 m: its corners sweep a 0.39 m circle
    wall = _wedge(go2)  # just beyond the margin ahead of the nose: any turn sweeps a corner into it
    for planner in (DRLPlanner(go2, weights[2]), DWAPlanner(go2)):
        assert planner.spin_command(_obs(wall), 0.6) is None
        assert planner.spin_command(_obs(wall), -0.6) is None
        turn = planner.spin_command(_obs(_wall_ahead(2.0)), 0.6)  # room to turn: a turn within the limits
        assert turn is not None and turn.v == 0.0 and 0.0 < turn.w <= 0.6
    disc = PRESETS["habitat"]  # a disc turns in place whatever is around it
    near = _wall_ahead(disc.width / 2 + 0.03)
    assert DWAPlanner(disc).spin_command(_obs(near), 0.5) is not None
    # the navigator reaches it through the sub-goal wrapper
    assert SubgoalPlanner(DWAPlanner(go2), go2).spin_command(_obs(wall), 0.6) is None


def _post_beside_rear_corner(body, gap: float = 0.008, r: float = 0.3) -> np.ndarray:
    """A round pillar touching the left side just behind the drive centre, ``gap`` from it: inside the
    shield's margin, so that no turn in place keeps the margin."""
    a = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    centre = np.array([-0.05, body.width / 2 + gap + r])
    return centre + r * np.stack([np.cos(a), np.sin(a)], 1)


def test_drl_recovery_gets_out_beside_a_post_where_no_turn_is_free(weights):
    """Wedged with a pillar at the rear corner (inside the margin), the recovery used to stand still for
    its whole turn: both turns blocked (the full margin) and the back-up refused (the pillar is behind the
    drive centre and inside the margin). It now slides out ahead, along the pillar, and never comes
    closer to it."""
    from dataclasses import replace

    from navcore.cerebellum.world import point_rect_distance

    for body in (PRESETS["g1"], replace(PRESETS["g1"], v_min=0.0)):
        pts = _post_beside_rear_corner(body)
        p = DRLPlanner(body, weights[2])
        p.command = lambda points, goal, vel, w=body.w_max: np.array([0.0, -w])  # a policy that only turns
        assert p.shield.filter(pts, np.array([0.0, body.w_max]), np.zeros(2), strict=True)[1] == 0.0
        assert p.shield.filter(pts, np.array([0.0, -body.w_max]), np.zeros(2), strict=True)[1] == 0.0
        cmds = [p.plan(_obs(pts), (-3.0, -1.0)) for _ in range(40)]  # the target behind: turn, or back out
        moved = [c for c in cmds if c.v != 0.0]
        assert moved and p.recoveries >= 1, body.v_min
        assert all(c.v > 0.0 for c in moved)  # a back-up may be tried; the pillar refuses it
        now = point_rect_distance(pts[:, 0], pts[:, 1], *p.dims).min()
        for c in moved:  # one control period of the command, straight: the post comes no closer
            d = point_rect_distance(pts[:, 0] - c.v * p.cfg.dt, pts[:, 1], *p.dims).min()
            assert d >= now - 1e-9


def _pillar(centre, r: float = 0.3) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    return np.asarray(centre) + r * np.stack([np.cos(a), np.sin(a)], 1)


def test_drl_recovery_edges_out_of_a_diagonal_wedge_where_everything_else_is_refused(weights):
    """A pillar just off the front-right corner and one beside the rear of the left side, both inside the
    shield's margin (a body jammed at an angle in a door): both turns, the straight back-up and the creep
    are refused, and the recovery used to stand still until the episode timed out. It now takes the slow
    arcs that gain clearance, then backs up and turns as before; nothing comes closer than at the start."""
    from dataclasses import replace

    from navcore.cerebellum.planner import PlannerConfig
    from navcore.cerebellum.shield import ShieldConfig
    from navcore.cerebellum.world import point_rect_distance

    body = PRESETS["wheeled"]
    lf, lr, wh, gap = body.l_front, body.l_rear, body.width / 2, ShieldConfig().margin - 0.005
    world = np.concatenate([_pillar((lf + gap + 0.3, -wh + 0.1)), _pillar((-lr + 0.12, wh + gap + 0.3))])
    runs = {}
    for name, cfg in (("without", PlannerConfig(escape_gain=1.0)), ("with", PlannerConfig())):
        p = DRLPlanner(body, weights[2], cfg)
        p.command = lambda points, goal, vel: np.array([0.0, 0.0])  # a policy that has parked
        pose, vel, dists = np.zeros(3), (0.0, 0.0), []
        for _ in range(60):
            c, s_ = math.cos(pose[2]), math.sin(pose[2])
            rel = world - pose[:2]
            pts = np.stack([c * rel[:, 0] + s_ * rel[:, 1], -s_ * rel[:, 0] + c * rel[:, 1]], 1)  # robot frame
            dists.append(point_rect_distance(pts[:, 0], pts[:, 1], *p.dims).min())
            cmd = p.plan(_obs(pts, *vel, pose=Pose2D(*pose)), (3.0, -1.0))
            mid = pose[2] + 0.5 * cmd.w * 0.1
            pose = pose + (cmd.v * 0.1 * math.cos(mid), cmd.v * 0.1 * math.sin(mid), cmd.w * 0.1)
            vel = (cmd.v, cmd.w)
        runs[name] = (p, dists)
        if name == "without":  # the old behaviour: the turns, the back-up and the creep are all refused
            assert max(dists) - min(dists) < 1e-9 and p.escapes == 0
    p, dists = runs["with"]
    assert p.escapes >= 1
    assert min(dists) >= dists[0] - 1e-9  # never closer than wedged
    assert max(dists) >= p.cfg.escape_clear and dists[-1] > p.shield.cfg.margin  # out, and turning clear
    assert np.ptp(dists[-20:]) > 0.0  # still moving, not parked again
    # a body that may not reverse, or cannot see behind it, only edges out forward
    for b in (replace(body, v_min=0.0), replace(body, lidar_fov_deg=120.0)):
        q = DRLPlanner(b, weights[2])
        arc = q._escape_arc(world, np.zeros(2))
        assert arc is None or arc[0] > 0.0


def test_shield_inside_the_margin_lets_nothing_ratchet_closer_along_a_wall():
    """A g1 creeping forward at a shallow angle toward a wall 16 mm off its front corner: each step comes
    0.6 mm closer, which a fixed 1 mm of slack lets through every time, to contact in a few seconds (a
    collision on validation). The slack now shrinks with the clearance, and the creep stops short."""
    from dataclasses import replace

    from navcore.cerebellum.features import BodyLimits
    from navcore.cerebellum.shield import SafetyShield, ShieldConfig

    body = PRESETS["g1"]
    lim = BodyLimits.from_embodiment(body)
    lf, lr, hw = lim.dims
    th0 = 0.1
    wall_y = lf * math.sin(th0) + hw * math.cos(th0) + 0.016
    wall = np.stack([np.arange(-1.0, 4.0, 0.01), np.full(500, wall_y)], axis=1)

    def creep(shield: SafetyShield) -> float:
        x, y, th, vel, least = 0.0, 0.0, th0, np.zeros(2), math.inf
        for _ in range(100):
            c, s = math.cos(th), math.sin(th)
            dx, dy = wall[:, 0] - x, wall[:, 1] - y
            pts = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)
            least = min(least, float(shield._distance(pts[:, 0], pts[:, 1]).min()))
            cmd = accel_limited(shield.filter(pts, np.array([0.06, 0.0]), vel), vel, lim.limits, 0.1)
            x, y, th, vel = x + cmd[0] * 0.1 * math.cos(th), y + cmd[0] * 0.1 * math.sin(th), th + cmd[1] * 0.1, cmd
        return least

    shield = SafetyShield(lim.dims, lim.limits, 0.1, v_min=body.v_min)
    fixed = SafetyShield(lim.dims, lim.limits, 0.1, cfg=replace(ShieldConfig(), floor=0.0), v_min=body.v_min)
    fixed._need = lambda now: min(ShieldConfig().margin, now - ShieldConfig().slack)  # the old rule
    assert creep(fixed) < 0.002
    assert creep(shield) > 0.005
    # sliding along the wall at the same clearance still passes inside the margin
    beside = np.stack([np.arange(-1.0, 4.0, 0.01), np.full(500, hw + 0.008)], axis=1)
    np.testing.assert_allclose(shield.filter(beside, np.array([0.2, 0.0]), np.array([0.2, 0.0])), [0.2, 0.0])


def test_shield_beside_a_wall_drops_a_turn_that_swings_a_corner_into_it():
    """A g1 driving along a wall 2.4 cm off its left side, its policy asking to turn right, away from the
    wall toward its goal (validation, procedural:1165): the right turn swings the rear left corner into the
    wall at every speed and in place, so the filter used to stop the robot at each step; it now drives on
    straight at the asked speed, which keeps the clearance, and still stops where straight is unsafe too."""
    from dataclasses import replace

    from navcore.cerebellum.features import BodyLimits
    from navcore.cerebellum.shield import SafetyShield, ShieldConfig

    body = PRESETS["g1"]
    lim = BodyLimits.from_embodiment(body)
    hw = lim.dims[2]
    wall = np.stack([np.arange(-2.0, 3.0, 0.01), np.full(500, hw + 0.024)], axis=1)
    vel = np.array([0.2, 0.0])
    desired = np.array([0.2, -0.4])
    shield = SafetyShield(lim.dims, lim.limits, 0.1, v_min=body.v_min)
    out = shield.filter(wall, desired, vel)
    np.testing.assert_allclose(out, [0.2, 0.0])
    assert shield.rollouts(wall, out[None, :], vel)[1][0] > 0.02  # the slide keeps its clearance
    old = SafetyShield(lim.dims, lim.limits, 0.1, cfg=replace(ShieldConfig(), straight=False), v_min=body.v_min)
    np.testing.assert_allclose(old.filter(wall, desired, vel), [0.0, 0.0])
    # a wall across the way as well: nothing but standing still passes
    ahead = np.vstack([wall, np.stack([np.full(60, lim.dims[0] + 0.05), np.arange(-0.3, 0.3, 0.01)], axis=1)])
    np.testing.assert_allclose(shield.filter(ahead, desired, vel), [0.0, 0.0])


def test_drl_recovery_edges_out_of_contact_with_the_filters_own_gain(weights):
    """A 1.2x0.8 robot backed up beside a post that the 2 deg scan showed late: one point 4 mm inside the
    right side, walls on the right and ahead on the left (the scan near it, from bench episode 0). No turn,
    back-up or creep passes, and with an edge-out that wanted 2 mm from one rollout no arc did either: it
    stood for the rest of the episode. With the filter's own 1 mm it takes an arc out, and the body comes
    out of contact without anything coming closer."""
    from dataclasses import replace

    from navcore.cerebellum.planner import PlannerConfig
    from navcore.cerebellum.world import point_rect_distance

    scan = np.array([
        (-0.430, -0.494), (-0.396, -0.490), (-0.379, -0.502), (-0.361, -0.516), (-0.316, -0.487), (-0.300, -0.499),
        (-0.283, -0.511), (-0.244, -0.478), (-0.228, -0.490), (-0.213, -0.501), (-0.178, -0.465), (-0.164, -0.476),
        (-0.149, -0.487), (-0.129, -0.481), (-0.105, -0.457), (-0.091, -0.468), (-0.076, -0.479), (-0.058, -0.469),
        (-0.039, -0.444), (-0.024, -0.455), (-0.008, -0.467), (0.008, -0.464), (0.023, -0.444), (0.038, -0.439),
        (0.056, -0.452), (0.063, -0.396), (0.084, -0.433), (0.665, 0.432), (0.599, 0.419), (0.600, 0.452),
        (0.578, 0.468), (0.557, 0.484), (0.536, 0.500), (0.515, 0.515), (0.495, 0.530), (0.474, 0.546),
        (0.454, 0.561), (0.434, 0.576), (0.414, 0.591), (0.393, 0.606), (0.373, 0.621), (0.353, 0.636),
    ])
    body = parse_body("1.2x0.8")
    assert DRLPlanner(body, weights[2], replace(PlannerConfig(), escape_gain=0.002))._escape_arc(scan, np.zeros(2)) is None
    p = DRLPlanner(body, weights[2])
    arc = p._escape_arc(scan, np.zeros(2))
    now, clear = p.shield.clearances(scan, arc[None], np.zeros(2))
    assert now < 0.0 and clear[0] >= now + p.cfg.escape_gain
    np.testing.assert_array_equal(p.shield.filter(scan, arc, np.zeros(2)), arc)  # the arc taken passes the filter
    p.command = lambda points, goal, vel: np.array([0.0, 0.0])  # a policy that has parked
    pose, vel, dists = np.zeros(3), (0.0, 0.0), []
    for _ in range(40):
        c, s_ = math.cos(pose[2]), math.sin(pose[2])
        rel = scan - pose[:2]
        pts = np.stack([c * rel[:, 0] + s_ * rel[:, 1], -s_ * rel[:, 0] + c * rel[:, 1]], 1)
        dists.append(point_rect_distance(pts[:, 0], pts[:, 1], *p.dims).min())
        cmd = p.plan(_obs(pts, *vel, pose=Pose2D(*pose)), (2.49, 0.23))
        mid = pose[2] + 0.5 * cmd.w * 0.1
        pose = pose + (cmd.v * 0.1 * math.cos(mid), cmd.v * 0.1 * math.sin(mid), cmd.w * 0.1)
        vel = (cmd.v, cmd.w)
    assert dists[0] < 0.0 and p.escapes >= 1 and max(dists) > 0.0  # in contact at first, then out of it
    assert min(dists) >= dists[0] - 1e-9


def test_the_edge_outs_rollouts_are_sampled_as_the_filter_samples_them(weights):
    """Inside the margin the filter samples rollouts every 5 ms; the edge-out's ``clearances`` did every
    0.1 s, where the rear corner of a go2 turning left past a point 17 mm behind it reads 31 mm: an arc that
    gains nothing looked like a 14 mm gain. Now both measure the same."""
    body = PRESETS["go2"]
    p = DRLPlanner(body, weights[2])
    shield = p.shield
    post = np.array([[-0.367, -0.155]])  # 17 mm behind the rear right corner
    arc = np.array([[0.18, 0.6]])  # a slow left arc: the rear swings right, past the post
    now, clear = shield.clearances(post, arc, np.zeros(2))
    assert 0.0 < now < shield.cfg.margin
    fine = shield._clearance(post, arc, np.zeros(2), shield.cfg.fine_dt)[0]
    coarse = shield._clearance(post, arc, np.zeros(2), shield.cfg.sim_dt)[0]
    assert clear[0] == pytest.approx(fine) and fine < now + p.cfg.escape_gain < coarse


def _offset_door(door: tuple[float, float], wall_x: float = 1.2, step: float = 0.02) -> np.ndarray:
    """Robot-frame points: a wall across at ``wall_x`` with a door from y = door[0] to door[1]."""
    y = np.arange(-3.0, 3.0, step)
    y = y[(y < door[0]) | (y > door[1])]
    return np.stack([np.full_like(y, wall_x), y], 1)


def _follow(segments, start=(0.0, 0.0, 0.0)):
    """Poses of turn-in-place-then-drive segments (world heading, m), sampled every degree and centimetre."""
    x, y, yaw = start
    out = [(x, y, yaw)]
    for h, d in segments:
        turn = math.remainder(h - yaw, 2 * math.pi)
        for k in range(1, int(abs(math.degrees(turn))) + 2):
            out.append((x, y, yaw + turn * min(1.0, k / max(abs(math.degrees(turn)), 1.0))))
        yaw = h
        for k in range(1, int(d / 0.01) + 2):
            t = min(d, k * 0.01)
            out.append((x + t * math.cos(yaw), y + t * math.sin(yaw), yaw))
        x, y = x + d * math.cos(yaw), y + d * math.sin(yaw)
    return out


def test_drl_lattice_plan_finds_the_way_through_a_door_it_is_not_lined_up_with(weights):
    """A 1.2x0.8 robot 0.6 m short of a wall whose door (1.0 m for its 0.8 m) is a metre to its left: no
    straight run leads through the door from here; the lattice on the scan plans turns and drives that take
    it through without touching the wall, and finds nothing where the door is narrower than the body."""
    body = parse_body("1.2x0.8")
    p = DRLPlanner(body, weights[2])
    wall = _offset_door((0.6, 1.6))
    goal = np.array([1.4, 1.1])  # in the door (a goal beyond the local grid is taken on its bearing at its edge)
    # no straight run from here passes the wall (headings that cross it within its extent)
    through = [a for a in np.radians(np.arange(-65, 66, 1.0)) if p.free_runs(wall, np.array([a]))[0] > 2.0]
    assert not through
    segs = p.lattice_plan(wall, goal)
    assert segs is not None and 2 <= len(segs) <= p.cfg.lattice_segments
    poses = _follow(segs)
    x, y, yaw = poses[-1]  # in the door, facing through it, its front 0.3 m past the wall
    assert x + body.l_front > 1.5 and 0.59 + body.width / 2 <= y <= 1.61 - body.width / 2 and abs(yaw) < 0.1
    assert math.hypot(poses[-1][0] - goal[0], poses[-1][1] - goal[1]) < 0.4
    assert min(_rect_clearance(body, q, wall) for q in poses) > 0.0  # never touching it
    assert p.lattice_plan(_offset_door((0.6, 1.35)), goal) is None  # 0.75 m: no way for a 0.8 m body


def test_drl_lattice_plan_hands_one_segment_to_the_next_within_one_scan(weights):
    """Where a lattice plan's drive ends, the same control period starts the turn to the next segment's
    heading (a turn in place, the recovery's) and feeds the moving-obstacle tracker that period's scan once
    (handing over by re-entering plan() fed it twice, its clock pushed a period ahead)."""
    body = PRESETS["go2"]
    p = DRLPlanner(body, weights[2])
    seen = []
    update = p.crowd.tracker.update
    p.crowd.tracker.update = lambda pts, pose, t, dt=0.1: (seen.append(t), update(pts, pose, t, dt))[1]
    world = _offset_door((0.6, 1.6), wall_x=3.0)  # nothing near
    p._drive, p._plan = (-0.5, 0.0, 0.5), [(math.pi / 2, 0.8)]  # driven 0.5 m of 0.5: the next is a left turn
    cmd = p.plan(_obs(world, 0.0, 0.0), (2.5, 0.0))
    assert seen == [0.0]
    assert p._drive is None and p._escape_yaw == pytest.approx(math.pi / 2) and p._plan == [(math.pi / 2, 0.8)]
    assert cmd.v == 0.0 and cmd.w > 0.0  # turning in place toward it
    cmds = [p.plan(_obs(world, 0.0, cmd.w, pose=Pose2D(0.0, 0.0, math.pi / 2)), (2.5, 0.0))]
    assert p._drive is not None and not p._plan and cmds[0].v > 0.0  # facing it: the drive starts at once
