"""The size curriculum: perimeter groups, promotion over a window, review episodes, logging."""

import numpy as np

from navcore.cerebellum.curriculum import (
    GROUP_EDGES,
    STAGES,
    Curriculum,
    perimeter_group,
    sample_body,
)
from navcore.embodiment import PRESETS


def test_group_promoted_only_when_window_rate_passes_threshold():
    c = Curriculum(window=10, threshold=0.9)
    for k in range(9):
        assert not c.record(1, 0, True, step=k)  # window not full yet
    assert not c.record(1, 0, False, step=9)  # 9/10 = 0.9 does not *pass* 0.9
    assert c.stage == [0, 0, 0, 0]
    assert not c.record(1, 0, True, step=10)  # window slides: still 9/10
    assert c.stage == [0, 0, 0, 0]
    assert c.record(1, 0, True, step=11) is False  # 9/10 again: the failure is still inside
    for k in range(12, 20):
        c.record(1, 0, True, step=k)
    assert c.stage[1] == 1  # the failure left the window: 10/10
    c2 = Curriculum(window=10, threshold=0.9)
    for k in range(10):
        promoted = c2.record(2, 0, True, step=100 + k)
    assert promoted and c2.stage == [0, 0, 1, 0]
    assert c2.history == [(109, 2, 1)]
    # the window restarts after a promotion; other groups are untouched
    assert c2.success_rate(2) == 0.0 and c2.stage[0] == 0


def test_failures_keep_a_group_in_place_and_last_stage_is_a_ceiling():
    c = Curriculum(window=20, threshold=0.9)
    rng = np.random.default_rng(0)
    for k in range(200):
        c.record(0, 0, bool(rng.random() < 0.7), step=k)
    assert c.stage[0] == 0
    top = len(STAGES) - 1
    c.stage[3] = top
    for k in range(100):
        assert not c.record(3, top, True, step=k)
    assert c.stage[3] == top


def test_review_episodes_do_not_count_toward_promotion():
    c = Curriculum(window=5, threshold=0.9, review=1.0)
    c.stage[0] = 2
    rng = np.random.default_rng(0)
    assert all(c.pick_stage(0, rng) < 2 for _ in range(50))
    for _ in range(20):
        assert not c.record(0, 1, True)
    assert c.stage[0] == 2


def test_state_roundtrip():
    c = Curriculum(window=4)
    for _ in range(4):
        c.record(1, 0, True, step=5)
    d = c.state_dict()
    c2 = Curriculum(window=4)
    c2.load_state_dict(d)
    assert c2.stage == c.stage and c2.history == c.history


def test_presets_fall_in_groups_and_sampled_bodies_match_their_group():
    assert perimeter_group(PRESETS["g1"].perimeter) == 0
    assert perimeter_group(PRESETS["wheeled"].perimeter) == 1
    assert perimeter_group(PRESETS["go2"].perimeter) == 1
    assert perimeter_group(2 * (1.4 + 0.9)) == 3  # larger than any preset
    rng = np.random.default_rng(1)
    for g in range(len(GROUP_EDGES) - 1):
        for _ in range(20):
            b = sample_body(rng, g)
            per = 2 * (b[0] + b[1] + 2 * b[2])
            assert GROUP_EDGES[g] <= per < GROUP_EDGES[g + 1]
            assert (b > 0).all()


def test_stages_get_harder():
    for easy, hard in zip(STAGES, STAGES[1:], strict=False):
        assert hard.clutter[1] >= easy.clutter[1]
        assert hard.door_gap[0] <= easy.door_gap[0] and hard.corridor_gap[0] <= easy.corridor_gap[0]
