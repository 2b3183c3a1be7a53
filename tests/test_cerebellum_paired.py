"""benchmarks/cerebellum_paired.py: paired time and success of two planners' cells, with bootstrap intervals."""

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import cerebellum_paired  # noqa: E402


def _cell(path: Path, rows: list[tuple[bool, float]]) -> None:
    eps = [{"episode": k, "success": ok, "time_s": t, "path_length": t} for k, (ok, t) in enumerate(rows)]
    path.write_text(json.dumps({"episode_results": eps}))


def test_paired_rows_give_the_median_ratio_and_intervals_that_hold_the_estimate(tmp_path, monkeypatch):
    monkeypatch.setattr(cerebellum_paired, "OUT", tmp_path)
    # a: 0.9 x b's time on 38 episodes, three slow ones (a stall each), one failure b finishes; b fails one a finishes
    b_times = [8.0 + 0.1 * k for k in range(40)]
    a_rows = [(True, 0.9 * t) for t in b_times]
    for k in (3, 17, 29):
        a_rows[k] = (True, 3.0 * b_times[k])
    a_rows[5] = (False, 60.0)
    b_rows = [(True, t) for t in b_times]
    b_rows[11] = (False, 60.0)
    _cell(tmp_path / "drl_g1_static_m.json", a_rows)
    _cell(tmp_path / "dwa_g1_static_m.json", b_rows)
    row = cerebellum_paired.paired("drl", "dwa", "g1", "static", "m")
    assert row["both_succeeded"] == 38 and row["episodes"] == 40
    assert row["time_ratio_median"] == pytest.approx(0.9, abs=1e-3)  # the typical episode
    assert row["time_ratio"] > 1.0  # the mean is carried by the three stalls
    lo, hi = row["time_ratio_ci95"]
    assert lo < row["time_ratio"] < hi and hi - lo > 0.05  # three stalls in 38 leave a wide interval
    assert row["success_diff"] == 0.0
    lo, hi = row["success_diff_ci95"]
    assert lo < 0.0 < hi
    assert cerebellum_paired.paired("drl", "dwa", "g1", "static", "m") == row  # fixed resampling seed
    assert cerebellum_paired.paired("drl", "dwa", "go2", "static", "m") is None  # no such cells


def test_map_sets_given_together_are_pooled_episode_by_episode(tmp_path, monkeypatch):
    monkeypatch.setattr(cerebellum_paired, "OUT", tmp_path)
    # the same episode numbers in two sets are different episodes: set m is a quicker than b, set n slower
    _cell(tmp_path / "drl_g1_static_m.json", [(True, 9.0)] * 10)
    _cell(tmp_path / "dwa_g1_static_m.json", [(True, 10.0)] * 10)
    _cell(tmp_path / "drl_g1_static_n.json", [(True, 12.0)] * 5 + [(False, 60.0)] * 5)
    _cell(tmp_path / "dwa_g1_static_n.json", [(True, 10.0)] * 10)
    m = cerebellum_paired.paired("drl", "dwa", "g1", "static", "m")
    n = cerebellum_paired.paired("drl", "dwa", "g1", "static", "n")
    both = cerebellum_paired.paired("drl", "dwa", "g1", "static", "m,n")
    assert (m["time_ratio"], n["time_ratio"]) == (0.9, 1.2)
    assert both["episodes"] == 20 and both["both_succeeded"] == 15
    assert both["time_ratio"] == pytest.approx((10 * 9.0 + 5 * 12.0) / (15 * 10.0), abs=1e-3)
    assert both["success_diff"] == pytest.approx(-0.25)
    assert cerebellum_paired.paired("drl", "dwa", "g1", "static", "m,missing") is None  # a set without cells
