"""The issue's target checks on hand-made result sets (python -m navcore.evaluate)."""

from navcore.evaluate import check_targets


def _result(ablation: str, successes: list[bool], calls: int) -> dict:
    rows = [{"episode_id": f"e{i}", "success": s, "vlm_calls": calls, "failure_cause": "" if s else "timeout",
             "spl": 0.5 if s else 0.0} for i, s in enumerate(successes)]
    n = len(rows)
    return {"task": "objectnav", "ablation": ablation, "per_episode": rows, "episodes": n,
            "sr": sum(successes) / n, "spl": sum(r["spl"] for r in rows) / n}


def _cooldown_line(results):
    return next(line for line in check_targets(results) if "cooldown" in line)


def test_cooldown_target_is_3x_for_at_most_2_points_counted_exactly():
    base = [True] * 185 + [False] * 15  # SR 0.925
    two_points = [True] * 181 + [False] * 19  # 0.905: exactly 2 points lower (a float difference of 0.0200...02)
    line = _cooldown_line([_result("no_cooldown", base, 120), _result("none", two_points, 40)])
    assert line.endswith(": met") and "(3.00x)" in line
    more = [True] * 180 + [False] * 20  # 2.5 points
    assert _cooldown_line([_result("no_cooldown", base, 120), _result("none", more, 40)]).endswith("NOT met")
    assert _cooldown_line([_result("no_cooldown", base, 119), _result("none", two_points, 40)]).endswith("NOT met")
