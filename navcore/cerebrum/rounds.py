"""One perception round: the VLM calls the rule layer asks for on one frame.

A round is a pure function of a frozen request (the observation, the profile
and a snapshot of what to skip): it calls the VLM and lifts boxes with the
pose *of its own frame*, and changes no state. The rule layer applies the
result afterwards (:meth:`navcore.cerebrum.rule.RuleLayer.apply`). In
benchmarks the navigator runs a round inline; in real-time mode it runs in a
worker thread while the robot keeps moving, and the answer is applied with the
pose at which its image was taken. Same code, both modes.

Round logic (the paper's two-stage verification):
1. ``detect`` on the whole image;
2. candidates = detections of the target's core label, big enough, lifted to
   3-D, not at a rejected/blacklisted node;
3. single-stage ablation: commit the largest candidate;
4. otherwise stage 1 ``verify_scene`` on the whole view; on yes, stage 2
   ``verify_instance`` on each candidate crop (with the goal image for image
   goals) until one says yes;
5. when no candidate passes: ``propose_waypoint`` if asked for;
6. ``relations`` among the visible nodes if asked for (text goals with context).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from navcore.cerebrum.semantic import LiftedDetection, label_matches, lift_detection
from navcore.geometry import crop_box
from navcore.types import (
    Detection,
    Observation,
    Relation,
    SemanticNode,
    TargetProfile,
    Verdict,
    VLMCall,
)
from navcore.vlm.base import VLM

Outcome = Literal["match", "mismatch", "absent", "failed", "reverify_unseen", "single_stage"]


@dataclass(frozen=True)
class Exclusion:
    """A place where candidates are skipped: a rejected or blacklisted node."""

    x: float
    y: float
    radius: float
    only_poor_views: bool = False  # a rejection from far away: skip only equally poor views


@dataclass
class RoundRequest:
    obs: Observation
    step: int
    profile: TargetProfile
    goal_image: np.ndarray | None = None
    two_stage: bool = True
    want_waypoint: bool = False
    want_relations: bool = False
    exclusions: list[Exclusion] = field(default_factory=list)
    reverify: SemanticNode | None = None  # a committed node to confirm from closer
    max_candidates: int = 3
    min_box_area_px: float = 60.0
    good_view_distance: float = 2.5
    good_view_area: float = 0.004
    merge_radius: float = 0.6
    # world (x, y) of the map cells this frame covered within look range: marked "looked" once detect answered
    looked: tuple[np.ndarray, np.ndarray] | None = None


@dataclass
class StageAnswer:
    stage: Literal[1, 2]
    verdict: Verdict
    call: VLMCall
    det_index: int | None = None
    crop: np.ndarray | None = None


@dataclass
class RoundResult:
    request: RoundRequest
    detections: list[Detection] = field(default_factory=list)
    lifted: list[LiftedDetection | None] = field(default_factory=list)
    candidates: list[int] = field(default_factory=list)
    answers: list[StageAnswer] = field(default_factory=list)
    committed: int | None = None  # detection index
    outcome: Outcome = "absent"
    waypoint_uv: tuple[float, float] | None = None
    waypoint_asked: bool = False
    relations: list[Relation] = field(default_factory=list)  # subjects/objects "d<i>"
    calls: list[VLMCall] = field(default_factory=list)

    @property
    def simulated_latency_s(self) -> float:
        return sum(c.latency_s for c in self.calls if c.simulated_latency)


def is_good_view(lifted: LiftedDetection, req: RoundRequest) -> bool:
    """Close enough and big enough that a verdict on it is trustworthy."""
    return lifted.distance <= req.good_view_distance and lifted.area_frac >= req.good_view_area


def _excluded(lifted: LiftedDetection, req: RoundRequest) -> bool:
    good = is_good_view(lifted, req)
    for ex in req.exclusions:
        if math.hypot(lifted.position[0] - ex.x, lifted.position[1] - ex.y) < ex.radius:
            if not ex.only_poor_views or not good:
                return True
    return False


def _near_node(lifted: LiftedDetection, node: SemanticNode, merge_radius: float) -> bool:
    d = math.hypot(lifted.position[0] - node.position[0], lifted.position[1] - node.position[1])
    return d < merge_radius + 0.5 * max(node.extent[0], lifted.width)


def run_round(vlm: VLM, req: RoundRequest) -> RoundResult:
    """Make the VLM calls of one round on ``req.obs``; no state is changed."""
    res = RoundResult(req)
    rgb = req.obs.rgb
    dets, call = vlm.detect(rgb, req.profile)
    res.calls.append(call)
    if call.error:
        res.outcome = "failed"
        return res
    res.detections = list(dets)
    res.lifted = [lift_detection(d, req.obs) for d in res.detections]
    matching = [
        i for i, (d, lf) in enumerate(zip(res.detections, res.lifted, strict=True))
        if lf is not None and d.area >= req.min_box_area_px and label_matches(d.label, req.profile.core)
    ]

    if req.reverify is not None:
        near = [i for i in matching if _near_node(res.lifted[i], req.reverify, req.merge_radius)]  # type: ignore[arg-type]
        if not near:
            res.outcome = "reverify_unseen"
            return res
        i = max(near, key=lambda k: res.detections[k].area)
        res.candidates = [i]
        _stage2(vlm, req, res, [i])
        return res

    res.candidates = [i for i in matching if not _excluded(res.lifted[i], req)]  # type: ignore[arg-type]
    res.candidates.sort(key=lambda k: -res.detections[k].area)
    res.candidates = res.candidates[: req.max_candidates]

    if res.candidates and not req.two_stage:
        res.committed = res.candidates[0]
        res.outcome = "single_stage"
    elif res.candidates:
        verdict, c1 = vlm.verify_scene(rgb, req.profile)
        res.calls.append(c1)
        res.answers.append(StageAnswer(1, verdict, c1))
        if verdict.is_yes:
            _stage2(vlm, req, res, res.candidates)
        else:
            res.outcome = "failed" if verdict.answer == "unknown" else "absent"
    else:
        res.outcome = "absent"

    if res.committed is None and req.want_waypoint:
        uv, cw = vlm.propose_waypoint(rgb, req.profile)
        res.calls.append(cw)
        res.waypoint_asked = True
        res.waypoint_uv = uv

    if req.want_relations:
        visible = [(i, lf) for i, lf in enumerate(res.lifted) if lf is not None]
        if len(visible) >= 2:
            temp = [
                (SemanticNode(f"d{i}", res.detections[i].label, lf.position, (lf.width, lf.width, lf.height)),
                 res.detections[i].box)
                for i, lf in visible
            ]
            rels, cr = vlm.relations(rgb, temp)
            res.calls.append(cr)
            res.relations = list(rels)
    return res


def _stage2(vlm: VLM, req: RoundRequest, res: RoundResult, indices: list[int]) -> None:
    any_unknown = False
    for i in indices:
        # crop_box returns a view of the frame: keep it one (do not copy)
        crop = crop_box(req.obs.rgb, res.detections[i].box)
        verdict, c2 = vlm.verify_instance(crop, req.profile, req.goal_image)
        res.calls.append(c2)
        res.answers.append(StageAnswer(2, verdict, c2, i, crop))
        if verdict.is_yes:
            res.committed = i
            res.outcome = "match"
            return
        any_unknown |= verdict.answer == "unknown"
    res.outcome = "failed" if any_unknown and not any(a.verdict.is_no for a in res.answers if a.stage == 2) else "mismatch"
