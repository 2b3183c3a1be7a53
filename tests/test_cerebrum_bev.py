"""The BEV map from synthetic depth of known boxes, and frontier scoring on hand-made maps."""

import math
from dataclasses import replace

import numpy as np
import pytest

from navcore.cerebrum.bev import FREE, OCCUPIED, UNKNOWN, BEVMap
from navcore.cerebrum.config import FrontierConfig, MapConfig
from navcore.cerebrum.fakes import Box, BoxRobot, room_world
from navcore.cerebrum.frontiers import distance_field, extract_frontiers, traversable_grid
from navcore.types import Pose2D


def _map_of(world, pose, stride=1):
    obs = BoxRobot(world, pose).observe()
    m = BEVMap(MapConfig(pixel_stride=stride), (3.0, 3.0))
    m.update(obs)
    return m, obs


def test_box_in_front_is_occupied_and_the_floor_before_it_free():
    # a 0.6 m high box whose front face is 2 m ahead of the robot
    world = room_world(6.0, [Box(3.0, 2.5, 3.5, 3.5, 0.6, 5, "chair")])
    m, _ = _map_of(world, Pose2D(1.0, 3.0, 0.0))
    assert m.state_at(3.01, 3.0) == OCCUPIED  # the front face
    for x in (1.3, 2.0, 2.8):  # ray-traced free floor, also closer than the camera can see the floor
        assert m.state_at(x, 3.0) == FREE, x
    assert m.state_at(3.25, 3.0) != FREE  # behind the face: never seen free
    # beside the box the rays reach the far wall (5 m): free up to it, the wall occupied
    assert m.state_at(4.5, 3.9) == FREE
    assert m.state_at(1.0, 2.0) == UNKNOWN  # behind the camera's field of view


def test_obstacle_above_the_band_is_not_an_obstacle():
    # a shelf 1.8-2.0 m up (above the body) must not block the floor under it
    world = room_world(6.0, [Box(2.5, 2.5, 3.5, 3.5, 2.0, 5, "shelf", z0=1.8)])
    m, _ = _map_of(world, Pose2D(1.0, 3.0, 0.0))
    assert m.state_at(3.0, 3.0) == FREE


def test_map_grows_when_the_view_leaves_it():
    world = room_world(12.0)
    obs = BoxRobot(world, Pose2D(1.0, 6.0, 0.0)).observe()
    m = BEVMap(replace(MapConfig(pixel_stride=2), initial_extent=2.0), (1.0, 6.0))
    m.update(obs)
    assert m.state_at(5.5, 6.0) == FREE  # 4.5 m ahead, far outside the initial 2 m map
    assert m.origin_x <= 1.0 and m.origin_x + m.shape[1] * m.res >= 5.5


def test_png_export_has_three_levels_and_placement():
    world = room_world(6.0, [Box(3.0, 2.5, 3.5, 3.5, 0.6, 5, "chair")])
    m, _ = _map_of(world, Pose2D(1.0, 3.0, 0.0))
    png, meta = m.to_png()
    import cv2

    img = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_UNCHANGED)
    assert img.shape == (meta["height"], meta["width"])
    assert set(np.unique(img)) == {0, 128, 255}


def _handmade(unknown_right=True):
    """10 x 6 m map at 5 cm: left half free, a wall at x = 5 with a 1 m gap at y in [2.5, 3.5]."""
    m = BEVMap(replace(MapConfig(), initial_extent=12.0), (5.0, 3.0))
    g = np.zeros(m.shape, np.uint8)
    xs, ys = m.cell_to_world(np.arange(m.shape[1]), np.arange(m.shape[0]))
    X, Y = np.meshgrid(xs, ys)
    inside = (X > 0) & (X < 10) & (Y > 0) & (Y < 6)
    g[inside & (X < 5)] = FREE
    wall = inside & (np.abs(X - 5.0) < 0.05) & ~((Y > 2.5) & (Y < 3.5))
    g[wall] = OCCUPIED
    border = (~inside) & (X > -0.1) & (X < 10.1) & (Y > -0.1) & (Y < 6.1)
    g[border & (X < 5)] = OCCUPIED
    m.grid[:] = g
    return m


def _robot_field(m, pose):
    """The coarse traversability grid and the geodesic field from the robot, as the spatial layer builds them."""
    grid = traversable_grid(m, 0.1, 0.22, keep_clear=(pose.x, pose.y))
    src = np.zeros(grid.free.shape, bool)
    cx, cy = grid.to_cell(pose.x, pose.y)
    src[cy, cx] = True
    return grid, distance_field(grid, src)


def test_frontier_at_the_door_gap_is_found_and_scored():
    m = _handmade()
    grid, field = _robot_field(m, Pose2D(1.0, 3.0, 0.0))
    fr = extract_frontiers(m, grid, field, FrontierConfig())
    assert fr, "the gap in the wall is a frontier"
    best = fr[0]
    assert 4.8 <= best.x <= 5.1 and 2.5 <= best.y <= 3.5
    # D is geodesic and here close to straight: from x=1 to the gap at x~5
    assert best.distance == pytest.approx(4.0, abs=0.4)
    # J = I / (D + eps) * M_vis with I the unknown area within 2 m
    assert best.utility == pytest.approx(best.info_m2 / (best.distance + 0.5), rel=1e-6)
    assert 3.0 < best.info_m2 < 4 * 4.0  # about a half-disk of radius 2 m beyond the wall


