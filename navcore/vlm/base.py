"""The VLM protocol: six typed calls, each returning (result, VLMCall).

Every backend (simulated, Ollama, OpenAI-compatible) implements this. The
cerebrum only sees this protocol and must not be able to tell backends apart.
A call never raises for a server or model fault: it returns a safe result (no
detections, verdict ``unknown``, no waypoint) and a ``VLMCall`` whose
``error`` says why. ``parse_goal`` is the one exception for *user* mistakes:
an empty or absurd goal raises :class:`navcore.types.GoalError`.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from navcore.types import (
    Detection,
    Goal,
    Relation,
    SemanticNode,
    TargetProfile,
    Verdict,
    VLMCall,
)


@runtime_checkable
class VLM(Protocol):
    name: str  # backend name for logs: "sim", "ollama", "openai"

    @property
    def available(self) -> bool:
        """False while a circuit breaker holds the backend open."""
        ...

    def parse_goal(self, goal: Goal) -> tuple[TargetProfile, VLMCall]: ...

    def detect(self, image: np.ndarray, profile: TargetProfile) -> tuple[list[Detection], VLMCall]: ...

    def verify_scene(self, image: np.ndarray, profile: TargetProfile) -> tuple[Verdict, VLMCall]:
        """Stage 1: is the target anywhere in this view?"""
        ...

    def verify_instance(
        self, crop: np.ndarray, profile: TargetProfile, goal_image: np.ndarray | None = None
    ) -> tuple[Verdict, VLMCall]:
        """Stage 2: does this cropped candidate match the profile (and the reference image)?"""
        ...

    def propose_waypoint(
        self, image: np.ndarray, profile: TargetProfile
    ) -> tuple[tuple[float, float] | None, VLMCall]:
        """A safe, reachable floor pixel (u, v) that likely leads toward the goal, or None."""
        ...

    def relations(
        self, image: np.ndarray, nodes: list[tuple[SemanticNode, tuple[float, float, float, float]]]
    ) -> tuple[list[Relation], VLMCall]:
        """Relations among visible nodes, given as (node, pixel box in this image)."""
        ...
