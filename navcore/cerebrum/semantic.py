"""The semantic layer: goal -> target profile; detections -> 3-D semantic nodes.

A detection is lifted with the *robust* depth of its box (median of the central
half, or of its mask, via :func:`navcore.geometry.robust_box_depth`): a box
corner usually sees the wall behind the object. The lifted point is the
visible surface's centre, in the world frame, at the pose the image was taken.

Sightings of one object across views are merged when their labels agree and
their horizontal distance is under ``merge_radius`` (plus half the object's
width, so a sofa seen from both ends stays one node). Every view is kept with
its stage-1 / stage-2 answers; the node's state is the verification history
in one word (candidate, scene_verified, verified, rejected, blacklisted).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from navcore.cerebrum.config import RuleConfig
from navcore.geometry import pixel_to_world, robust_box_depth
from navcore.types import (
    Detection,
    Goal,
    NodeView,
    Observation,
    SemanticNode,
    TargetProfile,
    VLMCall,
)
from navcore.vlm.base import VLM


def normalize_label(label: str) -> str:
    """'TV_Monitor ' -> 'tv monitor'; 'chairs' -> 'chair' (a plural is not another class)."""
    s = " ".join(label.lower().replace("_", " ").replace("-", " ").split())
    if len(s) > 3 and s.endswith("s") and not s.endswith("ss"):
        s = s[:-1]
    return s


def label_matches(label: str, core: str) -> bool:
    """Whether a detection label names the target's core category."""
    a, b = normalize_label(label), normalize_label(core)
    if not a or not b:
        return False
    return a == b or a.split()[-1] == b.split()[-1] or a.replace(" ", "") == b.replace(" ", "")


def parse_goal(vlm: VLM, goal: Goal) -> tuple[TargetProfile, VLMCall]:
    """Validate the goal (raises GoalError) and ask the VLM for its profile."""
    goal.validate()
    return vlm.parse_goal(goal)


@dataclass
class LiftedDetection:
    """A detection placed in the world (m): visible-surface centre and size."""

    detection: Detection
    position: tuple[float, float, float]
    width: float
    height: float
    distance: float  # camera depth of the box, m
    area_frac: float  # box area / image area


def lift_detection(det: Detection, obs: Observation) -> LiftedDetection | None:
    """Back-project a detection with the pose of its own image; None without depth."""
    d = robust_box_depth(obs.depth, det.box, det.mask)
    if d is None or not math.isfinite(d) or d <= 0:
        return None
    x1, y1, x2, y2 = det.box
    u, v = (x1 + x2) / 2, (y1 + y2) / 2
    p = pixel_to_world(u, v, d, obs.camera, obs.pose)
    intr = obs.camera.intrinsics
    return LiftedDetection(
        det, (float(p[0]), float(p[1]), float(p[2])),
        width=(x2 - x1) * d / intr.fx, height=(y2 - y1) * d / intr.fy, distance=d,
        area_frac=det.area / float(intr.width * intr.height),
    )


class SemanticMap:
    """All semantic nodes of a mission, merged across views."""

    def __init__(self, config: RuleConfig) -> None:
        self.cfg = config
        self.nodes: dict[str, SemanticNode] = {}
        self._next = 0

    def find(self, label: str, position: tuple[float, float, float], width: float = 0.0) -> SemanticNode | None:
        """The node this sighting belongs to, or None."""
        best, best_d = None, math.inf
        lab = normalize_label(label)
        for node in self.nodes.values():
            if normalize_label(node.label) != lab and not label_matches(node.label, label):
                continue
            d = math.hypot(node.position[0] - position[0], node.position[1] - position[1])
            limit = self.cfg.merge_radius + 0.5 * max(width, node.extent[0])
            if d < limit and d < best_d:
                best, best_d = node, d
        return best

    def add(self, lifted: LiftedDetection, obs: Observation) -> SemanticNode:
        """Merge a sighting into its node (or start one) and record the view."""
        det = lifted.detection
        node = self.find(det.label, lifted.position, lifted.width)
        view = NodeView(obs.frame_id, det.box, det.score, det.label, obs.pose, lifted.distance)
        if node is None:
            node = SemanticNode(
                f"n{self._next}", normalize_label(det.label), lifted.position,
                (lifted.width, lifted.width, lifted.height), [view],
            )
            self._next += 1
            self.nodes[node.node_id] = node
            return node
        # closer views place an object better: weight by inverse depth
        w_new = 1.0 / max(lifted.distance, 0.3)
        w_old = sum(1.0 / max(v.distance, 0.3) for v in node.views)
        node.position = tuple(  # type: ignore[assignment]
            (w_old * a + w_new * b) / (w_old + w_new) for a, b in zip(node.position, lifted.position, strict=True)
        )
        node.extent = (max(node.extent[0], lifted.width), max(node.extent[1], lifted.width), max(node.extent[2], lifted.height))
        node.views.append(view)
        return node
