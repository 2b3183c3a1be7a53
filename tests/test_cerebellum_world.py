"""The training world: ray casts, footprint contact and episodes on known maps."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from navcore.cerebellum.env import EpisodeConfig, EpisodeSpec, NavEnv
from navcore.cerebellum.maps import GridMap, distance_field
from navcore.cerebellum.world import BatchWorld, point_rect_distance


def box_room(n=128, res=0.05, wall=2):
    occ = np.zeros((n, n), bool)
    occ[:wall], occ[-wall:], occ[:, :wall], occ[:, -wall:] = True, True, True, True
    return occ


def test_scan_matches_walls_of_a_square_room():
    occ = box_room()
    w = BatchWorld(1, occ.shape, 0.05, max_people=1)
    w.edt[0] = distance_field(occ, 0.05)
    w.pose[0] = (3.2, 3.2, 0.0)  # centre of a 6.4 m room whose walls are 0.1 m thick
    r = w.scan()[0]
    ang = w.beam_angles
    # the distance to the inner wall face along each beam
    expect = np.minimum(3.1 / np.maximum(np.abs(np.cos(ang)), 1e-9), 3.1 / np.maximum(np.abs(np.sin(ang)), 1e-9))
    # the hit is finished on the occupied cell's edge: exact to rounding, never beyond the wall
    assert np.abs(r - expect).max() < 1e-6


@pytest.mark.parametrize("exact", [True, False])
def test_scan_reads_an_oblique_wall_exactly_not_a_cell_short(exact):
    """From random poses near a straight wall, every beam that meets it reads its true distance; the bare
    sphere trace (``exact=False``) stops in the last free cell, up to a cell short, more at a slant."""
    from navcore.cerebellum.world import ScanSpec

    occ = np.zeros((160, 160), bool)
    occ[:, 120:] = True  # wall face at x = 6.0 m
    w = BatchWorld(1, occ.shape, 0.05, max_people=1, scan=ScanSpec(exact=exact))
    w.edt[0] = distance_field(occ, 0.05)
    rng = np.random.default_rng(3)
    errors = []
    for _ in range(40):
        x, y, yaw = rng.uniform(2.0, 5.8), rng.uniform(2.5, 5.5), rng.uniform(-math.pi, math.pi)
        w.pose[0] = (x, y, yaw)
        r, ang = w.scan()[0], yaw + w.beam_angles
        c = np.cos(ang)
        truth = np.where(c > 0.3, (6.0 - x) / np.maximum(c, 1e-9), np.inf)  # up to 73 deg off the normal
        hy = y + truth * np.sin(ang)
        seen = np.isfinite(truth) & (hy > 0.3) & (hy < 7.7)
        errors.append(r[seen] - truth[seen])
    e = np.concatenate(errors)
    assert e.max() < 1e-6  # never reads through the wall
    if exact:
        assert np.abs(e).max() < 1e-6
    else:
        assert e.mean() < -0.02 and e.min() < -0.05


def test_scan_has_no_phantom_points_beside_a_door_jamb():
    """A beam that grazes a door jamb's corner (within the sphere trace's stopping distance, 0.6 cell) but
    misses it reads the wall it does reach: every range is the brute-force first entry into an occupied
    cell. The trace used to keep its short reading there, a point up to 5 cm inside the opening, which
    made a 0.95 m door look 0.87 m wide to a 0.8 m wide robot."""
    # the brute-force march the scan benchmark checks against
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from scan_exactness import first_entry

    res = 0.05
    occ = np.zeros((140, 140), bool)
    occ[:2], occ[-2:], occ[:, :2], occ[:, -2:] = True, True, True, True
    occ[70:73, :60] = occ[70:73, 79:] = True  # a wall 0.15 m thick with a 0.95 m door, x in [3.0, 3.95)
    w = BatchWorld(1, occ.shape, res, max_people=1)
    w.edt[0] = distance_field(occ, res)
    rng = np.random.default_rng(5)
    worst, grazing = 0.0, 0
    for _ in range(30):
        x, y, yaw = rng.uniform(3.1, 3.85), rng.uniform(3.8, 4.4), rng.uniform(-math.pi, math.pi)
        w.pose[0] = (x, y, yaw)
        r = w.scan()[0]
        march = first_entry(occ, res, (0.0, 0.0), x, y, yaw + w.beam_angles, 8.0, step=0.0005)
        for a, got, truth in zip(yaw + w.beam_angles, r, march, strict=True):
            if np.isfinite(truth):
                worst = max(worst, abs(got - truth))
            # beams that pass within 3 cm of a jamb corner are the ones the trace used to stop at
            for cx, cy in ((3.0, 3.5), (3.0, 3.65), (3.95, 3.5), (3.95, 3.65)):
                along = (cx - x) * math.cos(a) + (cy - y) * math.sin(a)
                off = abs(-(cx - x) * math.sin(a) + (cy - y) * math.cos(a))
                grazing += int(0 < along < truth - 0.05 and off < 0.03)
    assert grazing > 10  # the scene does test such beams
    assert worst < 1e-3


def test_people_are_seen_and_touch_the_footprint():
    occ = box_room()
    w = BatchWorld(1, occ.shape, 0.05, max_people=1)
    w.edt[0] = distance_field(occ, 0.05)
    w.pose[0] = (2.0, 3.2, 0.0)
    w.body[0] = (0.3, 0.3, 0.2)
    w.p_a[0, 0] = w.p_b[0, 0] = (3.0, 3.2)
    w.p_r[0, 0], w.p_on[0, 0] = 0.25, True
    front = w.scan()[0][np.argmin(np.abs(w.beam_angles))]
    assert front == pytest.approx(0.75, abs=0.02)
    assert w.footprint_clearance()[0] == pytest.approx(0.45, abs=0.01)
    w.pose[0] = (2.5, 3.2, 0.0)  # nose 0.05 m into the person
    assert w.footprint_clearance()[0] < 0


def test_footprint_of_a_long_body_hits_a_wall_its_centre_does_not():
    occ = box_room()
    w = BatchWorld(1, occ.shape, 0.05)
    w.edt[0] = distance_field(occ, 0.05)
    w.body[0] = (0.8, 0.2, 0.15)  # 0.8 m from the drive centre to the nose
    w.pose[0] = (5.7, 3.2, 0.0)  # centre 0.6 m from the wall face at x = 6.3
    assert w.footprint_clearance()[0] < 0
    w.pose[0] = (5.7, 3.2, math.pi / 2)  # turned sideways: clear
    assert w.footprint_clearance()[0] > 0.3


def test_point_rect_distance():
    d = point_rect_distance(np.array([1.0, 0.0, -0.5, 0.1]), np.array([0.0, 0.5, 0.0, 0.0]), 0.4, 0.3, 0.2)
    np.testing.assert_allclose(d, [0.6, 0.3, 0.2, -0.2])  # inside: depth to the nearest side


def test_episode_has_a_geodesic_path_and_ends_in_success_or_collision():
    occ = box_room()
    grid = GridMap(occ, 0.05)
    body = np.array([0.25, 0.25, 0.2, 0.8, 1.5, 1.5, 3.0])
    env = NavEnv(2, lambda i, rng: EpisodeSpec(grid, body, 0, 0, False, (0, 0), 360.0, False, 2.0),
                 seed=0, grid_shape=occ.shape)
    env.reset()
    assert (env.geodesic >= 3.0).all() and (env.geodesic <= 10.0).all()
    ends = []
    for _ in range(400):
        g = env.goal_robot_frame(np.arange(2), env.subgoal)
        ang = np.arctan2(g[:, 1], g[:, 0])
        cmd = np.stack([np.where(np.abs(ang) < 0.4, 0.8, 0.0), np.clip(2 * ang, -1.5, 1.5)], 1)
        *_, outcomes = env.step_velocity(cmd)
        ends += outcomes
        if len(ends) >= 4:
            break
    assert ends and all(o.success for o in ends)  # an empty room: pure pursuit always arrives


def test_bench_subgoal_leads_a_strayed_robot_back_round_not_through_the_wall():
    """The bench re-descends the goal's geodesic field from the robot each step (the navigator re-plans):
    a robot that has wandered into the corridor beside its route gets a sub-goal back round the wall's
    end, where tracking the old route by nearest point put it on the goal's side of the wall."""
    from navcore.cerebellum.env import descent_successors
    from navcore.cerebellum.maps import geodesic_from, resample_polyline
    from navcore.cerebellum.world import sample_edt

    occ = box_room()
    occ[63:65, :100] = True  # a wall across y = 3.2 m from the left side to x = 5 m: two corridors
    grid = GridMap(occ, 0.05)
    body = np.array([0.3, 0.3, 0.2, 0.8, 1.5, 1.5, 3.0])
    spec = EpisodeSpec(grid, body, 0, 0, False, (0, 0), 360.0, False, 2.5, visible_subgoal=True)
    subs = {}
    for replan in (True, False):
        env = NavEnv(1, lambda i, rng: spec, seed=0, grid_shape=occ.shape, episode=EpisodeConfig(replan_subgoal=replan))
        env.reset()
        assert (env._next is not None) == replan
        goal = np.array([1.0, 1.5])  # in the lower corridor
        gi, gj = (int(v) for v in grid.world_to_cell(goal[0], goal[1]))
        geo = geodesic_from(grid, (gi, gj), body[2] + 0.03)
        env.geo[0], env.goal[0] = geo, goal
        if replan:
            env._next[0] = descent_successors(geo)
        route = resample_polyline(np.array([[4.0, 1.5], [1.0, 1.5]]), 0.25)  # the route's last leg
        env.path[0, : len(route)], env.path[0, len(route):] = route, route[-1]
        env.path_n[0], env.path_idx[0] = len(route), 6
        env.world.pose[0] = (1.5, 4.5, 0.0)  # strayed: in the upper corridor, 3 m from the goal through the wall
        env._update_subgoal(np.array([0]))
        subs[replan] = env.subgoal[0].copy()
        if replan:
            here = env.world.pose[0, :2]
            path = env.path[0, : env.path_n[0]]
            point = path[env._visible_subgoal(np.array([0]), np.array([min(10, env.path_n[0] - 1)]))[0]]
            line = np.linspace(here, point, 40)  # the path point the carrot is aimed at
            edt = sample_edt(env.world.edt[:1], env.world.origin[:1], env.world.res, line[None, :, 0], line[None, :, 1])
            assert (edt > body[2]).all()  # in sight along the body's corridor
            assert path[:, 0].max() > 5.0 and np.linalg.norm(path[-1] - goal) < 0.1  # round the wall's end
            # a robot pressed to a wall (centre inside the field's clearance) starts from the nearest cell
            env.world.pose[0] = (1.5, 3.2 + 0.05 + body[2] + 0.01, 0.0)
            assert not np.isfinite(env.geo[0][grid.world_to_cell(1.5, 3.2 + 0.05 + body[2] + 0.01)])
            env._update_subgoal(np.array([0]))
            assert env.subgoal[0, 1] > 3.3 and env.subgoal[0, 0] > 2.5
    assert subs[True][1] > 3.3 and subs[True][0] > 3.0  # ahead along the upper corridor, toward its open end
    assert subs[False][1] < 3.2  # the old rule: the goal's side of the wall
    # the cell-by-cell successor table follows the same steepest descent as descend_path
    from navcore.cerebellum.maps import descend_path

    start = grid.world_to_cell(1.5, 4.5)
    cells = descend_path(geo, (int(start[0]), int(start[1])))
    succ = descent_successors(geo)
    flat = cells[:, 0] * occ.shape[1] + cells[:, 1]
    assert (succ[flat[:-1]] == flat[1:]).all() and succ[flat[-1]] == -1


