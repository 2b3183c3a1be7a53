"""The sub-goals' route: a travel-cost field that keeps paths off walls (bench and navigator alike)."""

import math

import numpy as np
import pytest

from navcore.cerebellum.maps import GridMap, descend_path, geodesic_from, route_field


def _l_corridor() -> GridMap:
    """A 6.4 x 6.4 m block with an L-shaped corridor 1.4 m wide: along y = 1-2.4 m to the right, then up
    along x = 4.6-6.0 m."""
    occ = np.ones((128, 128), bool)
    occ[20:48, 10:120] = False  # y 1.0-2.4, x 0.5-6.0
    occ[20:118, 92:120] = False  # x 4.6-6.0, y 1.0-5.9
    return GridMap(occ, 0.05)


def _room(grid: GridMap, path: np.ndarray, half_width: float) -> np.ndarray:
    edt = grid.ensure_edt()
    return edt[path[:, 0], path[:, 1]] - half_width


def test_route_keeps_off_the_inner_corner_the_geodesic_hugs():
    grid, wh = _l_corridor(), 0.2
    start = grid.world_to_cell(1.0, 1.7)
    goal = grid.world_to_cell(5.3, 5.4)
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    geo = geodesic_from(grid, goal, wh + 0.03)
    plain = descend_path(geo, start)
    kept = descend_path(route_field(grid, goal, wh + 0.03, 2.0, 0.3), start)
    assert plain is not None and kept is not None
    # the shortest path cuts the inner corner (x = 4.6, y = 2.4) at the clearance the drive centre needs
    assert _room(grid, plain, wh).min() < 0.06
    # the route rounds it wider (0.5 m of room each side of the corridor's middle): the quadratic cost is
    # small near route_reach, so it trades the last few cm for a shorter way round
    assert _room(grid, kept, wh).min() > 0.12
    assert np.median(_room(grid, kept, wh)) > 0.3 > np.median(_room(grid, plain, wh))
    length = [grid.res * np.hypot(*np.diff(p, axis=0).T).sum() for p in (plain, kept)]
    assert length[1] < 1.15 * length[0]  # and is not much longer
    # both end at the goal and stay on the cells the geodesic allows
    assert tuple(kept[-1]) == goal
    assert np.isfinite(geo[kept[:, 0], kept[:, 1]]).all()


def test_route_with_no_weight_is_the_geodesic_and_unreachable_cells_stay_unreachable():
    grid = _l_corridor()
    goal = tuple(int(v) for v in grid.world_to_cell(5.3, 5.4))
    geo = geodesic_from(grid, goal, 0.23)
    flat = route_field(grid, goal, 0.23, 0.0, 0.3)
    np.testing.assert_allclose(flat, geo, rtol=1e-9, atol=1e-9)
    cost = route_field(grid, goal, 0.23, 2.0, 0.3)
    assert (np.isfinite(cost) == np.isfinite(geo)).all()
    ok = np.isfinite(geo)
    # a metre costs 1 to 3 m: the route's cost lies between the geodesic and three times it
    assert (cost[ok] >= geo[ok] - 1e-6).all() and (cost[ok] <= 3.0 * geo[ok] + 1e-6).all()


def test_bench_episodes_keep_their_start_goal_and_timeout_with_the_route():
    """The route changes only the sub-goals: start, goal and the geodesic-based timeout are the geodesic's."""
    from navcore.cerebellum.env import EpisodeConfig, EpisodeSpec, NavEnv

    grid = _l_corridor()
    body = np.array([0.25, 0.25, 0.2, 0.8, 1.5, 1.5, 3.0])
    spec = EpisodeSpec(grid, body, 0, 0, False, (0, 0), 360.0, False, 2.5, visible_subgoal=True)
    envs = {}
    for weight in (0.0, 2.0):
        env = NavEnv(1, lambda i, rng: spec, seed=3, grid_shape=grid.shape, episode=EpisodeConfig(route_weight=weight))
        env.reset()
        envs[weight] = env
    a, b = envs[0.0], envs[2.0]
    np.testing.assert_array_equal(a.goal, b.goal)
    np.testing.assert_array_equal(a.world.pose, b.world.pose)
    assert a.max_steps[0] == b.max_steps[0] and a.geodesic[0] == b.geodesic[0]
    assert not np.array_equal(a._next, b._next)  # but the descent differs