def test_visited_frontiers_are_masked_and_nearer_ones_win_by_distance():
    m = _handmade()
    grid, field = _robot_field(m, Pose2D(1.0, 3.0, 0.0))
    m.mark_visited(Pose2D(4.9, 3.0, 0.0), radius=1.0)
    assert extract_frontiers(m, grid, field, FrontierConfig()) == []  # M_vis = 0
    # the nearest-frontier baseline ignores M_vis and I
    assert extract_frontiers(m, grid, field, FrontierConfig(), use_utility=False)


def test_geodesic_distance_goes_around_a_wall():
    m = _handmade()
    # target behind the wall, robot in front of the wall's solid part: path through the gap
    grid = traversable_grid(m, 0.1, 0.2, keep_clear=(4.0, 1.0))
    src = np.zeros(grid.free.shape, bool)
    cx, cy = grid.to_cell(6.0, 1.0)
    src[cy, cx] = True
    field = distance_field(grid, src)
    rx, ry = grid.to_cell(4.0, 1.0)
    d = field[ry, rx]
    straight = 2.0
    via_gap = math.hypot(1.0, 1.5) + math.hypot(1.0, 1.5)  # to the gap's edge and down again
    assert d > straight + 0.5
    assert d == pytest.approx(via_gap, abs=0.6)


def test_a_detector_frame_marks_what_it_saw_within_look_range_as_looked():
    world = room_world(8.0)
    m, _ = _map_of(world, Pose2D(1.0, 4.0, 0.0), stride=2)
    assert not m.looked.any()  # depth alone looks at nothing
    xs, ys = m.frame_cells(3.0)
    assert len(xs) > 0 and np.all(np.hypot(xs - 1.0, ys - 4.0) <= 3.3)
    m.mark_looked(xs, ys)
    assert m.looked[m.world_to_cell(2.5, 4.0)[::-1]]  # 1.5 m ahead: looked at
    assert m.state_at(5.5, 4.0) == FREE and not m.looked[m.world_to_cell(5.5, 4.0)[::-1]]  # 4.5 m: mapped only
    unl = m.unlooked_free()
    assert unl[m.world_to_cell(5.5, 4.0)[::-1]] and not unl[m.world_to_cell(2.5, 4.0)[::-1]]
    assert not (unl & (m.grid != FREE)).any()


def test_frame_cells_survive_no_growth_and_points_marked_after_growth_land_in_place():
    world = room_world(12.0)
    obs = BoxRobot(world, Pose2D(1.0, 6.0, 0.0)).observe()
    m = BEVMap(replace(MapConfig(pixel_stride=2), initial_extent=2.0), (1.0, 6.0))
    m.update(obs)
    xs, ys = m.frame_cells(3.0)  # world points: a round that finishes after the map grew still marks them
    m.ensure_contains(-20.0, -20.0, 1.0, 6.0)  # the grid grows on the left and bottom
    assert m.frame_cells(3.0)[0].size == 0  # the stale frame is dropped, not misplaced
    m.mark_looked(xs, ys)
    assert m.looked[m.world_to_cell(3.0, 6.0)[::-1]]
    assert not m.looked[m.world_to_cell(-5.0, 6.0)[::-1]]


def test_coverage_frontiers_lead_to_mapped_floor_the_detector_never_looked_at():
    m = _handmade()
    X, _ = np.meshgrid(*m.cell_to_world(np.arange(m.shape[1]), np.arange(m.shape[0])))
    m.grid[(m.grid == UNKNOWN) & (X > 5.0) & (X < 10.0)] = FREE  # the right room is mapped too
    m.grid[(X >= 9.95) & (X <= 10.1)] = OCCUPIED
    grid, field = _robot_field(m, Pose2D(1.0, 3.0, 0.0))
    cfg = FrontierConfig()
    m.looked[:] = (X < 5.0)  # the detector looked at the left room only
    m.mark_visited(Pose2D(4.7, 3.0, 0.0), radius=1.0)  # and the robot drove up to the door
    fr = extract_frontiers(m, grid, field, cfg, coverage=True)
    assert fr and all(f.coverage for f in fr)
    best = fr[0]
    assert 4.6 <= best.x <= 5.1 and 2.5 <= best.y <= 3.5  # at the door, visited or not
    assert best.info_m2 >= cfg.coverage_min_m2
    assert best.utility == pytest.approx(best.info_m2 / (best.distance + cfg.eps), rel=1e-6)
    m.looked[:] = True  # everything looked at: no coverage frontier
    assert extract_frontiers(m, grid, field, cfg, coverage=True) == []
    _, Y = np.meshgrid(*m.cell_to_world(np.arange(m.shape[1]), np.arange(m.shape[0])))
    m.looked[:] = ~((np.abs(X - 7.5) < 0.2) & (np.abs(Y - 3.0) < 0.2))  # one 0.4 m patch unlooked: noise
    assert extract_frontiers(m, grid, field, cfg, coverage=True) == []
    assert extract_frontiers(m, grid, field, replace(cfg, coverage_min_m2=0.1), coverage=True)
