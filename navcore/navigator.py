"""The closed loop of DESIGN.md over any Robot and any LocalPlanner, emitting events.

    obs = robot.observe(); spatial.update(obs)
    apply finished VLM rounds (with the pose of their own frame)
    start a round when the cooldown allows            (inline, or in a worker)
    target = rule.choose_target()                      goal > waypoint > frontier
    stop if the rule says the goal is reached; else robot.act(planner.plan(...))

Benchmarks (``realtime=False``) run each round inline and count the VLM's
latency instead of waiting for it. Real-time mode (``realtime=True``) runs
rounds in one worker thread, waits out simulated latencies there, and never
blocks the control loop on the VLM; the rule layer is the same code.

The navigator knows no ground truth. Its outcome says whether it *called
stop* at a verified goal; success in the benchmark sense is decided by
:mod:`navcore.metrics` from the simulator's truth (see :mod:`navcore.simrun`).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np

from navcore.cerebrum.config import CerebrumConfig
from navcore.cerebrum.rounds import RoundResult, run_round
from navcore.cerebrum.rule import Emission, RuleLayer, call_event
from navcore.cerebrum.scene_graph import SceneGraph
from navcore.cerebrum.semantic import SemanticMap, parse_goal
from navcore.cerebrum.spatial import SpatialLayer
from navcore.events import (
    EventBus,
    MapUpdateData,
    MissionResultData,
    MissionStatusData,
    StepData,
    sha256_hex,
)
from navcore.types import (
    ActResult,
    DiscreteAction,
    Goal,
    Observation,
    Pose2D,
    Robot,
    SemanticNode,
    TargetProfile,
    VelocityCommand,
)
from navcore.vlm.base import VLM


class MissionControl:
    """Operator hooks checked once per step: cancel, pause / resume, stop now.

    ``pause`` blocks the loop (in both modes) until ``resume`` or ``cancel``;
    ``stop_now`` halts the body at once and ends the mission as canceled.
    """

    def __init__(self) -> None:
        self._cancel = threading.Event()
        self._stop_now = threading.Event()
        self._running = threading.Event()
        self._running.set()

    def cancel(self) -> None:
        self._cancel.set()
        self._running.set()

    def stop_now(self) -> None:
        self._stop_now.set()
        self.cancel()

    def pause(self) -> None:
        self._running.clear()

    def resume(self) -> None:
        self._running.set()

    @property
    def canceled(self) -> bool:
        return self._cancel.is_set()

    @property
    def stopped(self) -> bool:
        return self._stop_now.is_set()

    @property
    def paused(self) -> bool:
        return not self._running.is_set()

    def wait_while_paused(self, poll_s: float = 0.1) -> None:
        while not self._running.wait(poll_s):
            pass


@dataclass
class NavigatorOptions:
    max_steps: int = 500  # Habitat's ObjectNav limit, as in the paper
    realtime: bool = False
    step_period_s: float = 0.1  # real-time pacing of the loop (10 Hz)
    publish_maps: bool = True  # map.update PNGs (off in benchmarks: nobody draws them)
    publish_images: bool = True  # JPEG frames and crops with VLM events (off in benchmarks)


@dataclass
class NavOutcome:
    """What the navigator knows at the end of a mission (no ground truth)."""

    called_stop: bool
    end_reason: str  # "stopped_at_goal" | "exploration_exhausted" | "max_steps" | "canceled" | "goal_error"
    steps: int
    path_length: float
    collisions: int
    vlm_calls: int
    vlm_latency_s: float
    elapsed_s: float
    final_pose: Pose2D
    start_pose: Pose2D
    profile: TargetProfile | None
    nodes: list[SemanticNode] = field(default_factory=list)
    committed_node: SemanticNode | None = None
    ever_candidate: bool = False


Judge = Callable[[NavOutcome], MissionResultData]


class _Worker:
    """Runs one VLM round at a time off the control loop (real-time mode)."""

    def __init__(self, vlm: VLM) -> None:
        self.vlm = vlm
        self.pool = cf.ThreadPoolExecutor(max_workers=1, thread_name_prefix="vlm-round")
        self.future: cf.Future | None = None

    def busy(self) -> bool:
        return self.future is not None and not self.future.done()

    def submit(self, req) -> None:
        def job():
            res = run_round(self.vlm, req)
            lat = res.simulated_latency_s
            if lat > 0:  # a simulated model's thinking time: the loop keeps moving meanwhile
                time.sleep(lat)
            return res

        self.future = self.pool.submit(job)

    def take(self) -> RoundResult | None:
        if self.future is not None and self.future.done():
            f, self.future = self.future, None
            return f.result()
        return None

    def close(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)


class Navigator:
    def __init__(self, robot: Robot, vlm: VLM, planner, config: CerebrumConfig | None = None,
                 options: NavigatorOptions | None = None) -> None:
        self.robot = robot
        self.vlm = vlm
        self.planner = planner
        self.opt = options or NavigatorOptions()
        cfg = config or CerebrumConfig()
        if not getattr(planner, "discrete", True):
            cfg = continuous_config(cfg, robot.embodiment, self.opt.step_period_s)
        self.cfg = cfg
        self.spatial: SpatialLayer | None = None
        self.rule: RuleLayer | None = None
        self._bus: EventBus | None = None

    # ------------------------------------------------------------ events
    def _publish(self, payload, blobs=None) -> None:
        assert self._bus is not None
        self._bus.publish(payload, blobs)

    def _flush(self, rule: RuleLayer) -> None:
        for em in rule.outbox:
            self._publish_emission(em)
        rule.outbox.clear()

    def _publish_emission(self, em: Emission) -> None:
        blobs: dict[str, bytes] = {}
        if self.opt.publish_images and em.images:
            for name, img in em.images.items():
                if name in type(em.payload).model_fields:
                    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(img[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, 80])
                    if ok:
                        data = buf.tobytes()
                        ref = sha256_hex(data)
                        setattr(em.payload, name, ref)
                        blobs[ref] = data
        self._publish(em.payload, blobs)

    def _publish_map(self, spatial: SpatialLayer) -> None:
        png, meta = spatial.bev.to_png()
        ref = sha256_hex(png)
        self._publish(MapUpdateData(map_ref=ref, explored_m2=spatial.bev.explored_m2(), **meta), {ref: png})

    # ------------------------------------------------------------ the loop
    def run(self, goal: Goal, bus: EventBus, control: MissionControl | None = None,
            judge: Judge | None = None, profile: TargetProfile | None = None) -> tuple[NavOutcome, MissionResultData]:
        """Run one mission to its end. Raises GoalError before moving if the goal is unusable."""
        self._bus = bus
        control = control or MissionControl()
        t0 = time.monotonic()
        self._publish(MissionStatusData(status="running", message=f"goal {goal.describe()}"))
        if profile is None:
            profile, call = parse_goal(self.vlm, goal)  # GoalError propagates: nothing has moved
            self._publish(call_event(call))
        parse_calls = 1 if profile is not None else 0
        obs = self.robot.observe()
        start = obs.pose
        spatial = SpatialLayer(self.cfg, self.robot.embodiment, start)
        semantic = SemanticMap(self.cfg.rule)
        graph = SceneGraph(semantic.nodes)
        rule = RuleLayer(self.cfg, profile, spatial, semantic, graph,
                         goal_image=goal.image if goal.kind == "image" else None)
        self.spatial, self.rule = spatial, rule
        worker = _Worker(self.vlm) if self.opt.realtime else None
        path_length, collisions, steps = 0.0, 0, 0
        spin_dir, spin_blocked = 1.0, 0  # velocity-mode look-around: direction, blocked spins so far
        called_stop, end_reason = False, "max_steps"
        vlm_down_reported = False
        last_graph_size = (0, 0)
        try:
            for step in range(self.opt.max_steps):
                tick = time.monotonic()
                if control.paused:
                    self._publish(MissionStatusData(status="paused"))
                    control.wait_while_paused()
                    if not control.canceled:
                        self._publish(MissionStatusData(status="running", message="resumed"))
                if control.canceled or control.stopped:
                    end_reason = "canceled"
                    if control.stopped:
                        self._halt()
                    break
                if step > 0:
                    obs = self.robot.observe()
                spatial.update(obs)
                if step == 0 or (self.opt.publish_maps and step % self.cfg.publish_map_every == 0):
                    if self.opt.publish_maps or step == 0:
                        self._publish_map(spatial)

                # VLM rounds: apply what finished, start what the cooldown allows
                if worker is not None:
                    done = worker.take()
                    if done is not None:
                        rule.apply(done, step)
                if self.vlm.available:
                    if rule.wants_round(step) and (worker is None or not worker.busy()):
                        req = rule.make_request(obs, step)
                        if worker is None:
                            rule.apply(run_round(self.vlm, req), step)
                        else:
                            worker.submit(req)
                elif not vlm_down_reported:
                    vlm_down_reported = True
                    self._publish(MissionStatusData(status="running", message="VLM unavailable: exploring on geometry only"))
                graph_size = (len(semantic.nodes), len(graph.edges))
                if graph_size != last_graph_size or any(type(e.payload).__name__ == "VerificationData" for e in rule.outbox):
                    last_graph_size = graph_size
                    rule._emit(graph.to_event())

                target = rule.choose_target(step)
                planner_at_goal = getattr(self.planner, "last_status", "") == "at_goal"
                if rule.should_stop(obs.pose, planner_at_goal):
                    self._flush(rule)
                    self._act(DiscreteAction.STOP if getattr(self.planner, "discrete", True)
                              else VelocityCommand(0.0, 0.0, stop=True))
                    self._publish(StepData(step=step, x=obs.pose.x, y=obs.pose.y, yaw=obs.pose.yaw, command="stop",
                                           path_length=path_length))
                    called_stop, end_reason, steps = True, "stopped_at_goal", step + 1
                    break
                if rule.mode == "done":
                    self._flush(rule)
                    end_reason, steps = rule.end_reason or "exploration_exhausted", step
                    break

                if target.spin or target.source == "none":
                    # a long body turning in place can scrape a wall: a blocked spin turns the other way,
                    # and when both ways are blocked the initial look-around ends (the planner takes over).
                    # A velocity planner checks the turn against the scan first (spin_command), so that
                    # the robot turns away before it scrapes rather than after.
                    if getattr(self.planner, "discrete", True):
                        cmd = DiscreteAction.TURN_LEFT
                    else:
                        cmd = self._spin(obs, self.robot.embodiment.w_max * 0.5 * spin_dir)
                        if cmd is None:
                            spin_dir, spin_blocked = -spin_dir, spin_blocked + 1
                            cmd = self._spin(obs, self.robot.embodiment.w_max * 0.5 * spin_dir)
                            if cmd is None:
                                spin_blocked += 1
                                cmd = VelocityCommand(0.0, 0.0)
                    status, path_distance = "ok", None
                else:
                    if hasattr(self.planner, "goal_radius"):
                        self.planner.goal_radius = target.radius
                    cmd = self.planner.plan(obs, (target.x, target.y), spatial.bev)
                    status = getattr(self.planner, "last_status", "ok")
                    path_distance = getattr(self.planner, "last_distance", None)
                rule.report_progress(step, obs.pose, status, path_distance)
                self._flush(rule)
                res = self._act(cmd)
                if isinstance(cmd, VelocityCommand) and (target.spin or target.source == "none"):
                    if res.collided:
                        spin_dir, spin_blocked = -spin_dir, spin_blocked + 1
                    if spin_blocked >= 2:
                        rule.end_initial_spin(step, "turning in place is blocked both ways")
                        spin_blocked = 0
                if res.collided:
                    collisions += 1
                    self._bump(obs.pose, cmd)
                if hasattr(self.planner, "notify"):
                    self.planner.notify(cmd, res, obs.pose)
                path_length += res.moved
                steps = step + 1
                if isinstance(cmd, DiscreteAction):
                    self._publish(StepData(step=step, x=obs.pose.x, y=obs.pose.y, yaw=obs.pose.yaw, command=cmd.value,
                                           collided=res.collided, path_length=path_length))
                else:
                    self._publish(StepData(step=step, x=obs.pose.x, y=obs.pose.y, yaw=obs.pose.yaw, command="velocity",
                                           v=cmd.v, w=cmd.w, collided=res.collided, path_length=path_length))
                if self.opt.realtime:
                    rest = self.opt.step_period_s - (time.monotonic() - tick)
                    if rest > 0:
                        time.sleep(rest)
        finally:
            if worker is not None:
                worker.close()
        self._flush(rule)
        if self.opt.publish_maps:
            self._publish_map(spatial)
        final = self.robot.observe().pose if end_reason != "canceled" else obs.pose
        outcome = NavOutcome(
            called_stop=called_stop, end_reason=end_reason, steps=steps, path_length=path_length,
            collisions=collisions, vlm_calls=rule.vlm_calls + parse_calls, vlm_latency_s=rule.vlm_latency_s,
            elapsed_s=time.monotonic() - t0, final_pose=final, start_pose=start, profile=profile,
            nodes=list(semantic.nodes.values()), committed_node=rule.committed, ever_candidate=rule.ever_candidate,
        )
        result = judge(outcome) if judge is not None else self_assessed(outcome)
        self._publish(result)
        status = "canceled" if end_reason == "canceled" else ("succeeded" if result.success else "failed")
        self._publish(MissionStatusData(status=status, message=result.failure_cause or end_reason))
        return outcome, result

    def _spin(self, obs: Observation, w: float) -> VelocityCommand | None:
        """The look-around's turn at ``w`` from a velocity planner, None if it would scrape."""
        check = getattr(self.planner, "spin_command", None)
        return check(obs, w) if check is not None else VelocityCommand(0.0, w)

    def _act(self, cmd) -> ActResult:
        res = self.robot.act(cmd)
        return res if isinstance(res, ActResult) else ActResult()

    def _halt(self) -> None:
        try:
            if getattr(self.planner, "discrete", True):
                return  # a discrete robot is at rest between actions
            self.robot.act(VelocityCommand(0.0, 0.0, stop=False))
        except Exception:  # halting must never raise out of a cancel
            pass

    def _bump(self, pose: Pose2D, cmd) -> None:
        """A blocked move: mark what the depth missed just ahead of the body."""
        if self.spatial is None:
            return
        if isinstance(cmd, DiscreteAction) and cmd is not DiscreteAction.MOVE_FORWARD:
            return
        if isinstance(cmd, VelocityCommand) and cmd.v <= 0.0:
            return  # a turn in place scraped: nothing new lies ahead
        ahead = self.robot.embodiment.l_front + 0.05
        self.spatial.bev.mark_obstacle(pose.x + ahead * math.cos(pose.yaw), pose.y + ahead * math.sin(pose.yaw))