def test_navigator_subgoal_rounds_a_door_frame_wider_with_the_route():
    """The navigator's sub-goals (FMMFollower.subgoal) walk down the route field: through a 1.2 m door
    entered from the side, the walked path crosses the wall nearer the door's middle than the geodesic's."""
    from dataclasses import replace

    from navcore.cerebrum.bev import FREE, OCCUPIED, BEVMap
    from navcore.cerebrum.config import PlannerConfig
    from navcore.embodiment import PRESETS
    from navcore.planners import FMMFollower

    bev = BEVMap(center=(3.0, 3.0))
    ix0, iy0 = bev.world_to_cell(0.0, 0.0)
    ix1, iy1 = bev.world_to_cell(6.0, 6.0)
    bev.grid[iy0:iy1, ix0:ix1] = FREE
    wy0, wy1 = bev.world_to_cell(0.0, 2.95)[1], bev.world_to_cell(0.0, 3.05)[1]
    gx0, gx1 = bev.world_to_cell(2.4, 0.0)[0], bev.world_to_cell(3.6, 0.0)[0]
    bev.grid[int(wy0):int(wy1), :] = OCCUPIED  # across the whole map: no way round through unknown space
    bev.grid[int(wy0):int(wy1), int(gx0):int(gx1)] = FREE
    bev.version += 1
    robot, goal = (1.0, 1.5), (1.0, 4.5)  # below the wall on the left, the goal above it on the left
    crossing = {}
    for weight in (0.0, 2.0):
        f = FMMFollower(PRESETS["go2"], replace(PlannerConfig(), route_weight=weight))
        grid, geodesic = f.field(goal, bev, robot)
        field = f.route(goal, bev, robot)
        if weight == 0.0:
            assert field is geodesic
        cx, cy = grid.to_cell(*robot)
        cells = descend_path(field, (cy, cx))  # (row, col) = (y, x) cells
        xs, ys = grid.to_world(cells[:, 1], cells[:, 0])
        k = int(np.argmin(np.abs(ys - 3.0)))
        crossing[weight] = float(xs[k])
    # the geodesic cuts the left door frame (x = 2.4) as close as the inflation lets it; the route nearer x = 3
    assert crossing[0.0] < crossing[2.0] <= 3.0 + 0.1
    assert abs(crossing[2.0] - 3.0) < abs(crossing[0.0] - 3.0) - 0.1
    assert math.isfinite(crossing[2.0])


def test_subgoal_planner_status_and_distance_still_come_from_the_geodesic():
    from navcore.cerebrum.bev import FREE, BEVMap
    from navcore.embodiment import PRESETS
    from navcore.planners import FMMFollower
    from navcore.types import CameraIntrinsics, CameraSpec, Observation, Pose2D

    bev = BEVMap(center=(3.0, 3.0))
    ix0, iy0 = bev.world_to_cell(0.0, 0.0)
    ix1, iy1 = bev.world_to_cell(6.0, 6.0)
    bev.grid[iy0:iy1, ix0:ix1] = FREE
    bev.version += 1
    f = FMMFollower(PRESETS["go2"])
    cam = CameraSpec(CameraIntrinsics.from_hfov(640, 480, 79.0))
    obs = Observation(rgb=np.zeros((1, 1, 3), np.uint8), depth=np.zeros((1, 1), np.float32),
                      pose=Pose2D(1.0, 3.0, 0.0), camera=cam, time=0.0)
    sub = f.subgoal(obs, (5.0, 3.0), bev, 1.5)
    assert f.last_status == "ok"
    # metres along the geodesic to the goal region (0.5 m radius), not the route's cost
    assert f.last_distance == pytest.approx(3.5, abs=0.1)
    assert sub[1] == pytest.approx(3.0, abs=0.1) and sub[0] > 2.0
