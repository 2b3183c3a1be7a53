"""Local planners behind the navigator's interface: ``plan(observation, target_xy, bev_map) -> VelocityCommand``.

``observation.points`` are (N, 2) robot-frame obstacle points (any count,
any field of view), ``observation.pose`` the odometry pose, and
``observation.velocity`` the current (v, w); ``target_xy`` is a world-frame
(sub-)goal a few metres ahead. The map is not used: these planners react to
points only. Commands respect the body's speed and acceleration limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from navcore.cerebellum.dwa import DWA, DWAConfig
from navcore.cerebellum.features import BodyLimits, action_to_velocity, sector_points, state_vector
from navcore.cerebellum.policy import NumpyPolicy
from navcore.cerebellum.world import DT, accel_limited
from navcore.embodiment import Embodiment
from navcore.types import Observation, VelocityCommand

DEFAULT_WEIGHTS = Path(__file__).resolve().parent / "weights" / "policy.npz"


@dataclass(frozen=True)
class PlannerConfig:
    dt: float = DT  # s, the navigator's 10 Hz control period (the policy was trained at it)
    goal_tolerance: float = 0.3  # m; within this of the target the planner brakes (training's arrival radius)


class _Base:
    def __init__(self, embodiment: Embodiment, cfg: PlannerConfig = PlannerConfig()):
        self.embodiment, self.cfg = embodiment, cfg
        self.body = BodyLimits.from_embodiment(embodiment)
        self.dims, self.limits = self.body.dims, self.body.limits
        self._last = np.zeros(2)

    def reset(self) -> None:
        self._last = np.zeros(2)

    def _inputs(self, observation: Observation, target_xy) -> tuple[np.ndarray, np.ndarray, float]:
        pose = observation.pose
        gx, gy = pose.to_robot_frame(float(target_xy[0]), float(target_xy[1]))
        vel = np.asarray(observation.velocity, dtype=np.float64)  # odometry; the sim zeroes it on a bump
        return np.array([gx, gy]), vel, math.hypot(gx, gy)

    def _finish(self, desired: np.ndarray, vel: np.ndarray) -> VelocityCommand:
        cmd = accel_limited(desired, vel, self.limits, self.cfg.dt, v_min=min(self.embodiment.v_min, 0.0))
        self._last = cmd
        return VelocityCommand(float(cmd[0]), float(cmd[1]))

    def _stop(self, vel: np.ndarray) -> VelocityCommand:
        # brake within the acceleration limits; ``stop=True`` is the navigator's call (it ends the episode)
        return self._finish(np.zeros(2), vel)


class DRLPlanner(_Base):
    """The cerebellum: PointNet + SAC actor, numpy forward pass (one thread, ~0.1-0.2 ms)."""

    def __init__(self, embodiment: Embodiment, weights_path: str | Path | None = None, cfg: PlannerConfig = PlannerConfig()):
        super().__init__(embodiment, cfg)
        path = Path(weights_path) if weights_path is not None else DEFAULT_WEIGHTS
        if not path.is_file():
            raise FileNotFoundError(f"no cerebellum weights at {path}; train with `fsunav cerebellum train`")
        self.policy = NumpyPolicy(path)

    def plan(self, observation: Observation, target_xy, bev_map=None) -> VelocityCommand:
        goal, vel, dist = self._inputs(observation, target_xy)
        if dist < self.cfg.goal_tolerance:
            return self._stop(vel)
        return self._finish(self.command(observation.points, goal, vel), vel)

    def command(self, points: np.ndarray | None, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """Robot-frame points and goal, current (v, w) -> desired (v, w) before acceleration limits."""
        phi, d = sector_points(points)
        state = state_vector(goal, vel, self.limits, self.dims)
        action = self.policy.act(phi, d, self.dims, state)
        return action_to_velocity(action, self.limits)


class DWAPlanner(_Base):
    """The classical baseline (see :mod:`navcore.cerebellum.dwa`)."""

    def __init__(self, embodiment: Embodiment, dwa: DWAConfig = DWAConfig(), cfg: PlannerConfig = PlannerConfig()):
        super().__init__(embodiment, cfg)
        self.dwa = DWA(self.dims, self.limits, dwa, cfg.dt)

    def plan(self, observation: Observation, target_xy, bev_map=None) -> VelocityCommand:
        goal, vel, dist = self._inputs(observation, target_xy)
        if dist < self.cfg.goal_tolerance:
            return self._stop(vel)
        return self._finish(self.command(observation.points, goal, vel), vel)

    def command(self, points: np.ndarray | None, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        phi, d = sector_points(points, self.dwa.cfg.max_points) if points is not None and len(points) else (np.zeros(0), np.zeros(0))
        pts = np.stack([d * np.cos(phi), d * np.sin(phi)], axis=1)
        return self.dwa.plan(pts, goal, vel)


class StraightPlanner(_Base):
    """Turn toward the target and drive at it, blind to obstacles: the floor of the comparison."""

    def plan(self, observation: Observation, target_xy, bev_map=None) -> VelocityCommand:
        goal, vel, dist = self._inputs(observation, target_xy)
        if dist < self.cfg.goal_tolerance:
            return self._stop(vel)
        return self._finish(self.command(observation.points, goal, vel), vel)

    def command(self, points, goal: np.ndarray, vel: np.ndarray) -> np.ndarray:
        ang = math.atan2(goal[1], goal[0])
        w = float(np.clip(2.0 * ang, -self.limits[1], self.limits[1]))
        v = self.limits[0] * max(0.0, math.cos(ang)) ** 4  # slow down while turning
        return np.array([v, w])


def make_planner(name: str, embodiment: Embodiment, weights_path: str | Path | None = None,
                 dwa: DWAConfig | None = None):
    """drl | dwa | straight -> a planner for this body."""
    if name == "drl":
        return DRLPlanner(embodiment, weights_path)
    if name == "dwa":
        return DWAPlanner(embodiment, dwa or DWAConfig())
    if name == "straight":
        return StraightPlanner(embodiment)
    raise ValueError(f"unknown planner {name!r}: use drl, dwa or straight")
