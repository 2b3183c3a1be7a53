"""The spatial layer: BEV map, scored frontiers and VLM waypoints.

Hybrid exploration rule (used by the rule layer's target choice):
1. a fresh, accepted VLM waypoint wins over frontiers until it is reached,
   found unreachable or older than ``max_age_steps``;
2. otherwise the frontier with the highest J(f);
3. no frontier left: the best coverage frontier, at mapped floor that the
   detector never looked at (depth is mapped every step, detection only in
   VLM rounds, which the cooldown spaces out);
4. none of those either: exploration is exhausted.

A waypoint pixel is back-projected with the depth under it (median of a small
patch) at the pose at which its image was taken, then accepted only if it
lands on *known free* floor that the robot can reach in the current map.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navcore.cerebrum.bev import FREE, BEVMap
from navcore.cerebrum.config import CerebrumConfig, PlannerConfig
from navcore.cerebrum.frontiers import (
    Frontier,
    TraversableGrid,
    disk_mask,
    distance_field,
    extract_frontiers,
    traversable_grid,
)
from navcore.embodiment import Embodiment
from navcore.geometry import pixel_to_world, robust_box_depth
from navcore.types import Observation, Pose2D


def inflation_radius(body: Embodiment, cfg: PlannerConfig) -> float:
    """Obstacle inflation (m) for planning: see ``PlannerConfig.inflation_margin``."""
    return 0.5 * (body.inscribed_radius + body.radius) + cfg.inflation_margin


@dataclass
class Waypoint:
    x: float
    y: float
    u: float
    v: float
    created_step: int


@dataclass
class WaypointCheck:
    accepted: bool
    reason: str
    x: float | None = None
    y: float | None = None


class SpatialLayer:
    def __init__(self, config: CerebrumConfig, embodiment: Embodiment, start: Pose2D | None = None) -> None:
        self.cfg = config
        self.body = embodiment
        self.bev = BEVMap(config.map, (start.x, start.y) if start else (0.0, 0.0))
        self.inflation = inflation_radius(embodiment, config.planner)
        self._field_key: tuple | None = None
        self._grid: TraversableGrid | None = None
        self._field: np.ndarray | None = None
        self.frontiers: list[Frontier] = []
        self.frontier_blacklist: list[tuple[float, float]] = []
        self.pose: Pose2D | None = None

    def update(self, obs: Observation) -> None:
        self.pose = obs.pose
        self.bev.update(obs, visited_radius=self.cfg.frontier.visited_radius)

    # ------------------------------------------------------------ fields
    def robot_field(self) -> tuple[TraversableGrid, np.ndarray]:
        """Geodesic distance from the robot over the inflated map (cached per map version)."""
        assert self.pose is not None, "update() first"
        key = (self.bev.version, round(self.pose.x, 3), round(self.pose.y, 3))
        if key != self._field_key:
            grid = traversable_grid(
                self.bev, self.cfg.frontier.fmm_cell, self.inflation,
                self.cfg.planner.unknown_traversable, keep_clear=(self.pose.x, self.pose.y),
            )
            cx, cy = grid.to_cell(self.pose.x, self.pose.y)
            src = np.zeros(grid.free.shape, bool)
            if grid.inside(cx, cy):
                src[cy, cx] = True
            self._grid, self._field = grid, distance_field(grid, src)
            self._field_key = key
        assert self._grid is not None and self._field is not None
        return self._grid, self._field

    def geodesic_to(self, x: float, y: float, radius: float = 0.0) -> float:
        """Geodesic distance (m) from the robot to the nearest traversable cell within ``radius`` of (x, y)."""
        grid, field = self.robot_field()
        cx, cy = grid.to_cell(x, y)
        if radius <= 0:
            return float(field[cy, cx]) if grid.inside(cx, cy) else math.inf
        m = disk_mask(field.shape, cx, cy, radius / grid.res)
        vals = field[m]
        return float(vals.min()) if vals.size else math.inf

    # ------------------------------------------------------------ frontiers
    def compute_frontiers(self) -> list[Frontier]:
        grid, field = self.robot_field()
        self.frontiers = extract_frontiers(
            self.bev, grid, field, self.cfg.frontier, use_utility=self.cfg.frontier_utility,
            blacklist=self.frontier_blacklist,
        )
        if not self.frontiers and self.cfg.frontier_utility:
            # M_vis only ranks: a frontier the robot passed facing away still leads somewhere,
            # so before exploration counts as exhausted the masked ones come back, nearest first
            self.frontiers = extract_frontiers(
                self.bev, grid, field, self.cfg.frontier, use_utility=False, blacklist=self.frontier_blacklist,
            )
        if not self.frontiers and self.cfg.frontier.coverage:
            self.frontiers = extract_frontiers(
                self.bev, grid, field, self.cfg.frontier, use_utility=self.cfg.frontier_utility,
                blacklist=self.frontier_blacklist, coverage=True,
            )
        return self.frontiers

    def blacklist_frontier(self, x: float, y: float) -> None:
        self.frontier_blacklist.append((x, y))

    # ------------------------------------------------------------ waypoints
    def check_waypoint(self, uv: tuple[float, float], obs: Observation) -> WaypointCheck:
        """Back-project a waypoint pixel from ``obs`` (its own pose) and test it against the map."""
        u, v = float(uv[0]), float(uv[1])
        intr = obs.camera.intrinsics
        if not (0 <= u < intr.width and 0 <= v < intr.height):
            return WaypointCheck(False, f"pixel ({u:.0f}, {v:.0f}) is outside the {intr.width}x{intr.height} image")
        p = self.cfg.waypoint.patch
        d = robust_box_depth(obs.depth, (u - p, v - p, u + p, v + p), central=1.0)
        if d is None:
            return WaypointCheck(False, "no depth under the waypoint pixel")
        wx, wy, wz = pixel_to_world(u, v, d, obs.camera, obs.pose)
        wx, wy = float(wx), float(wy)
        if abs(wz) > 0.15:
            return WaypointCheck(False, f"the pixel is not floor (it is {wz:.2f} m above it)", wx, wy)
        if self.bev.state_at(wx, wy) != FREE:
            return WaypointCheck(False, "the point is not known free floor in the map", wx, wy)
        assert self.pose is not None
        if math.hypot(wx - self.pose.x, wy - self.pose.y) < self.cfg.waypoint.min_distance:
            return WaypointCheck(False, "the point is too close to be progress", wx, wy)
        dist = self.geodesic_to(wx, wy, radius=0.3)
        if not math.isfinite(dist):
            return WaypointCheck(False, "the point is not reachable in the map", wx, wy)
        return WaypointCheck(True, f"free floor {dist:.1f} m away along the map", wx, wy)
