"""Per-step planner compute of the cerebellum (features + network) and of DWA, one thread.

Scans come from the training world (a cluttered held-out map with people
walking, 180-beam lidar, a robot driving at random), with the robot's pose
and the time, so that the moving-obstacle guard tracks as it does on a robot;
720-beam scans are the same scene at 4x the density. Timed: ``planner.plan``
only, as in ``fsunav cerebellum bench``. Prints one JSON object.

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/bench_cerebellum.py [--weights PATH] [--calls N]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from navcore.cerebellum.curriculum import STAGES, BodyRange, Curriculum  # noqa: E402
from navcore.cerebellum.env import NavEnv, stage_sampler  # noqa: E402
from navcore.cerebellum.planner import DEFAULT_WEIGHTS, DRLPlanner, DWAPlanner  # noqa: E402
from navcore.cerebellum.world import ScanSpec  # noqa: E402
from navcore.embodiment import PRESETS  # noqa: E402
from navcore.types import CameraIntrinsics, CameraSpec, Observation, Pose2D  # noqa: E402


def scans(beams: int, n: int, seed: int = 5) -> list[tuple[np.ndarray, np.ndarray, tuple[float, float, float]]]:
    env = NavEnv(1, stage_sampler(Curriculum(), STAGES, BodyRange(), 1.0, fixed_stage=len(STAGES) - 1), seed=seed,
                 scan=ScanSpec(beams=beams), noise=False)
    env.reset()
    out, rng = [], np.random.default_rng(seed)
    for _ in range(n):
        pose = tuple(float(v) for v in env.world.pose[0])
        out.append((env.points_xy(0), np.asarray(env.subgoal[0], dtype=np.float64), pose))
        env.step(rng.uniform(-1, 1, (1, 2)))
    return out


def time_planner(planner, samples, calls: int) -> dict:
    cam = CameraSpec(CameraIntrinsics.from_hfov(8, 8, 79.0))
    blank, depth = np.zeros((8, 8, 3), np.uint8), np.zeros((8, 8), np.float32)
    obs = [Observation(blank, depth, Pose2D(*pose), cam, 0.1 * k, points=p, velocity=(0.3, 0.1))
           for k, (p, _, pose) in enumerate(samples)]
    goals = [tuple(g) for _, g, _ in samples]
    t = []
    for k in range(calls + 20):  # the scans in their order (a new pass starts the tracks afresh); 20 warm-up calls
        i = k % len(obs)
        if i == 0:
            planner.reset()
        t0 = time.perf_counter()
        planner.plan(obs[i], goals[i])
        if k >= 20:
            t.append(time.perf_counter() - t0)
    ms = np.array(t) * 1e3
    return {"calls": calls, "p50_ms": round(float(np.median(ms)), 4), "p99_ms": round(float(np.percentile(ms, 99)), 4),
            "mean_ms": round(float(ms.mean()), 4), "points_mean": float(np.mean([len(p) for p, _, _ in samples]))}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--weights", default=str(DEFAULT_WEIGHTS))
    ap.add_argument("--calls", type=int, default=2000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    body = PRESETS["go2"]
    result = {"what": "planner.plan per call (drl_raw: features + network; drl_shield: plus the safety filter and "
                      "recovery; drl: plus the moving-obstacle guard, the shipped planner; dwa: rollouts), one thread, go2 body",
              "machine": platform.processor() or platform.machine(), "target_drl_p50_ms": 0.5, "runs": {}}
    for beams in (180, 720):
        samples = scans(beams, 200)
        # the figure is the policy's compute (features + network): drl_raw; drl_shield adds the safety
        # filter, drl the moving-obstacle guard too (what the bench and the navigator run)
        result["runs"][f"drl_raw_{beams}beams"] = time_planner(DRLPlanner(body, args.weights, shield=False), samples, args.calls)
        result["runs"][f"drl_shield_{beams}beams"] = time_planner(DRLPlanner(body, args.weights, crowd=None), samples, args.calls)
        result["runs"][f"drl_{beams}beams"] = time_planner(DRLPlanner(body, args.weights), samples, args.calls)
        result["runs"][f"dwa_{beams}beams"] = time_planner(DWAPlanner(body), samples, max(200, args.calls // 10))
    result["drl_meets_target"] = result["runs"]["drl_raw_180beams"]["p50_ms"] <= 0.5
    result["drl_with_filter_within_target"] = result["runs"]["drl_180beams"]["p50_ms"] <= 0.5
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
