"""The rule layer: explore / confirm / approach, two-stage verification, cooldown.

States: ``explore`` (no committed goal) -> ``approach`` (a node passed stage
2) -> ``done`` (stop called, or nothing left to explore). Rounds of VLM calls
(:mod:`navcore.cerebrum.rounds`) are gated by the paper's adaptive cooldown:
after a round whose target was absent (no candidate, or stage 1 said no) the
next round waits ``t_long`` steps; after an instance mismatch (stage 2 said
no) ``t_short`` steps; after a match none. While exploring, a frame that shows
nothing new (the detector has already looked at all but ``redundant_view`` of
its cells) waits on until the view changes or ``revisit_steps`` have passed
since the last round. A committed node seen only from far
or small is verified again (stage 2) once the robot is within
``reverify_distance``; a "no" then drops it. A node is rejected (skipped
from then on) when its stage-2 "no" answers from good views outnumber its
"yes" answers; a "no" that only ties an earlier "yes" leaves it a candidate,
and the next stage-2 answer on it decides (a simulated or real VLM errs both
ways, and one false "no" must not hide the target for the rest of the episode).

Recovery: a goal, waypoint or frontier the planner cannot reach, or toward
which the robot makes no progress for ``approach_stuck_steps``, is dropped and
blacklisted; so is an exploration target while the robot stays within
``still_radius`` of one spot for ``still_steps`` (swaying at a frontier it
cannot clear from there, or wedged against furniture). With no waypoint and
no frontier left the episode ends as ``exploration_exhausted``.

Every decision is emitted as a typed event payload into ``outbox`` (the
navigator publishes them), with the images it concerns for the console.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel

from navcore.cerebrum.config import CerebrumConfig
from navcore.cerebrum.rounds import Exclusion, RoundRequest, RoundResult, is_good_view
from navcore.cerebrum.scene_graph import SceneGraph
from navcore.cerebrum.semantic import SemanticMap, label_matches
from navcore.cerebrum.spatial import SpatialLayer, Waypoint
from navcore.cerebrum.targets import Target, TargetSelection
from navcore.events import (
    CooldownData,
    DetectionItem,
    DetectionsData,
    MissionStatusData,
    TargetData,
    VerificationData,
    VLMCallData,
    WaypointData,
)
from navcore.types import Observation, Relation, SemanticNode, TargetProfile, VLMCall

Mode = Literal["explore", "approach", "done"]


@dataclass
class Emission:
    """An event payload plus the images its ``*_ref`` fields should point to."""

    payload: BaseModel
    images: dict[str, np.ndarray] = field(default_factory=dict)


@dataclass
class NodeRecord:
    """Rule-layer bookkeeping of a node beyond its public state."""

    stage2_no: int = 0
    stage2_yes: int = 0
    poor_no: bool = False
    needs_reverify: bool = False
    reverify_tries: int = 0
    commit_view_distance: float = 0.0


def call_event(c: VLMCall) -> VLMCallData:
    return VLMCallData(
        backend=c.backend, model=c.model, prompt_id=c.prompt_id, prompt_version=c.prompt_version,
        latency_s=c.latency_s, simulated_latency=c.simulated_latency, tokens_in=c.tokens_in,
        tokens_out=c.tokens_out, raw_text=c.raw_text[:2000], error=c.error,
    )


class RuleLayer(TargetSelection):
    def __init__(
        self,
        config: CerebrumConfig,
        profile: TargetProfile,
        spatial: SpatialLayer,
        semantic: SemanticMap,
        graph: SceneGraph,
        goal_image: np.ndarray | None = None,
    ) -> None:
        self.cfg = config
        self.rc = config.rule
        self.profile = profile
        self.spatial = spatial
        self.semantic = semantic
        self.graph = graph
        self.goal_image = goal_image
        self.mode: Mode = "explore"
        self.end_reason = ""
        self.cooldown_until = 0
        self._spin_ended = False
        self.committed: SemanticNode | None = None
        self.records: dict[str, NodeRecord] = {}
        self.waypoint: Waypoint | None = None
        self.frontier_target: tuple[float, float] | None = None
        self._frontier_is_coverage = False  # the current frontier target is a coverage frontier
        self.outbox: list[Emission] = []
        self.target: Target | None = None
        self._last_frontier_step = -10**9
        self._no_target_count = 0
        self._progress_best = math.inf
        self._still_anchor: tuple[float, float] | None = None  # where the robot has stayed since _still_step
        self._still_step = 0
        self._at_goal_run = 0  # steps running the planner has said 'at_goal' while approaching a node
        self._last_round_step = -10**9
        self._view_deferred = False  # a 'view' cooldown event was emitted since the last round
        self._progress_step = 0
        self._last_relations_step = -10**9
        self._unreachable_count = 0
        self.vlm_failures = 0
        self.vlm_calls = 0
        self.vlm_latency_s = 0.0
        self.ever_candidate = False

    # ------------------------------------------------------------ rounds
    def spinning(self, step: int) -> bool:
        return (self.rc.initial_spin and step < self.rc.spin_steps and self.mode == "explore"
                and not self._spin_ended)

    def end_initial_spin(self, step: int, reason: str) -> None:
        """Stop the look-around early (e.g. the body cannot turn in place here)."""
        if self.spinning(step):
            self._spin_ended = True
            self._emit(TargetData(source="none", reason=f"look-around ended: {reason}"))

    def wants_round(self, step: int) -> bool:
        if self.mode == "done" or step < self.cooldown_until:
            return False
        if self.mode == "approach":
            rec = self.records.get(self.committed.node_id) if self.committed else None
            return bool(rec and rec.needs_reverify and self._dist_to_committed() <= self.rc.reverify_distance)
        if (self.rc.redundant_view > 0 and step - self._last_round_step < self.rc.revisit_steps
                and self.spatial.bev.frame_novelty(self.cfg.frontier.look_range) < self.rc.redundant_view):
            if not self._view_deferred:
                self._view_deferred = True
                until = self._last_round_step + self.rc.revisit_steps
                self._emit(CooldownData(kind="view", steps=until - step, until_step=until,
                                        reason="the view shows nothing the detector has not looked at: "
                                               "waiting for a new view"))
            return False
        return True

    def make_request(self, obs: Observation, step: int) -> RoundRequest:
        self._last_round_step, self._view_deferred = step, False
        reverify = self.committed if self.mode == "approach" else None
        exclusions = []
        for node in self.semantic.nodes.values():
            if not label_matches(node.label, self.profile.core):
                continue
            rec = self.records.get(node.node_id, NodeRecord())
            radius = self.rc.merge_radius + 0.5 * node.extent[0]
            if node.state in ("rejected", "blacklisted"):
                exclusions.append(Exclusion(node.position[0], node.position[1], radius))
            elif rec.poor_no:
                exclusions.append(Exclusion(node.position[0], node.position[1], radius, only_poor_views=True))
        want_rel = bool(self.profile.context) and step - self._last_relations_step >= self.rc.relations_every
        return RoundRequest(
            obs=obs, step=step, profile=self.profile, goal_image=self.goal_image,
            two_stage=self.rc.two_stage,
            want_waypoint=(self.cfg.waypoint.enabled and self.waypoint is None and not self.spinning(step)
                           and reverify is None),
            want_relations=want_rel and reverify is None, exclusions=exclusions, reverify=reverify,
            max_candidates=self.rc.max_candidates, min_box_area_px=self.rc.min_box_area_px,
            good_view_distance=self.rc.reverify_distance, good_view_area=self.rc.reverify_min_area,
            merge_radius=self.rc.merge_radius,
            looked=self.spatial.bev.frame_cells(self.cfg.frontier.look_range),
        )

    def _emit(self, payload: BaseModel, **images: np.ndarray) -> None:
        self.outbox.append(Emission(payload, images))

    def apply(self, res: RoundResult, step: int) -> None:
        """Fold a round's answers into nodes, verdicts, cooldown and the goal."""
        req = res.request
        obs = req.obs
        for c in res.calls:
            self.vlm_calls += 1
            self.vlm_latency_s += c.latency_s
            self._emit(call_event(c))
            if c.error:
                self.vlm_failures += 1
                if self.vlm_failures == 1:
                    self._emit(MissionStatusData(status="running", message=f"VLM call failed ({c.error}); continuing on geometric exploration"))
        if req.want_relations:
            self._last_relations_step = step
        if req.looked is not None and res.calls and not res.calls[0].error:
            self.spatial.bev.mark_looked(*req.looked)  # the detector has now looked at these cells
        # lift and merge every detection with the pose of its own frame
        det_nodes: dict[int, SemanticNode] = {}
        for i, lf in enumerate(res.lifted):
            if lf is not None:
                det_nodes[i] = self.semantic.add(lf, obs)
        intr = obs.camera.intrinsics
        if res.detections or not res.calls or not res.calls[0].error:
            self._emit(DetectionsData(
                width=intr.width, height=intr.height,
                detections=[DetectionItem(box=tuple(float(b) for b in d.box), label=d.label, score=float(d.score),
                                          node_id=det_nodes[i].node_id if i in det_nodes else None)
                            for i, d in enumerate(res.detections)],
            ), frame_ref=obs.rgb)
        if res.candidates:
            self.ever_candidate = True
        if res.relations:
            mapped = [Relation(det_nodes[int(r.subject[1:])].node_id, r.relation, det_nodes[int(r.object[1:])].node_id)
                      for r in res.relations
                      if r.subject.startswith("d") and r.object.startswith("d") and r.subject[1:].isdigit()
                      and r.object[1:].isdigit() and int(r.subject[1:]) in det_nodes and int(r.object[1:]) in det_nodes]
            self.graph.add_relations(mapped)
        self._apply_verdicts(res, det_nodes, step)
        if res.waypoint_asked:
            self._apply_waypoint(res, step)

    def _apply_verdicts(self, res: RoundResult, det_nodes: dict[int, SemanticNode], step: int) -> None:
        obs = res.request.obs
        for ans in res.answers:
            node = det_nodes.get(ans.det_index) if ans.det_index is not None else None
            c = ans.call
            self._emit(VerificationData(
                stage=ans.stage, node_id=node.node_id if node else None,
                label=node.label if node else self.profile.core, verdict=ans.verdict.answer,
                reason=ans.verdict.reason, answer_text=c.raw_text[:2000], latency_s=c.latency_s,
            ), frame_ref=obs.rgb, **({"crop_ref": ans.crop} if ans.crop is not None else {}))
            if ans.stage == 1:
                for i in res.candidates:
                    if i in det_nodes:
                        det_nodes[i].views[-1].stage1 = ans.verdict.answer
                        if ans.verdict.is_yes and det_nodes[i].state == "candidate":
                            det_nodes[i].state = "scene_verified"
            elif node is not None:
                node.views[-1].stage2 = ans.verdict.answer
                rec = self.records.setdefault(node.node_id, NodeRecord())
                lf = res.lifted[ans.det_index]  # type: ignore[index]
                good = lf is not None and is_good_view(lf, res.request)
                if ans.verdict.is_yes:
                    rec.stage2_yes += 1
                elif ans.verdict.is_no:
                    rec.stage2_no += 1
                    if not (good or rec.poor_no or res.request.reverify is not None):
                        rec.poor_no = True
                    elif rec.stage2_no > rec.stage2_yes:
                        node.state = "rejected"
                    else:  # a "no" against as many earlier yeses: disputed, the next stage-2 answer decides
                        node.state = "candidate"

        outcome = res.outcome
        committed_node = det_nodes.get(res.committed) if res.committed is not None else None
        if res.request.reverify is not None:
            node = res.request.reverify
            rec = self.records.setdefault(node.node_id, NodeRecord())
            if outcome == "reverify_unseen":
                rec.reverify_tries += 1
                if rec.reverify_tries >= self.rc.reverify_attempts:
                    rec.needs_reverify = False
                    self._set_target_reason(f"{node.node_id} not seen again from closer; keeping the first verification")
                self._set_cooldown("none", 0, step, "re-verification pending")
            elif outcome == "match":
                rec.needs_reverify = False
                self._set_cooldown("none", 0, step, f"{node.node_id} confirmed again from closer")
            elif outcome == "mismatch":
                if node.state == "rejected":
                    self._drop_goal(step, f"{node.node_id} failed re-verification from closer")
                else:
                    self._drop_goal(step, f"{node.node_id} disputed: stage 2 said no from closer after {rec.stage2_yes} yes; "
                                          "the next verification decides")
                self._set_cooldown("short", self.rc.t_short, step, "instance mismatch on re-verification")
            else:
                self._set_cooldown("long", self.rc.t_long, step, "VLM failed during re-verification")
            return

        if committed_node is not None and outcome in ("match", "single_stage"):
            # text goals with context: the scene graph can veto a stage-2 yes
            ctx, why = self.graph.context_check(committed_node, self.profile)
            if outcome == "match" and ctx == "contradicted":
                committed_node.state = "rejected"
                self._emit(VerificationData(stage=2, node_id=committed_node.node_id, label=committed_node.label,
                                            verdict="no", reason=f"scene graph contradicts the goal's context: {why}"))
                self._set_cooldown("short", self.rc.t_short, step, "context mismatch in the scene graph")
                return
            self._commit(committed_node, res, step, why if ctx == "supported" else "")
            self._set_cooldown("none", 0, step, "target matched")
        elif outcome == "mismatch":
            self._set_cooldown("short", self.rc.t_short, step, "instance mismatch: a candidate failed stage 2")
        elif outcome == "failed":
            self._set_cooldown("long", self.rc.t_long, step, "VLM call failed or unreadable")
        else:
            why = "stage 1: target not in view" if res.answers else "no candidate detected"
            self._set_cooldown("long", self.rc.t_long, step, f"target absent ({why})")

    def _set_cooldown(self, kind: Literal["long", "short", "none"], steps: int, step: int, reason: str) -> None:
        self.cooldown_until = step + 1 + steps
        self._emit(CooldownData(kind=kind, steps=steps, until_step=self.cooldown_until, reason=reason))

    def _commit(self, node: SemanticNode, res: RoundResult, step: int, context_note: str) -> None:
        lf = res.lifted[res.committed]  # type: ignore[index]
        node.state = "verified"
        rec = self.records.setdefault(node.node_id, NodeRecord())
        single = res.outcome == "single_stage"
        rec.needs_reverify = (not single) and lf is not None and not is_good_view(lf, res.request)
        rec.commit_view_distance = lf.distance if lf else 0.0
        self.committed = node
        self.mode = "approach"
        self.waypoint = None
        how = "detected (single-stage: no verification)" if single else "stage 2 said yes"
        note = f"; {context_note}" if context_note else ""
        later = "; will re-verify from closer" if rec.needs_reverify else ""
        self._progress_best, self._progress_step = math.inf, step
        self._unreachable_count = 0
        self._set_target(Target(node.position[0], node.position[1], "goal",
                                f"{node.label} {node.node_id} {how} at {rec.commit_view_distance:.1f} m{note}{later}",
                                node.node_id, radius=self.rc.stop_distance))

    def _drop_goal(self, step: int, reason: str, blacklist: bool = False) -> None:
        if self.committed is not None and blacklist:
            self.committed.state = "blacklisted"
        self.committed = None
        self.mode = "explore"
        self.frontier_target = None
        self._last_frontier_step = -10**9
        self._set_target(Target(0.0, 0.0, "none", reason))

    # ------------------------------------------------------------ waypoints
    def _apply_waypoint(self, res: RoundResult, step: int) -> None:
        obs = res.request.obs
        uv = res.waypoint_uv
        if uv is None:
            self._emit(WaypointData(accepted=False, reason="the VLM proposed no waypoint"), frame_ref=obs.rgb)
            return
        check = self.spatial.check_waypoint(uv, obs)
        if check.accepted and check.x is not None and check.y is not None:
            ix, iy = self.spatial.bev.world_to_cell(check.x, check.y)
            if self.spatial.bev.in_bounds(ix, iy) and self.spatial.bev.visited[iy, ix]:
                check.accepted, check.reason = False, "the point lies where the robot has already been"
        self._emit(WaypointData(x=check.x, y=check.y, u=float(uv[0]), v=float(uv[1]), accepted=check.accepted,
                                reason=check.reason), frame_ref=obs.rgb)
        if check.accepted and self.mode == "explore":
            self.waypoint = Waypoint(check.x, check.y, float(uv[0]), float(uv[1]), step)  # type: ignore[arg-type]
            self._progress_best, self._progress_step = math.inf, step
