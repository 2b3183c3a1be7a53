"""The shipped policy: small, documented, and it drives real bodies to goals."""

import json
from pathlib import Path

import numpy as np
from PIL import Image

from navcore.cerebellum.bench import run_bench
from navcore.cerebellum.planner import DEFAULT_WEIGHTS

CARD = DEFAULT_WEIGHTS.parent / "card.json"


def test_weights_are_small_and_carded():
    assert DEFAULT_WEIGHTS.stat().st_size < 5 * 1024 * 1024
    card = json.loads(CARD.read_text())
    for key in ("training_steps", "wall_time_s", "seed", "final_stage_per_group"):
        assert key in card, key


def write_room(tmp: Path) -> Path:
    """An 8 x 6 m ROS map with two pillars, 0.1 m cells (254 = free, 0 = wall)."""
    img = np.full((60, 80), 254, np.uint8)
    img[:2], img[-2:], img[:, :2], img[:, -2:] = 0, 0, 0, 0
    img[25:33, 30:36] = 0
    img[10:16, 55:60] = 0
    Image.fromarray(img).save(tmp / "room.pgm")
    (tmp / "room.yaml").write_text("image: room.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
                                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n")
    return tmp / "room.yaml"


def test_shipped_policy_reaches_goals_in_a_simple_room(tmp_path):
    """Two preset bodies in an unseen 8 x 6 m room: mostly arrives, and bumps less than driving blind."""
    room = write_room(tmp_path)
    for robot in ("go2", "g1"):
        d = run_bench("drl", robot, f"rosmap:{room}", 8, seed=1)
        blind = run_bench("straight", robot, f"rosmap:{room}", 8, seed=1)
        assert d["success_rate"] >= 0.75, (robot, d["success_rate"], d["collision_rate"])
        assert d["collision_rate"] < blind["collision_rate"]
        assert d["step_latency_ms_p50"] > 0  # timed by benchmarks/bench_cerebellum.py, not asserted here
