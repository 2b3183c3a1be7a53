"""Target choice and recovery for the rule layer (a mixin of :class:`RuleLayer`).

The hybrid exploration rule: committed goal > fresh VLM waypoint > best
frontier > exhausted; and the give-up rules: a target that the planner cannot
reach, or toward which the path does not shorten, is dropped (a goal is also
blacklisted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from navcore.events import FrontierItem, FrontiersData, TargetData, WaypointData
from navcore.types import Pose2D

TargetSource = Literal["goal", "waypoint", "frontier", "none"]


@dataclass
class Target:
    x: float
    y: float
    source: TargetSource
    reason: str
    node_id: str | None = None
    radius: float = 0.5  # m; the planner's goal region around (x, y)
    spin: bool = False  # look around in place instead of moving


class TargetSelection:
    """Needs the attributes RuleLayer sets up (cfg, rc, spatial, target, ...)."""

    # ------------------------------------------------------------ targets
    def _dist_to_committed(self) -> float:
        if self.committed is None or self.spatial.pose is None:
            return math.inf
        p = self.spatial.pose
        return math.hypot(self.committed.position[0] - p.x, self.committed.position[1] - p.y)

    def _set_target(self, t: Target) -> None:
        prev = self.target
        self.target = t
        if prev is None or prev.source != t.source or prev.node_id != t.node_id or math.hypot(prev.x - t.x, prev.y - t.y) > 0.3:
            self._emit(TargetData(x=None if t.source == "none" else t.x, y=None if t.source == "none" else t.y,
                                  source=t.source, reason=t.reason, node_id=t.node_id))

    def _set_target_reason(self, reason: str) -> None:
        if self.target is not None:
            t = self.target
            self._emit(TargetData(x=t.x, y=t.y, source=t.source, reason=reason, node_id=t.node_id))

    def should_stop(self, pose: Pose2D, planner_at_goal: bool = False) -> bool:
        """In approach: close enough to the committed node (and confirmed if it had to be)."""
        if self.mode != "approach" or self.committed is None:
            self._at_goal_run = 0  # a run counts for one approach only
            return False
        rec = self.records.get(self.committed.node_id)
        self._at_goal_run = self._at_goal_run + 1 if planner_at_goal else 0
        if rec is not None and rec.needs_reverify:
            return False
        d = math.hypot(self.committed.position[0] - pose.x, self.committed.position[1] - pose.y)
        if d <= self.rc.stop_distance or (planner_at_goal and d <= 0.95 * self.rc.success_distance):
            return True
        # The planner widens the goal region around a node it cannot get within stop_distance of (the node
        # stands on or behind furniture the inflated map blocks) and then reports "at_goal" where it is: as close
        # as the map allows. Waiting there helps nothing (traced: a robot sat 1.1 m from a TV's estimated surface
        # point, 0.75 m from its true surface, for 425 steps until the step limit). Once the planner has said so
        # for closest_patience steps running (time to face the node and map its surroundings), stop.
        if self._at_goal_run >= self.rc.closest_patience:
            self._set_target_reason(f"stopping {d:.2f} m from {self.committed.node_id}'s estimated surface point: "
                                    f"as close as the map allows")
            return True
        return False

    def choose_target(self, step: int) -> Target:
        """The hybrid rule: committed goal > fresh waypoint > best frontier > exhausted."""
        pose = self.spatial.pose
        assert pose is not None
        if self.mode == "approach" and self.committed is not None:
            n = self.committed
            # the node's position sharpens as views accumulate: keep the target on it
            t = Target(n.position[0], n.position[1], "goal", self.target.reason if self.target else "", n.node_id,
                       radius=self.rc.stop_distance)
            self.target = t
            return t
        if self.spinning(step):
            t = Target(pose.x, pose.y, "none", "looking around before moving", spin=True)
            self._set_target(t)
            return t
        if self.waypoint is not None:
            w = self.waypoint
            if math.hypot(w.x - pose.x, w.y - pose.y) <= self.cfg.waypoint.reached_radius:
                self._emit(WaypointData(x=w.x, y=w.y, accepted=True, reason="waypoint reached"))
                self.waypoint = None
            elif step - w.created_step > self.cfg.waypoint.max_age_steps:
                self._emit(WaypointData(x=w.x, y=w.y, accepted=False, reason="waypoint expired"))
                self.waypoint = None
            else:
                t = Target(w.x, w.y, "waypoint", "VLM waypoint toward the goal", radius=self.cfg.waypoint.reached_radius)
                self._set_target(t)
                return t
        return self._frontier_target(step, pose)

    def _frontier_target(self, step: int, pose: Pose2D) -> Target:
        fc = self.cfg.frontier
        reached = self.frontier_target is not None and math.hypot(
            self.frontier_target[0] - pose.x, self.frontier_target[1] - pose.y) <= fc.reached_radius
        if reached or self.frontier_target is None or step - self._last_frontier_step >= fc.recompute_every:
            frontiers = self.spatial.compute_frontiers()
            self._last_frontier_step = step
            chosen = None
            if frontiers:
                chosen = 0
                if self.frontier_target is not None and not reached:
                    # hysteresis: keep the current frontier unless a clearly better one appeared
                    for k, f in enumerate(frontiers):
                        if math.hypot(f.x - self.frontier_target[0], f.y - self.frontier_target[1]) < 0.5:
                            if f.utility >= 0.8 * frontiers[0].utility:
                                chosen = k
                            break
                f = frontiers[chosen]
                if self.frontier_target is None or math.hypot(f.x - self.frontier_target[0], f.y - self.frontier_target[1]) > 0.01:
                    self._progress_best, self._progress_step = math.inf, step
                self.frontier_target = (f.x, f.y)
                self._frontier_is_coverage = f.coverage
            else:
                self.frontier_target = None
            self._emit(FrontiersData(
                frontiers=[FrontierItem(x=f.x, y=f.y, utility=f.utility, size=f.size, distance=f.distance,
                                        coverage=f.coverage)
                           for f in frontiers[:50]], chosen=chosen))
        if self.frontier_target is None:
            self._no_target_count += 1
            if self._no_target_count >= self.cfg.frontier.exhausted_after:
                self.mode = "done"
                self.end_reason = "exploration_exhausted"
                self._set_target(Target(pose.x, pose.y, "none", "no frontier and no waypoint left: exploration exhausted"))
            else:
                self._last_frontier_step = -10**9  # look again next step before giving up
                self._set_target(Target(pose.x, pose.y, "none", "no frontier right now; looking around", spin=True))
            return self.target  # type: ignore[return-value]
        self._no_target_count = 0
        fx, fy = self.frontier_target
        if self._frontier_is_coverage:
            why = "coverage frontier: no unknown space left, but floor here was mapped and never looked at by the detector"
        else:
            why = "best frontier by J = I / (D + eps) * M_vis" if self.cfg.frontier_utility else "nearest frontier"
        t = Target(fx, fy, "frontier", why, radius=fc.reached_radius)
        self._set_target(t)
        return t

    # ------------------------------------------------------------ progress and recovery
    def report_progress(self, step: int, pose: Pose2D, planner_status: str, path_distance: float | None = None) -> None:
        """Drop a target the planner cannot reach or the robot does not get closer to.

        Progress is measured along the planner's path when it reports one (a detour
        around furniture is progress), else in a straight line; a path that grew
        by more than 0.5 m (the map revealed a wall) restarts the count.
        """
        t = self.target
        if t is None or t.source == "none" or t.spin or self.mode == "done":
            self._still_anchor = None  # looking around in place is not being stuck
            return
        if t.source not in ("frontier", "waypoint"):
            self._still_anchor = None  # waiting at a goal (re-verification) is not being stuck either
        elif self._stayed_put(step, pose):
            self._give_up_target(t, step, f"the robot stayed within {self.rc.still_radius:.1f} m of one spot "
                                          f"for {self.rc.still_steps} steps")
            return
        d = math.hypot(t.x - pose.x, t.y - pose.y)
        if path_distance is not None and math.isfinite(path_distance):
            if path_distance > self._progress_best + 0.5 and math.isfinite(self._progress_best):
                self._progress_best, self._progress_step = path_distance, step
            d = path_distance
        if planner_status == "at_goal":  # arrived: looking around there is not being stuck
            self._progress_best, self._progress_step = min(d, self._progress_best), step
        if d < self._progress_best - 0.1:
            self._progress_best, self._progress_step = d, step
        self._unreachable_count = self._unreachable_count + 1 if planner_status == "unreachable" else 0
        stuck = step - self._progress_step >= self.rc.approach_stuck_steps
        if not (stuck or self._unreachable_count >= self.cfg.frontier.unreachable_after):
            return
        why = "unreachable in the map" if not stuck else f"no progress for {self.rc.approach_stuck_steps} steps"
        self._give_up_target(t, step, why)

    def _stayed_put(self, step: int, pose: Pose2D) -> bool:
        """True once the robot has been within ``still_radius`` of one spot for ``still_steps`` steps."""
        a = self._still_anchor
        if a is None or math.hypot(pose.x - a[0], pose.y - a[1]) > self.rc.still_radius:
            self._still_anchor, self._still_step = (pose.x, pose.y), step
            return False
        if step - self._still_step >= self.rc.still_steps:
            self._still_anchor, self._still_step = (pose.x, pose.y), step
            return True
        return False

    def _give_up_target(self, t: Target, step: int, why: str) -> None:
        self._progress_best, self._progress_step = math.inf, step
        self._unreachable_count = 0
        if t.source == "goal" and self.committed is not None:
            nid = self.committed.node_id
            self._drop_goal(step, f"goal {nid} dropped and blacklisted: {why}", blacklist=True)
        elif t.source == "waypoint":
            self.waypoint = None
            self._emit(WaypointData(x=t.x, y=t.y, accepted=False, reason=f"waypoint dropped: {why}"))
        elif t.source == "frontier":
            self.spatial.blacklist_frontier(t.x, t.y)
            self.frontier_target = None
            self._last_frontier_step = -10**9
            self._set_target(Target(t.x, t.y, "none", f"frontier dropped and blacklisted: {why}"))
