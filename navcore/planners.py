"""Local planners behind one interface: the FMM follower, and the cerebellum's DRL / DWA.

``plan(observation, target_xy, bev_map) -> Command``. ``bev_map`` is the
cerebrum's :class:`navcore.cerebrum.bev.BEVMap`; a planner that needs no map
ignores it. After each call ``last_status`` says ``ok``, ``at_goal`` or
``unreachable`` so that the rule layer can drop goals it cannot reach.

The FMM follower is the paper's simulation protocol: Habitat's discrete
actions (``move_forward`` 0.25 m, ``turn_left`` / ``turn_right`` 30 deg). It
computes a Fast Marching distance field from the goal region over the BEV map
inflated by the body (unknown space counts as traversable, as in SemExp and
VLFM), cropped to a window around robot and goal, and picks greedily among
the headings one 30 deg turn apart the step that lowers that distance most
while keeping clearance (see :meth:`FMMFollower.plan`).

The DRL and DWA planners (``navcore.cerebellum.planner``) steer with velocity
commands toward a sub-goal on the same FMM path, re-chosen every step: the
farthest point at most ``subgoal_distance`` metres down it that the robot
sees, handed on at that distance on its bearing (:meth:`FMMFollower.subgoal`).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np

from navcore.cerebrum.bev import BEVMap
from navcore.cerebrum.config import PlannerConfig
from navcore.cerebrum.frontiers import disk_mask, distance_field, route_field, traversable_grid
from navcore.cerebrum.spatial import inflation_radius
from navcore.embodiment import Embodiment
from navcore.types import Command, DiscreteAction, Observation, VelocityCommand, wrap_angle


class PlannerError(RuntimeError):
    """A planner that cannot be built (unknown name, cerebellum not installed...)."""


@runtime_checkable
class LocalPlanner(Protocol):
    def plan(self, observation: Observation, target_xy: tuple[float, float], bev_map: BEVMap | None) -> Command: ...


class FMMFollower:
    """Geodesic follower with discrete actions over the BEV map."""

    discrete = True

    def __init__(self, embodiment: Embodiment, config: PlannerConfig | None = None, fmm_cell: float = 0.05,
                 goal_radius: float = 0.5) -> None:
        self.body = embodiment
        self.cfg = config or PlannerConfig()
        self.fmm_cell = fmm_cell
        self.goal_radius = goal_radius  # m; set per target by the navigator
        self.inflation = inflation_radius(embodiment, self.cfg)
        self._blocked: list[tuple[Command, float, float, float]] = []  # recent blocked commands and poses
        self._heading_goal: tuple[float, tuple[float, float]] | None = None  # (yaw, target) of a turn in progress
        self.last_status = "ok"
        self.last_distance = math.inf  # geodesic m from the robot to the goal region
        self._cache_key: tuple | None = None
        self._cache: tuple | None = None
        self._route: np.ndarray | None = None  # the sub-goals' field for the cached target (``route``)
        self._src: np.ndarray | None = None  # the cached field's goal region

    def field(self, target_xy: tuple[float, float], bev: BEVMap, robot_xy: tuple[float, float]):
        """(grid, distance field from the goal region); cached per map version and target."""
        key = (bev.version, round(target_xy[0], 2), round(target_xy[1], 2), self.goal_radius)
        if key == self._cache_key and self._cache is not None:
            return self._cache
        for window in (self.cfg.window_margin, None):  # the local window first, the whole map if that fails
            grid = traversable_grid(bev, self.fmm_cell, self.inflation, self.cfg.unknown_traversable,
                                    keep_clear=robot_xy, include=[target_xy], window=window)
            tx, ty = grid.to_cell(*target_xy)
            cx, cy = grid.to_cell(*robot_xy)
            field = np.full(grid.free.shape, np.inf)
            for extra in (0.0, 0.3, 0.6):  # a goal deep inside an obstacle: widen the region
                src = disk_mask(grid.free.shape, tx, ty, (self.goal_radius + extra) / grid.res) & grid.free
                if src.any():
                    field = distance_field(grid, src)
                    if grid.inside(cx, cy) and math.isfinite(field[cy, cx]):
                        break
            if grid.inside(cx, cy) and math.isfinite(field[cy, cx]):
                break
        self._cache_key, self._cache = key, (grid, field)
        self._route = None
        self._src = src if grid.inside(cx, cy) and math.isfinite(field[cy, cx]) else None
        return grid, field

    def route(self, target_xy: tuple[float, float], bev: BEVMap, robot_xy: tuple[float, float]) -> np.ndarray:
        """The field the velocity planners' sub-goals walk down: travel cost from the same goal region over
        the same free cells, a metre within ``route_reach`` of the inflated obstacles costing up to
        ``1 + route_weight`` metres (``field`` itself when the weight is 0 or there is no path)."""
        grid, field = self.field(target_xy, bev, robot_xy)
        if self.cfg.route_weight <= 0.0 or self._src is None or grid.clearance is None:
            return field
        if self._route is None:
            self._route = route_field(grid, self._src, self.inflation, self.cfg.route_weight, self.cfg.route_reach)
        return self._route

    def plan(self, observation: Observation, target_xy: tuple[float, float], bev_map: BEVMap | None) -> Command:
        """One discrete action toward the goal region around ``target_xy``.

        Greedy over headings: for the current heading and each 30 deg turn of
        it, score the cell one forward step away by its goal distance minus a
        clearance bonus, among steps that stay on free cells and do not end
        where the body could not turn; turn toward the best heading, or step
        when it is the current one.
        """
        if bev_map is None:
            raise PlannerError("the FMM follower needs the BEV map")
        pose = observation.pose
        grid, field = self.field(target_xy, bev_map, (pose.x, pose.y))
        cx, cy = grid.to_cell(pose.x, pose.y)
        d_here = float(field[cy, cx]) if grid.inside(cx, cy) else math.inf
        self.last_distance = d_here
        if not math.isfinite(d_here):
            self.last_status = "unreachable"
            return self._unblocked(DiscreteAction.TURN_LEFT, pose, 1.0)
        if d_here <= 0.0:
            self.last_status = "at_goal"
            return self._face(pose, target_xy)
        self.last_status = "ok"
        step = self.cfg.forward_step
        turn = math.radians(30.0)
        here_clear = self._clear(grid, cx, cy)
        steps: list[tuple[int, float, float]] = []  # (k, goal distance, clearance) of each feasible step
        for k in range(-5, 7):  # headings yaw + k * 30 deg, k = 0 is straight ahead
            h = pose.yaw + k * turn
            lx, ly = pose.x + step * math.cos(h), pose.y + step * math.sin(h)
            nx, ny = grid.to_cell(lx, ly)
            if not grid.inside(nx, ny) or not math.isfinite(field[ny, nx]):
                continue
            if not grid.line_free(pose.x, pose.y, lx, ly):
                continue
            if k == 0 and self._was_blocked(DiscreteAction.MOVE_FORWARD, pose):
                continue
            steps.append((k, float(field[ny, nx]), self._clear(grid, nx, ny)))
        # Prefer landings where the body can still turn in place, unless that leaves only steps
        # away from the goal: the field already keeps the inflated body off obstacles, and
        # refusing its only way forward made the robot shuttle between two cells for good.
        roomy = [s for s in steps if not (s[2] < self.body.radius + 0.02 and s[2] < here_clear + 0.02)]
        if not any(f < d_here - 0.05 for _, f, _ in roomy):
            roomy = steps
        best_k, best_score = None, math.inf
        admissible: set[int] = set()
        for k, f, land_clear in roomy:
            score = (f - self.cfg.clearance_weight * min(land_clear, self.body.radius + 0.2)
                     + 0.02 * abs(k))  # a small price per turn keeps the current heading on ties
            admissible.add(k)
            if score < best_score:
                best_k, best_score = k, score
        if best_k is None:
            # nothing admissible one step away: turn and let the rule layer's recovery decide
            self.last_status = "unreachable"
            self._heading_goal = None
            return self._unblocked(DiscreteAction.TURN_LEFT, pose, 1.0)
        # a turn started toward a heading is finished and followed by a step, unless that
        # heading became impossible: the map changes with every view, and re-deciding each
        # step makes the robot sway left-right in front of equally good choices
        key = (round(target_xy[0], 1), round(target_xy[1], 1))
        if self._heading_goal is not None and self._heading_goal[1] == key:
            k_goal = int(round(wrap_angle(self._heading_goal[0] - pose.yaw) / turn))
            if k_goal in admissible:
                best_k = k_goal
        if best_k == 0:
            self._heading_goal = None
            return DiscreteAction.MOVE_FORWARD
        self._heading_goal = (wrap_angle(pose.yaw + best_k * turn), key)
        cmd = DiscreteAction.TURN_LEFT if best_k > 0 else DiscreteAction.TURN_RIGHT
        return self._unblocked(cmd, pose, float(best_k))

    def _clear(self, grid, ix: int, iy: int) -> float:
        return float(grid.clearance[iy, ix]) if grid.clearance is not None else math.inf

    def _unblocked(self, cmd: Command, pose, err: float) -> Command:
        """``cmd``, or another move if this one was blocked from this very pose."""
        if not self._was_blocked(cmd, pose):
            return cmd
        for alt in (DiscreteAction.TURN_RIGHT if cmd is DiscreteAction.TURN_LEFT else DiscreteAction.TURN_LEFT,
                    DiscreteAction.MOVE_FORWARD):
            if not self._was_blocked(alt, pose):
                return alt
        return cmd

    def notify(self, command: Command, result, pose) -> None:
        """Remember a blocked command so that the next plan from the same pose tries another."""
        if result.collided:
            self._blocked = (self._blocked + [(command, pose.x, pose.y, pose.yaw)])[-8:]
        elif command is DiscreteAction.MOVE_FORWARD and getattr(result, "moved", 0.0) > 0.05:
            self._blocked = []  # it moved on: old blocks are elsewhere

    def _was_blocked(self, cmd: Command, pose) -> bool:
        return any(c is cmd and math.hypot(x - pose.x, y - pose.y) < 0.02 and abs(wrap_angle(yaw - pose.yaw)) < 0.05
                   for c, x, y, yaw in self._blocked)

    def _face(self, pose, xy: tuple[float, float]) -> Command:
        err = wrap_angle(math.atan2(xy[1] - pose.y, xy[0] - pose.x) - pose.yaw)
        tol = math.radians(self.cfg.turn_tolerance_deg)
        if abs(err) <= tol or math.hypot(xy[0] - pose.x, xy[1] - pose.y) < 0.05:
            # at the goal and facing it: sway one turn either side, keeping it in view
            self._sway = not getattr(self, "_sway", False)
            return DiscreteAction.TURN_LEFT if self._sway else DiscreteAction.TURN_RIGHT
        return DiscreteAction.TURN_LEFT if err > 0 else DiscreteAction.TURN_RIGHT

    def subgoal(self, observation: Observation, target_xy: tuple[float, float], bev_map: BEVMap,
                distance: float, visible_min: float = 1.0) -> tuple[float, float]:
        """The farthest point, at most ``distance`` m down the FMM gradient from the robot toward the
        target, that the robot sees along the inflated free space, never nearer than ``visible_min`` m down
        it; short of the target it is moved out to ``distance`` m from the robot on the same bearing (the
        cerebellum bench's rule: ``EpisodeConfig.visible_min``, ``extend_carrot``)."""
        pose = observation.pose
        grid, geodesic = self.field(target_xy, bev_map, (pose.x, pose.y))
        cx, cy = grid.to_cell(pose.x, pose.y)
        if not grid.inside(cx, cy) or not math.isfinite(geodesic[cy, cx]):
            self.last_status = "unreachable"
            return target_xy
        self.last_distance = float(geodesic[cy, cx])
        self.last_status = "at_goal" if geodesic[cy, cx] <= 0 else "ok"
        field = self.route(target_xy, bev_map, (pose.x, pose.y))
        walked, run = [], 0.0  # (cell, metres down the gradient) of each step
        while run < distance:
            y0, y1 = max(0, cy - 1), min(field.shape[0], cy + 2)
            x0, x1 = max(0, cx - 1), min(field.shape[1], cx + 2)
            win = field[y0:y1, x0:x1]
            k = int(np.argmin(win))
            ny, nx = y0 + k // win.shape[1], x0 + k % win.shape[1]
            if field[ny, nx] >= field[cy, cx]:
                break
            run += grid.res * math.hypot(nx - cx, ny - cy)
            cx, cy = nx, ny
            walked.append(((cx, cy), run))
        if field[cy, cx] <= 0 and grid.line_free(pose.x, pose.y, *target_xy):
            return target_xy
        for (ix, iy), along in reversed(walked):  # the farthest walked point in sight
            wx, wy = grid.to_world(ix, iy)
            if along <= visible_min or grid.line_free(pose.x, pose.y, wx, wy):
                d = math.hypot(wx - pose.x, wy - pose.y)
                if 1e-6 < d < distance:
                    wx, wy = pose.x + (wx - pose.x) * distance / d, pose.y + (wy - pose.y) * distance / d
                return float(wx), float(wy)
        wx, wy = grid.to_world(cx, cy)  # no step down the gradient: the robot's own cell
        return float(wx), float(wy)


class SubgoalPlanner:
    """A velocity planner (DRL or DWA) fed sub-goals along the FMM path on the BEV map."""

    discrete = False

    def __init__(self, inner, embodiment: Embodiment, config: PlannerConfig | None = None,
                 subgoal_distance: float = 1.5) -> None:
        self.inner = inner
        self.fmm = FMMFollower(embodiment, config)
        self.subgoal_distance = subgoal_distance  # m; a few body lengths, as the cerebellum was trained
        self.last_status = "ok"

    @property
    def last_distance(self) -> float:
        return self.fmm.last_distance

    @property
    def goal_radius(self) -> float:
        return self.fmm.goal_radius

    @goal_radius.setter
    def goal_radius(self, r: float) -> None:
        self.fmm.goal_radius = r

    def spin_command(self, observation: Observation, w: float):
        """The inner planner's safe turn in place (None when the footprint would scrape), else ``(0, w)``."""
        inner = getattr(self.inner, "spin_command", None)
        return inner(observation, w) if inner is not None else VelocityCommand(0.0, w)

    def plan(self, observation: Observation, target_xy: tuple[float, float], bev_map: BEVMap | None) -> Command:
        sub = target_xy if bev_map is None else self.fmm.subgoal(observation, target_xy, bev_map, self.subgoal_distance)
        self.last_status = self.fmm.last_status if bev_map is not None else "ok"
        return self.inner.plan(observation, sub, bev_map)


PLANNERS = ("fmm", "drl", "dwa")


def make_planner(name: str, embodiment: Embodiment, config: PlannerConfig | None = None) -> LocalPlanner:
    """``fmm`` (discrete, the paper's protocol), ``drl`` (the cerebellum) or ``dwa``."""
    key = name.strip().lower()
    if key == "fmm":
        return FMMFollower(embodiment, config)
    if key in ("drl", "dwa"):
        try:
            from navcore.cerebellum import planner as cb  # lazy: torch loads only when asked for
        except ImportError as exc:
            raise PlannerError(f"planner {key!r} needs navcore.cerebellum.planner, which is not available ({exc})") from None
        cls = getattr(cb, "DRLPlanner" if key == "drl" else "DWAPlanner", None)
        if cls is None:
            raise PlannerError(f"navcore.cerebellum.planner has no {'DRLPlanner' if key == 'drl' else 'DWAPlanner'}")
        return SubgoalPlanner(cls(embodiment), embodiment, config)
    raise PlannerError(f"unknown planner {name!r}: use one of {', '.join(PLANNERS)}")
