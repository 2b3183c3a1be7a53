"""The discrete FMM follower on hand-made maps."""

import math

import numpy as np
import pytest

from navcore.cerebrum.bev import FREE, OCCUPIED, BEVMap
from navcore.embodiment import PRESETS
from navcore.planners import DiscreteAction, make_planner
from navcore.types import CameraIntrinsics, CameraSpec, Observation, Pose2D


def _doorway_map(gap: float) -> BEVMap:
    """A known, free 6 x 6 m floor with a wall across y = 3 m and a gap of ``gap`` m centred on x = 3 m."""
    bev = BEVMap(center=(3.0, 3.0))
    ix0, iy0 = bev.world_to_cell(0.0, 0.0)
    ix1, iy1 = bev.world_to_cell(6.0, 6.0)
    bev.grid[iy0:iy1, ix0:ix1] = FREE
    wy0 = bev.world_to_cell(0.0, 2.95)[1]
    wy1 = bev.world_to_cell(0.0, 3.05)[1]
    gx0 = bev.world_to_cell(3.0 - gap / 2, 0.0)[0]
    gx1 = bev.world_to_cell(3.0 + gap / 2, 0.0)[0]
    bev.grid[int(wy0):int(wy1), ix0:ix1] = OCCUPIED
    bev.grid[int(wy0):int(wy1), int(gx0):int(gx1)] = FREE
    bev.version += 1
    return bev


def _drive(planner, bev, pose, goal, steps=80):
    cam = CameraSpec(CameraIntrinsics.from_hfov(640, 480, 79.0))
    visited = []
    for _ in range(steps):
        obs = Observation(rgb=np.zeros((1, 1, 3), np.uint8), depth=np.zeros((1, 1), np.float32), pose=pose,
                          camera=cam, time=0.0)
        cmd = planner.plan(obs, goal, bev)
        if planner.last_status == "at_goal":
            return pose, visited
        if cmd is DiscreteAction.MOVE_FORWARD:
            pose = Pose2D(pose.x + 0.25 * math.cos(pose.yaw), pose.y + 0.25 * math.sin(pose.yaw), pose.yaw)
        elif cmd is DiscreteAction.TURN_LEFT:
            pose = Pose2D(pose.x, pose.y, pose.yaw + math.radians(30))
        elif cmd is DiscreteAction.TURN_RIGHT:
            pose = Pose2D(pose.x, pose.y, pose.yaw - math.radians(30))
        visited.append((round(pose.x, 2), round(pose.y, 2)))
    return pose, visited


def test_follower_takes_a_doorway_the_inflated_map_allows():
    # a 0.5 m gap: the inflated map lets the 0.36 m habitat body through, but one step inside it the body could
    # no longer turn in place. The follower used to refuse that step and shuttle between two cells in front of
    # the door for good; it must go through when that is the only way toward the goal.
    body = PRESETS["habitat"]
    planner = make_planner("fmm", body)
    bev = _doorway_map(0.5)
    goal = (3.0, 4.5)
    pose, visited = _drive(planner, bev, Pose2D(3.0, 1.5, math.pi / 2), goal)
    assert math.hypot(pose.x - goal[0], pose.y - goal[1]) <= planner.goal_radius + 0.05, visited[-10:]


def test_velocity_planners_subgoal_stays_in_sight_through_a_doorway():
    from navcore.planners import FMMFollower

    body = PRESETS["go2"]
    f = FMMFollower(body)
    bev = _doorway_map(1.0)
    cam = CameraSpec(CameraIntrinsics.from_hfov(640, 480, 79.0))
    obs = Observation(rgb=np.zeros((1, 1, 3), np.uint8), depth=np.zeros((1, 1), np.float32),
                      pose=Pose2D(1.5, 2.4, 0.0), camera=cam, time=0.0)
    goal = (1.0, 4.5)  # through the door at x = 3 m, then back left
    blind = f.subgoal(obs, goal, bev, 3.0, visible_min=99.0)  # 3 m down the gradient, wherever that is
    seen = f.subgoal(obs, goal, bev, 3.0)
    grid, _ = f.field(goal, bev, (1.5, 2.4))
    assert not grid.line_free(1.5, 2.4, *blind)  # past the door frame, behind the wall
    # handed on at the full 3 m on the bearing of a path point in sight, at least 1 m down the path
    assert math.hypot(seen[0] - 1.5, seen[1] - 2.4) == pytest.approx(3.0)
    ux, uy = (seen[0] - 1.5) / 3.0, (seen[1] - 2.4) / 3.0
    assert grid.line_free(1.5, 2.4, 1.5 + 0.9 * ux, 2.4 + 0.9 * uy)
    bx, by = blind[0] - 1.5, blind[1] - 2.4
    assert math.atan2(uy, ux) < math.atan2(by, bx) - 0.1  # turned away from the door frame's far side
