"""fsunav scene / episodes: the files they write, and one-line errors for bad input."""

import gzip
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from app.cli import cli
from navcore.sim.episodes import load_episodes
from navcore.sim.scene import Scene

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
runner = CliRunner()


def run(*args: str):
    return runner.invoke(cli, list(args))


def test_generate_then_render_a_scene_file(tmp_path):
    out = tmp_path / "house.json"
    r = run("scene", "generate", "--seed", "4", "--out", str(out))
    assert r.exit_code == 0, r.output
    scene = Scene.load(out)
    assert scene.seed == 4 and len(scene.objects) > 10
    d = tmp_path / "view"
    r = run("scene", "render", "--scene", str(out), "--out", str(d))
    assert r.exit_code == 0, r.output
    rgb = np.asarray(Image.open(d / "rgb.png"))
    depth = Image.open(d / "depth.png")
    inst = np.asarray(Image.open(d / "instance.png"))
    top = np.asarray(Image.open(d / "topdown.png"))
    assert rgb.shape == (480, 640, 3)
    assert depth.mode in ("I;16", "I") and np.asarray(depth).max() > 500  # millimetres: walls metres away
    view = json.loads((d / "view.json").read_text())
    ids = set(np.unique(inst).tolist()) - {0}
    assert ids == {v["instance_id"] for v in view["visible"]} and len(ids) >= 3
    assert top.ndim == 3 and top.shape[0] > 100


def test_render_by_seed_at_a_given_pose_matches_the_library(tmp_path):
    from navcore.embodiment import PRESETS
    from navcore.sim.generate import generate_house
    from navcore.sim.world import World
    from navcore.types import Pose2D

    r = run("scene", "render", "--seed", "2", "--out", str(tmp_path), "--x", "1.0", "--y", "1.0", "--yaw", "30")
    assert r.exit_code == 0, r.output
    depth_mm = np.asarray(Image.open(tmp_path / "depth.png")).astype(np.float64)
    w = World(generate_house(2), PRESETS["habitat"], Pose2D(0, 0, 0))
    ref = w.render(Pose2D(1.0, 1.0, np.radians(30))).depth
    assert np.abs(depth_mm / 1000.0 - ref).max() < 0.001


def test_import_ros_map_and_generate_episodes(tmp_path):
    yaml_path = SHARED / "data" / "floorplans" / "van-gogh-room.yaml"
    if not yaml_path.exists():
        pytest.skip(f"shared floor plans not present at {yaml_path.parent}")
    out = tmp_path / "vg.json"
    r = run("scene", "import", "--format", "rosmap", str(yaml_path), "--out", str(out))
    assert r.exit_code == 0, r.output
    assert Scene.load(out).source == "rosmap"
    eps = tmp_path / "e.json.gz"
    r = run("episodes", "generate", "--task", "ovon", "--seeds", "0:2", "--per-scene", "2", "--out", str(eps))
    assert r.exit_code == 0, r.output
    with gzip.open(eps, "rt") as fh:
        assert len(json.load(fh)["episodes"]) == 4
    assert {e.task for e in load_episodes(eps)} == {"ovon"}
    # starts for a Go2: its whole 0.70 x 0.31 m footprint is free at the start heading
    from navcore.embodiment import PRESETS
    from navcore.sim.world import World

    r = run("episodes", "generate", "--task", "objectnav", "--seeds", "3:4", "--per-scene", "3", "--robot", "go2", "--out", str(eps))
    assert r.exit_code == 0, r.output
    for e in load_episodes(eps):
        w = World(e.scene(), PRESETS["go2"], e.start_pose)
        assert not w.collides(e.start_pose) and w.is_navigable(*e.start_position)


@pytest.mark.parametrize(
    "args,needle",
    [
        (["scene", "render", "--scene", "{bad}", "--out", "{tmp}/o"], "bad.json: not valid JSON"),
        (["scene", "render", "--seed", "1", "--scene", "{bad}", "--out", "{tmp}/o"], "exactly one of --seed"),
        (["scene", "render", "--seed", "1", "--robot", "banana", "--out", "{tmp}/o"], "unknown robot 'banana'"),
        (["scene", "generate", "--seed", "-3", "--out", "{tmp}/s.json"], "bad seed -3"),
        (["scene", "import", "--format", "gltf", "{bad}", "--out", "{tmp}/s.json"], "unknown format 'gltf'"),
        (["scene", "import", "--format", "procthor", "{bad}", "--out", "{tmp}/s.json"], "bad.json: not valid JSON"),
        (["scene", "import", "--format", "rosmap", "{tmp}/nothing.yaml", "--out", "{tmp}/s.json"], "nothing.yaml: no such file"),
        (["episodes", "generate", "--task", "pointnav", "--seeds", "0:2", "--out", "{tmp}/e.json.gz"], "unknown task 'pointnav'"),
        (["episodes", "generate", "--task", "iin", "--seeds", "4:2", "--out", "{tmp}/e.json.gz"], "bad seed range '4:2'"),
        (["episodes", "generate", "--task", "iin", "--seeds", "x", "--out", "{tmp}/e.json.gz"], "bad seed range 'x'"),
        (["episodes", "generate", "--task", "iin", "--seeds", "0:1", "--out", "{tmp}/no/such/e.json.gz"], "folder does not exist"),
        (["episodes", "show", "{bad}"], "bad.json: not valid JSON"),
        (["episodes", "generate", "--task", "iin", "--scene", "{bad}", "--out", "{tmp}/e.json.gz"], "bad.json: not valid JSON"),
        (["episodes", "generate", "--task", "iin", "--out", "{tmp}/e.json.gz"], "exactly one of --seeds"),
    ],
)
def test_bad_input_gives_one_line_error(tmp_path, args, needle):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    argv = [a.replace("{bad}", str(bad)).replace("{tmp}", str(tmp_path)) for a in args]
    r = runner.invoke(cli, argv)
    assert r.exit_code != 0
    text = r.output.strip()
    assert "Traceback" not in text and r.exception is None or isinstance(r.exception, SystemExit)
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], text


def test_real_process_bad_episode_file_no_traceback(tmp_path):
    """The installed command, as a user runs it: stderr has one line, exit code is non-zero."""
    bad = tmp_path / "eps.json.gz"
    bad.write_bytes(b"\x1f\x8b garbage")
    proc = subprocess.run([sys.executable, "-m", "app.cli", "episodes", "show", str(bad)], capture_output=True, text=True,
                          cwd=Path(__file__).resolve().parents[1], timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip().count("\n") == 0 and "eps.json.gz" in proc.stderr
