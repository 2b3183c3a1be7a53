"""Episode measures, habitat-lab style: each a small object with reset / update.

Definitions (the paper's and Habitat's; the floor plane is z = 0, distances
are horizontal):

- **Success** S: the agent called ``stop`` and, at that moment, its drive
  centre was within ``success_distance`` (1 m) of the surface of a target
  instance, i.e. of the target's footprint rectangle on the floor plane.
- **SPL** = S * l / max(p, l): l the geodesic shortest-path length from the
  start to the success region (navigable points within 1 m of a target), p
  the path length actually travelled. Averaged over episodes it is the
  paper's SPL.
- **PathLength** p: the sum of distances actually moved (blocked moves add
  what they moved).
- **Collisions**: blocked moves. **Steps**: actions taken, ``stop`` included.
- **VLMCost**: number of VLM calls (goal parsing included) and their summed
  latency (real or simulated, as the backend reports it).
- **FailureCause**: one word for a failed episode, from this set
  (:data:`FAILURE_CAUSES`):
  ``stopped_wrong_object`` -- stopped at a committed node that is not a
  target (the node's estimate lies nearer another object or none);
  ``stopped_too_far`` -- stopped at a node that *is* a target but more than
  1 m from its surface; ``exploration_exhausted`` -- no frontier and no
  waypoint left, never stopped; for the step limit: ``detected_not_verified``
  -- a target was among the candidate nodes but never committed,
  ``never_detected`` -- no candidate node ever lay at a target, ``timeout``
  -- a target was committed but not reached in time; ``canceled`` -- the
  operator ended it.

A candidate node "lies at" an instance when its position is within
``node_match_distance`` (0.6 m) of that instance's footprint.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

FAILURE_CAUSES = (
    "stopped_wrong_object",
    "stopped_too_far",
    "never_detected",
    "detected_not_verified",
    "exploration_exhausted",
    "timeout",
    "canceled",
)

SUCCESS_DISTANCE = 1.0  # m; the paper's d
NODE_MATCH_DISTANCE = 0.6  # m; a node estimate this close to an instance is a sighting of it


def point_rect_distance(px: float, py: float, corners: Sequence[tuple[float, float]]) -> float:
    """Distance (m) from a point to a convex polygon (0 inside), e.g. a footprint rectangle."""
    n = len(corners)
    inside = True
    best = math.inf
    for i in range(n):
        ax, ay = corners[i]
        bx, by = corners[(i + 1) % n]
        ex, ey = bx - ax, by - ay
        cross = ex * (py - ay) - ey * (px - ax)
        if cross < 0:
            inside = False
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((px - ax) * ex + (py - ay) * ey) / L2))
        best = min(best, math.hypot(px - (ax + t * ex), py - (ay + t * ey)))
    # corners may come clockwise: then every cross product is <= 0
    if not inside:
        inside = all(
            (corners[(i + 1) % n][0] - corners[i][0]) * (py - corners[i][1])
            - (corners[(i + 1) % n][1] - corners[i][1]) * (px - corners[i][0]) <= 0 for i in range(n)
        )
    return 0.0 if inside else best


@dataclass
class TargetShape:
    """A target (or any) instance as the metrics see it: id, category and floor footprint."""

    instance_id: int
    category: str
    corners: list[tuple[float, float]]

    def distance(self, x: float, y: float) -> float:
        return point_rect_distance(x, y, self.corners)


class Success:
    """S = 1 iff stop was called within ``success_distance`` of a target's surface."""

    def __init__(self, targets: list[TargetShape], success_distance: float = SUCCESS_DISTANCE) -> None:
        self.targets = targets
        self.d = success_distance
        self.reset()

    def reset(self) -> None:
        self.value = 0.0
        self.distance_to_goal = math.inf

    def update(self, x: float, y: float, called_stop: bool) -> None:
        self.distance_to_goal = min((t.distance(x, y) for t in self.targets), default=math.inf)
        self.value = 1.0 if called_stop and self.distance_to_goal <= self.d else 0.0


class PathLength:
    """p: the summed length of the moves actually made (m)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.value = 0.0

    def update(self, moved: float) -> None:
        self.value += max(0.0, moved)


class SPL:
    """SPL = S * l / max(p, l); l = geodesic shortest path to the success region."""

    def __init__(self, geodesic_distance: float) -> None:
        self.l = geodesic_distance
        self.reset()

    def reset(self) -> None:
        self.value = 0.0

    def update(self, success: float, path_length: float) -> None:
        if success <= 0 or not math.isfinite(self.l):
            self.value = 0.0
            return
        denom = max(path_length, self.l)
        self.value = success * (self.l / denom if denom > 0 else 1.0)


class Counter:
    """A count of events (collisions, steps)."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.value = 0

    def update(self, n: int = 1) -> None:
        self.value += n


class VLMCost:
    """Number of VLM calls and their summed latency (s), real or simulated."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.calls = 0
        self.latency_s = 0.0

    def update(self, calls: int, latency_s: float) -> None:
        self.calls += calls
        self.latency_s += latency_s


@dataclass
class NodeSummary:
    """What the failure analysis needs of a semantic node: where, and how far it got."""

    x: float
    y: float
    label: str
    state: str  # candidate | scene_verified | verified | rejected | blacklisted
    is_candidate: bool  # its label matched the goal's core


@dataclass
class FailureCause:
    """The documented failure cause of an episode ('' on success)."""

    value: str = ""
    detail: str = ""
    _: list = field(default_factory=list, repr=False)

    def reset(self) -> None:
        self.value, self.detail = "", ""

    def update(
        self,
        success: bool,
        called_stop: bool,
        end_reason: str,
        targets: list[TargetShape],
        others: list[TargetShape],
        committed: NodeSummary | None,
        nodes: Iterable[NodeSummary],
        node_match_distance: float = NODE_MATCH_DISTANCE,
    ) -> str:
        def at_target(n: NodeSummary) -> bool:
            d_t = min((t.distance(n.x, n.y) for t in targets), default=math.inf)
            d_o = min((o.distance(n.x, n.y) for o in others), default=math.inf)
            return d_t <= node_match_distance and d_t <= d_o + 1e-9

        if success:
            self.value = ""
        elif end_reason == "canceled":
            self.value = "canceled"
        elif called_stop:
            self.value = "stopped_too_far" if committed is not None and at_target(committed) else "stopped_wrong_object"
        elif end_reason == "exploration_exhausted":
            self.value = "exploration_exhausted"
        else:
            cands = [n for n in nodes if n.is_candidate]
            if committed is not None and at_target(committed):
                self.value = "timeout"
            elif any(at_target(n) for n in cands):
                self.value = "detected_not_verified"
            else:
                self.value = "never_detected"
        return self.value
