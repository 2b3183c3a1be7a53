"""`fsunav eval`: clear one-line errors for bad input, and a tiny real run."""

import json

import pytest
from typer.testing import CliRunner

from app.cli import cli

runner = CliRunner()


@pytest.mark.parametrize("args, message", [
    (["--task", "walk", "--seeds", "0:1"], "unknown task"),
    (["--task", "objectnav"], "exactly one of --episodes"),
    (["--task", "objectnav", "--seeds", "5:2"], "bad seed range"),
    (["--task", "objectnav", "--seeds", "0:1", "--ablation", "magic"], "unknown ablation"),
    (["--task", "objectnav", "--seeds", "0:1", "--planner", "astar"], "unknown planner"),
    (["--task", "objectnav", "--seeds", "0:1", "--robot", "-1x2"], "robot"),
    (["--task", "objectnav", "--seeds", "0:1", "--vlm", "gpt"], "unknown VLM backend"),
    (["--task", "objectnav", "--episodes", "/no/such/file.json.gz"], "no such file"),
    (["--task", "objectnav", "--seeds", "0:1", "--cooldown", "3"], "bad --cooldown"),
    (["--task", "objectnav", "--seeds", "0:1", "--cooldown", "3:-1"], "bad --cooldown"),
])
def test_bad_arguments_give_one_line_errors(args, message):
    res = runner.invoke(cli, ["eval", *args])
    assert res.exit_code != 0
    text = res.output + (res.stderr if res.stderr_bytes is not None else "")
    assert message in text
    assert "Traceback" not in text


def test_a_tiny_run_writes_the_documented_json(tmp_path):
    out = tmp_path / "r.json"
    res = runner.invoke(cli, ["eval", "--task", "objectnav", "--seeds", "200:201", "--vlm-preset", "perfect",
                              "--max-steps", "30", "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "| ObjectNav | FSUNav cerebrum | 1 |" in res.output
    r = json.loads(out.read_text())
    for key in ("task", "ablation", "episodes", "sr", "spl", "vlm_calls_per_episode", "collisions_per_episode",
                "mean_episode_seconds", "per_episode"):
        assert key in r
    row = r["per_episode"][0]
    for key in ("episode_id", "success", "spl", "path_length", "geodesic_distance", "steps", "vlm_calls", "failure_cause"):
        assert key in row
    assert 0.0 <= r["sr"] <= 1.0 and r["episodes"] == 1


def test_cooldown_override_reaches_the_rule_layer_and_keeps_runs_apart():
    from navcore.evaluate import EvalOptions, merge_results, summarize

    default = EvalOptions(task="objectnav")
    swept = EvalOptions(task="objectnav", cooldown=(5, 2))
    assert (default.config().rule.t_long, default.config().rule.t_short) == (3, 1)
    assert (swept.config().rule.t_long, swept.config().rule.t_short) == (5, 2)
    # an ablation keeps its own change under the override
    assert EvalOptions(task="objectnav", ablation="single_stage", cooldown=(5, 2)).config().rule.two_stage is False
    assert swept.label == "none@cooldown=5:2"
    row = {"episode_id": "e", "success": True, "spl": 1.0, "vlm_calls": 4, "collisions": 0, "wall_s": 1.0, "steps": 9,
           "failure_cause": ""}
    merged = merge_results([summarize([row], default), summarize([row], swept), summarize([row], swept)])
    assert sorted((r["ablation"], tuple(r["cooldown"] or ())) for r in merged) == [("none", ()), ("none", (5, 2))]


def test_result_files_name_the_local_planner_that_drove():
    import hashlib

    from navcore.cerebellum.planner import DEFAULT_WEIGHTS, PlannerConfig
    from navcore.evaluate import EvalOptions, merge_results, summarize

    row = {"episode_id": "e", "success": True, "spl": 1.0, "vlm_calls": 4, "collisions": 0, "wall_s": 1.0, "steps": 9,
           "failure_cause": ""}
    drl = summarize([row], EvalOptions(task="objectnav", planner="drl"))["local_planner"]
    assert drl["weights_sha256"] == hashlib.sha256(DEFAULT_WEIGHTS.read_bytes()).hexdigest()[:16]
    assert drl["planner_config"]["stall_s"] == PlannerConfig().stall_s
    assert "dwa_config" in summarize([row], EvalOptions(task="objectnav", planner="dwa"))["local_planner"]
    assert summarize([row], EvalOptions(task="objectnav"))["local_planner"] is None  # the discrete follower
    # merging runs keeps it
    merged = merge_results([summarize([row], EvalOptions(task="objectnav", planner="drl"))] * 2)
    assert merged[0]["local_planner"] == drl
    # an older file's record is kept, not replaced by what this code would use now
    old = summarize([{**row, "episode_id": "f"}], EvalOptions(task="objectnav", planner="drl"))
    old["local_planner"] = {**drl, "weights_sha256": "0123456789abcdef"}
    mixed = merge_results([summarize([row], EvalOptions(task="objectnav", planner="drl")), old])[0]["local_planner"]
    assert mixed["per_run"][1]["weights_sha256"] == "0123456789abcdef"
