"""DWA on cases with a known answer."""

import numpy as np

from navcore.cerebellum.dwa import DWA, DWAConfig

GO2 = (np.array([0.35, 0.35, 0.155]), np.array([0.6, 1.2, 1.0, 2.5]))


def wall(x0, x1, y0, y1, step=0.05):
    n = int(max(abs(x1 - x0), abs(y1 - y0)) / step) + 1
    return np.stack([np.linspace(x0, x1, n), np.linspace(y0, y1, n)], 1)


def test_open_space_goal_ahead_accelerates_straight():
    dwa = DWA(*GO2)
    v, w = dwa.plan(np.zeros((0, 2)), np.array([4.0, 0.0]), np.zeros(2))
    assert v == np.float64(0.1)  # a_v_max * dt: the most it can do from rest
    assert abs(w) < 1e-9


def test_goal_to_the_left_turns_left():
    dwa = DWA(*GO2)
    v, w = dwa.plan(np.zeros((0, 2)), np.array([0.0, 3.0]), np.array([0.3, 0.0]))
    assert w > 0


def test_wall_ahead_is_not_driven_into():
    dwa = DWA(*GO2)
    pts = wall(0.8, 0.8, -3, 3)  # a wall 0.45 m in front of the nose
    vel = np.array([0.6, 0.0])
    poses, mask, first = dwa.rollouts(vel)
    v, w = dwa.plan(pts, np.array([3.0, 0.0]), vel)
    k = int(np.argmin(np.abs(first - np.array([v, w])).sum(1)))
    clear = np.where(mask[k], dwa.clearance(poses[k : k + 1], pts)[0], np.inf).min()
    assert clear > dwa.cfg.safety  # the chosen rollout stays clear
    assert v < 0.6  # brakes


def test_footprint_decides_whether_a_gap_is_taken():
    """Two walls leave a 0.6 m gap straight ahead: a 0.31 m wide go2 drives through, a 0.9 m wide body must not."""
    pts = np.concatenate([wall(1.2, 1.2, 0.3, 3.0), wall(1.2, 1.2, -3.0, -0.3)])
    goal = np.array([4.0, 0.0])
    narrow = DWA(*GO2)
    v, w = narrow.plan(pts, goal, np.array([0.4, 0.0]))
    assert v >= 0.3 and abs(w) < 0.3
    wide = DWA(np.array([0.4, 0.4, 0.45]), GO2[1])
    poses, mask, first = wide.rollouts(np.array([0.4, 0.0]))
    v2, w2 = wide.plan(pts, goal, np.array([0.4, 0.0]))
    k = int(np.argmin(np.abs(first - np.array([v2, w2])).sum(1)))
    clear = np.where(mask[k], wide.clearance(poses[k : k + 1], pts)[0], np.inf).min()
    assert clear > wide.cfg.safety


def test_look_ahead_grows_with_speed():
    dwa = DWA(*GO2, cfg=DWAConfig())
    _, mask, _ = dwa.rollouts(np.zeros(2))
    horizon = mask.sum(1) * dwa.cfg.sim_dt
    slow, fast = horizon[dwa.targets[:, 0] == 0].max(), horizon[dwa.targets[:, 0] == dwa.targets[:, 0].max()].min()
    assert fast > slow


def test_boxed_in_brakes():
    dwa = DWA(*GO2)
    ang = np.linspace(-np.pi, np.pi, 200)
    ring = np.stack([0.4 * np.cos(ang), 0.4 * np.sin(ang)], 1)  # obstacles touching the body all round
    v, w = dwa.plan(ring, np.array([3.0, 0.0]), np.array([0.3, 0.0]))
    assert v < 0.3