def continuous_config(cfg: CerebrumConfig, body, dt: float) -> CerebrumConfig:
    """Step counts of the discrete protocol re-expressed for velocity control at ``dt``.

    The rule layer counts steps; a discrete step moves 0.25 m or turns 30 deg, a
    control step of a velocity planner moves v_max * dt. Counts that stand for
    distance (cooldowns, patience, waypoint age) scale by 0.25 / (v_max * dt);
    the initial look-around becomes a full turn at half the body's w_max.
    """
    from dataclasses import replace

    k = max(1, round(0.25 / max(body.v_max * dt, 1e-3)))
    spin = int(math.ceil(2 * math.pi / (0.5 * body.w_max * dt)))
    rule = replace(cfg.rule, t_long=cfg.rule.t_long * k, t_short=cfg.rule.t_short * k,
                   approach_stuck_steps=cfg.rule.approach_stuck_steps * k, still_steps=cfg.rule.still_steps * k,
                   closest_patience=cfg.rule.closest_patience * k,
                   revisit_steps=cfg.rule.revisit_steps * k,
                   spin_steps=spin,
                   relations_every=cfg.rule.relations_every * k)
    frontier = replace(cfg.frontier, recompute_every=cfg.frontier.recompute_every * k,
                       exhausted_after=spin, unreachable_after=cfg.frontier.unreachable_after * k)
    waypoint = replace(cfg.waypoint, max_age_steps=cfg.waypoint.max_age_steps * k)
    return replace(cfg, rule=rule, frontier=frontier, waypoint=waypoint, publish_map_every=cfg.publish_map_every * k)


def self_assessed(outcome: NavOutcome) -> MissionResultData:
    """The result a robot without ground truth can report: did it stop at a verified goal."""
    cause = "" if outcome.called_stop else outcome.end_reason
    if outcome.end_reason == "max_steps":
        cause = "timeout"
    return MissionResultData(
        success=outcome.called_stop, spl=0.0, path_length=outcome.path_length, collisions=outcome.collisions,
        steps=outcome.steps, vlm_calls=outcome.vlm_calls, vlm_latency_s=outcome.vlm_latency_s,
        elapsed_s=outcome.elapsed_s, failure_cause=cause,
    )
