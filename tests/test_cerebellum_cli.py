"""fsunav cerebellum bench / train from the command line: results JSON, real floor plans, bad input."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from app.cli import cli
from navcore.cerebellum.bench import run_bench
from navcore.cerebellum.maps import load_rosmap
from navcore.cerebellum.policy import Actor, NetConfig, PointEncoder, export_actor
from navcore.embodiment import Embodiment, EmbodimentError, parse_body

REPO = Path(__file__).resolve().parents[1]
FLOORPLANS = REPO.parent / "shared" / "data" / "floorplans"
KEYS = ("planner", "robot", "episodes", "success_rate", "collision_rate", "timeout_rate", "mean_time_to_goal_s",
        "mean_path_length", "step_latency_ms_p50", "step_latency_ms_p99")
runner = CliRunner()


def test_bench_writes_the_result_json(tmp_path):
    out = tmp_path / "b.json"
    r = runner.invoke(cli, ["cerebellum", "bench", "--planner", "straight", "--robot", "0.9x0.6", "--maps", "procedural:0:2",
                            "--episodes", "3", "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    for k in KEYS:
        assert k in d, k
    assert d["episodes"] == 3 and d["robot"] == "0.9x0.6"
    assert d["success_rate"] + d["collision_rate"] + d["timeout_rate"] == pytest.approx(1.0)
    assert all(3.0 <= e["geodesic"] <= 10.0 for e in d["episode_results"])


def test_same_episodes_for_every_planner(tmp_path):
    cfg = NetConfig()
    export_actor(PointEncoder(cfg), Actor(cfg), tmp_path / "w.npz", cfg)
    a = run_bench("straight", "go2", "procedural:3:5", 4, seed=2)
    b = run_bench("drl", "go2", "procedural:3:5", 4, seed=2, weights=tmp_path / "w.npz")
    assert [e["geodesic"] for e in a["episode_results"]] == [e["geodesic"] for e in b["episode_results"]]


def test_the_privileged_teacher_is_a_reference_on_the_same_episodes():
    a = run_bench("straight", "go2", "procedural:3:5", 4, seed=2)
    t = run_bench("teacher", "go2", "procedural:3:5", 4, seed=2)
    assert [e["geodesic"] for e in a["episode_results"]] == [e["geodesic"] for e in t["episode_results"]]
    assert t["planner"] == "teacher" and t["weights"] is None
    # it reads the true map: no collision on static maps, and it reaches goals that straight-to-goal hits walls on
    assert t["collision_rate"] == 0.0 and t["success_rate"] >= a["success_rate"]
    assert t["success_rate"] >= 0.75


@pytest.mark.skipif(not FLOORPLANS.is_dir(), reason="shared floor plans not present (outside CI)")
def test_bench_on_a_real_floor_plan():
    grid = load_rosmap(FLOORPLANS / "17DRP5sb8fy.yaml")
    assert grid.res == pytest.approx(0.05) and (~grid.occ).sum() > 1000
    d = run_bench("dwa", "g1", f"rosmap:{FLOORPLANS / '17DRP5sb8fy.yaml'}", 2, dynamic=True)
    assert d["episodes"] == 2 and d["step_latency_ms_p50"] > 0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--robot", "0x0.5"], "length and width must be positive"),
        (["--robot", "-1x0.5"], "unknown robot"),
        (["--robot", "tank"], "unknown robot"),
        (["--robot", "9x0.5"], "larger than 5 m"),
        (["--planner", "teb"], "unknown planner"),
        (["--maps", "procedural:5:2"], "need 0 <= A < B"),
        (["--maps", "procedural:x"], "use procedural:A:B"),
        (["--maps", "rosmap:/nonexistent/map.yaml"], "does not exist"),
        (["--maps", "mesh:foo"], "use procedural:A:B, house:A:B or rosmap"),
        (["--episodes", "0"], "--episodes must be positive"),
        (["--crowd"], "--crowd applies to --planner drl or dwa"),
    ],
)
def test_bad_input_is_one_clear_line(tmp_path, args, message):
    r = runner.invoke(cli, ["cerebellum", "bench", "--planner", "straight", "--episodes", "1", "--out", str(tmp_path / "x.json"), *args])
    assert r.exit_code == 2
    assert message in r.output
    assert "Traceback" not in r.output


def test_crowd_guard_needs_the_filter_and_is_recorded(tmp_path):
    r = runner.invoke(cli, ["cerebellum", "bench", "--planner", "drl", "--no-shield", "--crowd", "--episodes", "1",
                            "--out", str(tmp_path / "x.json")])
    assert r.exit_code == 2 and "drop --no-shield" in r.output and not (tmp_path / "x.json").exists()
    d = run_bench("dwa", "go2", "procedural:3:5", 2, dynamic=True, crowd=True)
    assert d["crowd"] is True and d["crowd_config"]["horizon"] > 0 and d["crowd_interventions"] >= 0
    assert run_bench("dwa", "go2", "procedural:3:5", 1)["crowd"] is False


def test_bad_body_specs_rejected_with_reasons():
    with pytest.raises(EmbodimentError, match="v_max must be positive"):
        parse_body("0.9x0.6", v_max=0.0)
    with pytest.raises(EmbodimentError, match="l_front must be a positive length"):
        Embodiment("x", -0.1, 0.2, 0.3, 1.0, 1.0, 1.0, 1.0)
    with pytest.raises(EmbodimentError, match="a_w_max must be positive"):
        parse_body("go2", a_w_max=-1.0)


def test_train_resume_without_checkpoint_is_a_clear_error(tmp_path):
    p = subprocess.run([sys.executable, "-m", "app.cli", "cerebellum", "train", "--steps", "10", "--out", str(tmp_path / "none"), "--resume"],
                       capture_output=True, text=True, cwd=REPO, timeout=120)
    assert p.returncode == 2
    assert "no checkpoint" in p.stderr and "Traceback" not in p.stderr


def test_body_limits_on_the_command_line_and_in_a_file(tmp_path):
    b = parse_body("0.9x0.6:v_max=0.5,w_max=0.9,a_v_max=0.7,a_w_max=1.5,v_min=0")
    assert (b.l_front, b.l_rear, b.width) == (0.45, 0.45, 0.6)
    assert (b.v_max, b.w_max, b.a_v_max, b.a_w_max, b.v_min) == (0.5, 0.9, 0.7, 1.5, 0.0)
    assert parse_body("go2:v_max=0.4").v_max == 0.4 and parse_body("go2").v_max == 0.6  # presets stay put
    f = tmp_path / "cart.json"
    f.write_text('{"length": 1.0, "width": 0.5, "v_max": 0.6, "w_max": 1.0, "a_v_max": 0.8, "a_w_max": 1.6, "v_min": 0}')
    c = parse_body(str(f))
    assert (c.name, c.l_front, c.l_rear, c.width, c.v_min) == ("cart", 0.5, 0.5, 0.5, 0.0)
    # a bench run with such a body: no retraining, the JSON carries the limits it drove with
    out = tmp_path / "b.json"
    r = runner.invoke(cli, ["cerebellum", "bench", "--planner", "drl", "--robot", "0.9x0.6:v_max=0.5,w_max=0.9",
                            "--maps", "procedural:3:4", "--episodes", "2", "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["body"]["v_max"] == 0.5 and d["body"]["w_max"] == 0.9


@pytest.mark.parametrize(
    "spec, message",
    [
        ("0.9x0.6:v_max=-1", "v_max must be positive"),
        ("0.9x0.6:speed=1", "unknown field 'speed'"),
        ("0.9x0.6:v_max=fast", "is not a number"),
        ("0.9x0.6:v_max", "is not name=value"),
        ("go2:v_min=0.3", "v_min must be a speed <= 0"),
        ("go2:lidar_fov_deg=400", "lidar_fov_deg must be in (0, 360]"),
        ("missing.json", "no such file"),
    ],
)
def test_bad_body_overrides_are_one_clear_line(tmp_path, spec, message):
    r = runner.invoke(cli, ["cerebellum", "bench", "--planner", "straight", "--robot", spec, "--episodes", "1",
                            "--out", str(tmp_path / "x.json")])
    assert r.exit_code == 2
    assert message in r.output and "Traceback" not in r.output
    assert not (tmp_path / "x.json").exists()


def test_bad_body_files_are_refused(tmp_path):
    for text, message in [("[1, 2]", "expected a JSON object"), ("{bad", "not readable JSON"),
                          ('{"length": 1.0, "width": 0.5}', "missing v_max"),
                          ('{"length": 1.0, "width": 0.5, "v_max": 1, "w_max": 1, "a_v_max": 1, "a_w_max": 1, "wheels": 4}',
                           "unknown field(s) wheels"),
                          ('{"length": "long", "width": 0.5}', "length must be a number")]:
        f = tmp_path / "body.json"
        f.write_text(text)
        with pytest.raises(EmbodimentError, match=re.escape(message)):
            parse_body(str(f))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--teacher-samples", "7"], "bad --teacher-samples"),
        (["--teacher-samples", "1x9"], "V >= 2 speeds"),
        (["--teacher-horizon", "0"], "--teacher-horizon and --imitation-lr must be positive"),
        (["--teacher-heading-weight", "-0.1"], "--teacher-heading-weight >= 0"),
        (["--init", "/nonexistent/policy.npz"], "--init: no weights"),
        (["--start-stage", "4"], "--start-stage must be 0-3"),
        (["--shield-in-loop"], "--shield-in-loop applies to the DAgger phase"),
        (["--start-stage", "-1"], "--start-stage must be 0-3"),
        (["--imitation-warmup", "1000"], "--imitation-warmup must be >= 0 and applies to the DAgger phase"),
        (["--imitate-until", "10", "--imitation-warmup", "-1"], "--imitation-warmup must be >= 0"),
        (["--imitate-until", "10", "--imitation-warmup", "500000"], "at most the replay buffer's 400000 transitions"),
        (["--visible-subgoal-share", "1.5"], "--visible-subgoal-share must be in [0, 1]"),
        (["--body-min-length", "0"], "--body-min-length must be in [0.05, 0.3] m"),
        (["--body-min-length", "0.5"], "--body-min-length must be in [0.05, 0.3] m"),
    ],
)
def test_bad_train_options_are_one_clear_line(tmp_path, args, message):
    r = runner.invoke(cli, ["cerebellum", "train", "--steps", "10", "--out", str(tmp_path / "run"), *args])
    assert r.exit_code == 2
    assert message in r.output and "Traceback" not in r.output
    assert not (tmp_path / "run").exists()  # nothing written


def test_init_from_a_file_that_is_not_exported_weights_is_one_clear_line(tmp_path):
    bad = tmp_path / "notes.npz"
    bad.write_text("not weights")
    r = runner.invoke(cli, ["cerebellum", "train", "--steps", "10", "--out", str(tmp_path / "run"), "--init", str(bad)])
    assert r.exit_code == 2
    assert "not an exported policy.npz" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "run").exists()
