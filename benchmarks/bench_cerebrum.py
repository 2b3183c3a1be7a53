"""Per-step cost of the cerebrum's geometry at 640 x 480, one core; prints JSON.

Records the observations of a real mission in the embedded simulator (perfect
simulated VLM, so the trajectory explores), then replays them through a fresh
spatial layer and times, per step: the BEV update, frontier extraction with
FMM utilities (robot distance field + segments + J), and the FMM follower's
plan. Rendering and VLM time are excluded. It also measures how much running
the FMM on a 2x downsampled grid (10 cm) would change the chosen frontier,
and what a velocity planner's sub-goal costs per step (``FMMFollower.subgoal``,
the BEV map changing every step) on the plain geodesic and on the route that
keeps off walls (``PlannerConfig.route_weight``), in the same run.

    .venv/bin/python benchmarks/bench_cerebrum.py [--seed 3] [--steps 150]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402

cv2.setNumThreads(1)

from navcore.cerebrum.config import CerebrumConfig  # noqa: E402
from navcore.cerebrum.spatial import SpatialLayer  # noqa: E402
from navcore.embodiment import PRESETS  # noqa: E402
from navcore.events import EventBus  # noqa: E402
from navcore.planners import FMMFollower  # noqa: E402
from navcore.simrun import SimMission  # noqa: E402
from navcore.types import Goal  # noqa: E402


class Recorder:
    def __init__(self, robot):
        self.robot = robot
        self.frames = []

    @property
    def embodiment(self):
        return self.robot.embodiment

    def observe(self):
        obs = self.robot.observe()
        self.frames.append(obs)
        return obs

    def act(self, cmd):
        return self.robot.act(cmd)


def pct(xs, q):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--steps", type=int, default=150)
    args = ap.parse_args()

    mission = SimMission(Goal("category", category="teddy bear"), scene_seed=args.seed, vlm="sim", vlm_preset="perfect",
                         max_steps=args.steps, seed=1, publish_maps=False, publish_images=False)
    rec = Recorder(mission.robot)
    mission.robot = rec
    nav = mission.navigator()
    nav.robot = rec
    nav.run(mission.goal, EventBus())
    frames = rec.frames[: args.steps]

    cfg = CerebrumConfig()
    body = PRESETS["habitat"]
    spatial = SpatialLayer(cfg, body, frames[0].pose)
    coarse = SpatialLayer(replace(cfg, frontier=replace(cfg.frontier, fmm_cell=0.10)), body, frames[0].pose)
    planner = FMMFollower(body, cfg.planner)
    # the sub-goal of a velocity planner (1.5 m on, as SubgoalPlanner asks), on the geodesic and on the route
    sub_planners = {"geodesic": FMMFollower(body, replace(cfg.planner, route_weight=0.0)),
                    "route": FMMFollower(body, cfg.planner)}
    sub_ms: dict[str, list[float]] = {k: [] for k in sub_planners}
    bev_ms, fr_ms, plan_ms, fr_coarse_ms, choice_shift = [], [], [], [], []
    for obs in frames:
        t = time.perf_counter()
        spatial.update(obs)
        bev_ms.append((time.perf_counter() - t) * 1e3)
        coarse.update(obs)
        t = time.perf_counter()
        fr = spatial.compute_frontiers()
        fr_ms.append((time.perf_counter() - t) * 1e3)
        t = time.perf_counter()
        frc = coarse.compute_frontiers()
        fr_coarse_ms.append((time.perf_counter() - t) * 1e3)
        if fr and frc:
            choice_shift.append(math.hypot(fr[0].x - frc[0].x, fr[0].y - frc[0].y))
        if fr:
            t = time.perf_counter()
            planner.plan(obs, (fr[0].x, fr[0].y), spatial.bev)
            plan_ms.append((time.perf_counter() - t) * 1e3)
            for name, p in sub_planners.items():
                t = time.perf_counter()
                p.subgoal(obs, (fr[0].x, fr[0].y), spatial.bev, 1.5)
                sub_ms[name].append((time.perf_counter() - t) * 1e3)

    h, w = frames[0].depth.shape
    out = {
        "image": f"{w}x{h}",
        "steps": len(frames),
        "map_cells": list(spatial.bev.shape),
        "explored_m2": round(spatial.bev.explored_m2(), 1),
        "bev_update_ms_median": round(statistics.median(bev_ms), 2),
        "bev_update_ms_p90": round(pct(bev_ms, 0.9), 2),
        "frontiers_fmm_ms_median": round(statistics.median(fr_ms), 2),
        "frontiers_fmm_ms_p90": round(pct(fr_ms, 0.9), 2),
        "frontiers_fmm_10cm_ms_median": round(statistics.median(fr_coarse_ms), 2),
        "planner_step_ms_median": round(statistics.median(plan_ms), 2) if plan_ms else None,
        "subgoal_step_ms_median": {k: round(statistics.median(v), 2) if v else None for k, v in sub_ms.items()},
        "subgoal_step_ms_p90": {k: round(pct(v, 0.9), 2) if v else None for k, v in sub_ms.items()},
        "chosen_frontier_shift_at_10cm_m_median": round(statistics.median(choice_shift), 3) if choice_shift else None,
        "chosen_frontier_same_at_10cm_share": round(sum(d < 0.3 for d in choice_shift) / len(choice_shift), 3) if choice_shift else None,
        "targets_ms": {"bev_update": 10, "frontiers_fmm": 30},
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
