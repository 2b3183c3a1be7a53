"""The paper's size curriculum: bodies grouped by perimeter, each group promoted on its own.

A group starts on the open stage and moves to the next, more cluttered and
narrower stage once its success rate over the last ``window`` episodes
passes ``threshold`` (the paper's example: 90 %). Promotions are logged with
the training step so the learning curve can show the stages over time.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from navcore.cerebellum.maps import MapSpec

# Stage 0 is open; each next stage adds clutter and narrows corridors and doors.
# Gaps are free width beyond the body width (m). The last stage's gaps
# (0.25-0.5 m) are the narrow doors and corridors of real homes for these bodies.
STAGES: tuple[MapSpec, ...] = (
    MapSpec(clutter=(0, 4), corridor_gap=(1.0, 1.6), door_gap=(0.8, 1.2), kinds=("room",), people=(0, 1)),
    MapSpec(clutter=(5, 12), corridor_gap=(0.7, 1.2), door_gap=(0.6, 1.0), kinds=("room", "doorway"), people=(1, 2)),
    MapSpec(clutter=(10, 20), corridor_gap=(0.5, 0.9), door_gap=(0.4, 0.8), kinds=("room", "doorway", "corridor"), people=(1, 3)),
    MapSpec(clutter=(16, 30), obstacle_size=(0.15, 1.0), corridor_gap=(0.3, 0.6), door_gap=(0.25, 0.5),
            kinds=("room", "doorway", "corridor"), people=(1, 4)),
)

# Perimeter 2 (L + W) bins in metres. g1 (0.20 x 0.45) has 1.3, wheeled
# (0.51 x 0.43) 1.88, go2 (0.70 x 0.31) 2.02; the last group holds bodies
# larger than any preset (up to 1.6 x 1.0 m).
GROUP_EDGES: tuple[float, ...] = (0.9, 1.6, 2.2, 3.0, 5.2)


@dataclass(frozen=True)
class BodyRange:
    """Continuous ranges the trainer samples bodies and limits from (covers all presets and beyond)."""

    length: tuple[float, float] = (0.2, 1.6)  # m, L_front + L_rear
    width: tuple[float, float] = (0.25, 1.0)  # m
    centre: tuple[float, float] = (0.3, 0.7)  # drive centre position as a fraction of the length from the rear
    v_max: tuple[float, float] = (0.3, 1.5)  # m/s; presets: 0.6-1.0
    w_max: tuple[float, float] = (0.6, 2.0)  # rad/s; presets: 1.0-1.5
    a_v_max: tuple[float, float] = (0.4, 2.5)  # m/s^2; presets: 0.6-1.5
    a_w_max: tuple[float, float] = (1.0, 4.0)  # rad/s^2; presets: 1.5-3.0


def perimeter_group(perimeter: float, edges: tuple[float, ...] = GROUP_EDGES) -> int:
    """Index of the perimeter bin; values outside the range go to the nearest end group."""
    k = int(np.searchsorted(edges, perimeter, side="right")) - 1
    return int(np.clip(k, 0, len(edges) - 2))


def sample_body(rng: np.random.Generator, group: int, rng_spec: BodyRange = BodyRange(),
                edges: tuple[float, ...] = GROUP_EDGES) -> np.ndarray:
    """A body in the perimeter group: (l_front, l_rear, half_width, v_max, w_max, a_v_max, a_w_max)."""
    lo, hi = edges[group], edges[group + 1]
    for _ in range(200):
        length, width = rng.uniform(*rng_spec.length), rng.uniform(*rng_spec.width)
        if lo <= 2 * (length + width) < hi:
            break
    else:  # pragma: no cover - ranges always intersect the groups
        raise RuntimeError(f"no body with perimeter in [{lo}, {hi})")
    c = rng.uniform(*rng_spec.centre)
    lims = [rng.uniform(*r) for r in (rng_spec.v_max, rng_spec.w_max, rng_spec.a_v_max, rng_spec.a_w_max)]
    return np.array([length * (1 - c), length * c, width / 2, *lims])


@dataclass
class Curriculum:
    n_groups: int = len(GROUP_EDGES) - 1
    n_stages: int = len(STAGES)
    threshold: float = 0.9  # the paper's example promotion rate
    window: int = 100  # episodes per group in the success window
    review: float = 0.2  # chance an episode replays an earlier stage, so promoted groups keep old skills
    stage: list[int] = field(default_factory=list)
    history: list[tuple[int, int, int]] = field(default_factory=list)  # (env step, group, new stage)
    _recent: list[deque] = field(default_factory=list, repr=False)

    def __post_init__(self) -> None:
        if not self.stage:
            self.stage = [0] * self.n_groups
        self._recent = [deque(maxlen=self.window) for _ in range(self.n_groups)]

    def pick_stage(self, group: int, rng: np.random.Generator) -> int:
        s = self.stage[group]
        if s > 0 and rng.random() < self.review:
            return int(rng.integers(0, s))
        return s

    def record(self, group: int, stage: int, success: bool, step: int = 0) -> bool:
        """Count an episode's outcome; True when this promoted the group. Review episodes don't count."""
        if stage != self.stage[group]:
            return False
        q = self._recent[group]
        q.append(bool(success))
        if len(q) >= self.window and sum(q) / len(q) > self.threshold and self.stage[group] < self.n_stages - 1:
            self.stage[group] += 1
            q.clear()
            self.history.append((step, group, self.stage[group]))
            return True
        return False

    def success_rate(self, group: int) -> float:
        q = self._recent[group]
        return sum(q) / len(q) if q else 0.0

    def state_dict(self) -> dict:
        return {"stage": list(self.stage), "history": list(self.history), "recent": [list(q) for q in self._recent],
                "threshold": self.threshold, "window": self.window}

    def load_state_dict(self, d: dict) -> None:
        """Restore stages, history and windows; threshold and window stay this object's (they may change on resume)."""
        self.stage = list(d["stage"])
        self.history = [tuple(h) for h in d["history"]]
        self._recent = [deque(r, maxlen=self.window) for r in d["recent"]]
