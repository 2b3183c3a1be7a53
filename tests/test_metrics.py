"""Metrics on hand-computed episodes."""

import math

import pytest

from navcore.metrics import (
    SPL,
    Counter,
    FailureCause,
    NodeSummary,
    PathLength,
    Success,
    TargetShape,
    VLMCost,
    point_rect_distance,
)

# a 1 x 1 m table footprint centred at (5, 5)
TABLE = TargetShape(1, "table", [(4.5, 4.5), (5.5, 4.5), (5.5, 5.5), (4.5, 5.5)])
CHAIR = TargetShape(2, "chair", [(1.0, 1.0), (1.4, 1.0), (1.4, 1.4), (1.0, 1.4)])


def test_distance_to_a_footprint_is_to_its_surface():
    assert point_rect_distance(5.0, 5.0, TABLE.corners) == 0.0
    assert point_rect_distance(6.5, 5.0, TABLE.corners) == pytest.approx(1.0)
    assert point_rect_distance(6.5, 6.5, TABLE.corners) == pytest.approx(math.sqrt(2))
    # clockwise corners give the same answer
    assert point_rect_distance(6.5, 5.0, TABLE.corners[::-1]) == pytest.approx(1.0)


def test_success_needs_stop_within_one_metre_of_the_surface():
    s = Success([TABLE])
    s.update(6.4, 5.0, called_stop=True)  # 0.9 m from the table's edge, 1.4 m from its centre
    assert s.value == 1.0
    s.update(6.6, 5.0, called_stop=True)  # 1.1 m
    assert s.value == 0.0
    s.update(6.0, 5.0, called_stop=False)  # close but never stopped
    assert s.value == 0.0


def test_spl_on_hand_computed_episodes():
    # shortest path 4 m, the agent walked 5 m and succeeded: 4 / 5
    spl = SPL(4.0)
    spl.update(1.0, 5.0)
    assert spl.value == pytest.approx(0.8)
    # walked less than the shortest path (stopped early inside the region): capped at 1
    spl.update(1.0, 3.5)
    assert spl.value == pytest.approx(1.0)
    # failed: 0 whatever the path
    spl.update(0.0, 4.0)
    assert spl.value == 0.0
    # mean over the three episodes as the paper averages: (0.8 + 1.0 + 0) / 3
    vals = []
    for s, p in ((1, 5.0), (1, 3.5), (0, 4.0)):
        spl.update(s, p)
        vals.append(spl.value)
    assert sum(vals) / 3 == pytest.approx(0.6)


def test_counters_and_path_length():
    p, c, v = PathLength(), Counter(), VLMCost()
    for moved in (0.25, 0.25, 0.0, 0.1):
        p.update(moved)
        c.update()
    v.update(3, 1.5)
    v.update(2, 0.5)
    assert p.value == pytest.approx(0.6) and c.value == 4
    assert (v.calls, v.latency_s) == (5, pytest.approx(2.0))
    p.reset()
    assert p.value == 0.0


def _cause(**kw):
    f = FailureCause()
    args = dict(success=False, called_stop=False, end_reason="max_steps", targets=[TABLE], others=[CHAIR],
                committed=None, nodes=[])
    args.update(kw)
    return f.update(**args)


def test_failure_causes_of_hand_made_endings():
    at_table = NodeSummary(5.6, 5.0, "table", "verified", True)
    at_chair = NodeSummary(1.2, 1.5, "table", "verified", True)  # a mislabelled chair committed
    nowhere = NodeSummary(9.0, 9.0, "table", "verified", True)
    assert _cause(success=True, called_stop=True) == ""
    assert _cause(called_stop=True, end_reason="stopped_at_goal", committed=at_chair) == "stopped_wrong_object"
    assert _cause(called_stop=True, end_reason="stopped_at_goal", committed=nowhere) == "stopped_wrong_object"
    assert _cause(called_stop=True, end_reason="stopped_at_goal", committed=at_table) == "stopped_too_far"
    assert _cause(end_reason="exploration_exhausted") == "exploration_exhausted"
    assert _cause(nodes=[NodeSummary(5.6, 5.0, "table", "rejected", True)]) == "detected_not_verified"
    assert _cause(nodes=[NodeSummary(1.2, 1.2, "table", "rejected", True)]) == "never_detected"
    assert _cause(committed=at_table, nodes=[at_table]) == "timeout"
    assert _cause(end_reason="canceled") == "canceled"
