"""VLM-layer speed: answer parsing and the simulated VLM's cost per call. Prints JSON.

Targets (issue 3): parse time per answer under 0.2 ms; simulated VLM time per
call under 2 ms (rendering not counted; one thread). Each figure is given in
process CPU time and in wall time, with the machine's load average.

    .venv/bin/python benchmarks/bench_vlm.py [--reps N] [--frames N]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from navcore.embodiment import PRESETS as BODIES  # noqa: E402
from navcore.geometry import crop_box  # noqa: E402
from navcore.sim.generate import generate_house  # noqa: E402
from navcore.sim.vlm import SimulatedVLM  # noqa: E402
from navcore.sim.world import World  # noqa: E402
from navcore.types import Pose2D, SemanticNode, TargetProfile  # noqa: E402
from navcore.vlm.answers import parse_profile, parse_verdict  # noqa: E402
from navcore.vlm.parse import parse_detections, parse_point  # noqa: E402

FIXTURE = ROOT.parent / "shared" / "fixtures" / "vlm" / "qwen3vl_grounding_640x479.txt"

ANSWERS = {
    "detect_short": (parse_detections, '{"detections": [{"label": "chair", "bbox_2d": [120, 340, 310, 720], '
                                       '"score": 0.9}, {"label": "chair", "bbox_2d": [600, 300, 720, 650]}]}'),
    "detect_fenced_prose": (parse_detections, 'Here you go:\n```json\n[\n\t{"bbox_2d": [74, 361, 324, 808], '
                                              '"label": "sofa"}\n]\n```\nAnything else?'),
    "verdict_json": (parse_verdict, '{"answer": "yes", "reason": "a red wooden chair", "confidence": 0.8}'),
    "verdict_plain": (parse_verdict, "No, the chair in the crop is blue."),
    "waypoint": (parse_point, '{"waypoint": true, "point_2d": [512, 810], "reason": "doorway on the left"}'),
    "goal": (parse_profile, '{"core": "sofa", "attributes": {"color": "blue", "material": "fabric"}, '
                            '"context": [{"relation": "next to", "object": "plant"}], "room": "living room"}'),
}


# CPU time of this process: on a shared, loaded machine wall time also counts
# the time other processes held the core. Both are reported.
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}


def _time_per_call_ms(fn, reps: int, clock=time.process_time) -> float:
    rounds = []
    for _ in range(5):  # median of 5 rounds, each the mean over reps
        t0 = clock()
        for _ in range(reps):
            fn()
        rounds.append((clock() - t0) / reps * 1e3)
    return statistics.median(rounds)


def bench_parse(reps: int, clock) -> dict:
    out = {}
    for name, (fn, text) in ANSWERS.items():
        if fn in (parse_detections, parse_point):
            out[name] = _time_per_call_ms(lambda fn=fn, text=text: fn(text, 640, 480), reps, clock)
        else:
            out[name] = _time_per_call_ms(lambda fn=fn, text=text: fn(text), reps, clock)
    if FIXTURE.exists():
        text = FIXTURE.read_text()
        out["qwen3vl_fixture_27_boxes"] = _time_per_call_ms(lambda: parse_detections(text, 640, 479), reps, clock)
    return {k: round(v, 4) for k, v in out.items()}


def bench_sim(frames: int, clock, seed: int = 3) -> dict:
    world = World(generate_house(seed), BODIES["habitat"], Pose2D(0, 0, 0), seed=0)
    rng = np.random.default_rng(0)
    vlm = SimulatedVLM(world.truth, "default", seed=0)
    times: dict[str, list[float]] = {k: [] for k in ("detect", "verify_scene", "verify_instance",
                                                      "propose_waypoint", "relations")}
    objects = world.scene.objects
    for _ in range(frames):
        x, y = world.sample_navigable(rng)
        world.pose = Pose2D(x, y, float(rng.uniform(-math.pi, math.pi)))
        obs = world.observe()  # render + register: not timed
        target = objects[int(rng.integers(len(objects)))]
        profile = TargetProfile(target.category, {"color": target.color})

        def timed(name, fn):
            t0 = clock()
            r = fn()
            times[name].append((clock() - t0) * 1e3)
            return r

        dets, _ = timed("detect", lambda: vlm.detect(obs.rgb, profile))  # noqa: B023
        timed("verify_scene", lambda: vlm.verify_scene(obs.rgb, profile))  # noqa: B023
        box = dets[0].box if dets else (200.0, 150.0, 400.0, 350.0)
        crop = crop_box(obs.rgb, box)
        timed("verify_instance", lambda: vlm.verify_instance(crop, profile))  # noqa: B023
        timed("propose_waypoint", lambda: vlm.propose_waypoint(obs.rgb, profile))  # noqa: B023
        nodes = [(SemanticNode(f"n{i}", "chair", (0, 0, 0)), b) for i, b in
                 enumerate([box, (0.0, 0.0, 320.0, 240.0), (320.0, 240.0, 640.0, 480.0)])]
        timed("relations", lambda: vlm.relations(obs.rgb, nodes))  # noqa: B023
    all_ms = [t for v in times.values() for t in v]
    return {
        "frames": frames,
        "median_ms_per_call": {k: round(statistics.median(v), 4) for k, v in times.items()},
        "p90_ms_per_call": {k: round(float(np.percentile(v, 90)), 4) for k, v in times.items()},
        "mean_ms_per_call_all": round(statistics.fmean(all_ms), 4),
        "max_ms": round(max(all_ms), 3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=2000, help="parses per timing round")
    ap.add_argument("--frames", type=int, default=60, help="rendered views for the simulated VLM")
    args = ap.parse_args()
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    report: dict = {"load_average_1min": round(os.getloadavg()[0], 2), "cpu_count": os.cpu_count()}
    for clock_name in ("cpu", "wall"):
        clock = CLOCKS[clock_name]
        parse_ms = bench_parse(args.reps, clock)
        sim = bench_sim(args.frames, clock)
        worst_parse = max(parse_ms.values())
        report[clock_name] = {
            "parse_ms_per_answer": parse_ms,
            "parse_ms_worst": worst_parse,
            "parse_meets_target_0.2ms": worst_parse < 0.2,
            "sim_vlm": sim,
            "sim_meets_target_2ms": sim["mean_ms_per_call_all"] < 2.0 and max(sim["median_ms_per_call"].values()) < 2.0,
        }
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