def test_visible_subgoal_stays_in_sight_around_a_corner():
    from dataclasses import replace

    from navcore.cerebellum.env import extend_carrot
    from navcore.cerebellum.maps import resample_polyline
    from navcore.cerebellum.world import sample_edt

    occ = box_room()
    occ[63:65, :80] = True  # a wall across y = 3.2 m from the left side to x = 4 m
    grid = GridMap(occ, 0.05)
    body = np.array([0.25, 0.25, 0.2, 0.8, 1.5, 1.5, 3.0])
    seen = {}
    for visible in (False, True):
        spec = EpisodeSpec(grid, body, 0, 0, False, (0, 0), 360.0, False, 5.0, visible_subgoal=visible)
        # the hand-made route below stands: no re-descent from the robot (tested on its own)
        env = NavEnv(1, lambda i, rng, spec=spec: spec, seed=0, grid_shape=occ.shape,
                     episode=EpisodeConfig(replan_subgoal=False))
        env.reset()
        # the route from below the wall, round its end and back above it
        path = resample_polyline(np.array([[2.0, 2.0], [5.0, 2.0], [5.0, 4.5], [2.0, 4.5]]), 0.25)
        env.path[0, : len(path)], env.path[0, len(path):] = path, path[-1]
        env.path_n[0], env.path_idx[0] = len(path), 0
        env.world.pose[0] = (3.5, 2.0, 0.0)
        env._update_subgoal(np.array([0]))
        seen[visible] = env.subgoal[0].copy()
    np.testing.assert_allclose(seen[False], (4.0, 4.5), atol=0.01)  # 5 m on: behind the wall
    here = np.array([3.5, 2.0])
    k = env._visible_subgoal(np.array([0]), np.array([env.path_n[0] - 1]))[0]
    point = env.path[0, k]
    assert point[0] == pytest.approx(5.0, abs=0.01) and 2.5 < point[1] < 4.5  # on the leg up, still in view
    line = np.linspace(here, point, 50)
    edt = sample_edt(env.world.edt[:1], env.world.origin[:1], env.world.res, line[None, :, 0], line[None, :, 1])
    assert (edt > body[2]).all()
    # handed on in that point's direction at the lookahead's 5 m (a nearer carrot reads as an arrival)
    sub = seen[True]
    assert np.linalg.norm(sub - here) == pytest.approx(5.0)
    np.testing.assert_allclose((sub - here) / 5.0, (point - here) / np.linalg.norm(point - here), atol=1e-9)
    # in the open the rule changes nothing
    open_spec = replace(spec, grid=GridMap(box_room(), 0.05), lookahead=2.0)
    env = NavEnv(1, lambda i, rng: open_spec, seed=0, grid_shape=occ.shape)
    env.reset()
    assert env.path_n[0] > 9  # >= 3 m of path: 2 m on is a path point short of the goal
    far = env.path[0, env.path_idx[0] + 8]
    here = env.world.pose[0, :2]
    np.testing.assert_allclose(env.subgoal[0], extend_carrot(here, far, 2.0))
    np.testing.assert_allclose(extend_carrot(here, far, 0.1), far)  # never pulled in
    np.testing.assert_allclose(extend_carrot(here, far, 9.0, False), far)  # nor moved at all when told not to
