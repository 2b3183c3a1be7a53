"""Tune the DWA baseline's weights on validation maps (procedural seeds 1000-1009, never benchmarked).

Prints one JSON object: every configuration tried and its success / collision /
time per robot, and the best one by mean success (ties: fewer collisions,
then shorter time). Run: ``nice .venv/bin/python benchmarks/tune_dwa.py [EPISODES] [--safety]``.

``--safety`` runs the pass made when the training world's scan became exact
(it had read walls 0-5 cm short, which padded every clearance): the tuned
weights at a minimum clearance of 1.5, 2 and 3 cm, on all five benchmark
bodies (results in ``benchmarks/results/dwa_tuning_exact_scan.json``); run again after the scan stopped
reading short beside corners a beam only grazes, with the same choice
(``benchmarks/results/dwa_tuning_corner_scan.json``).
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict, replace

import numpy as np

from navcore.cerebellum.bench import run_bench
from navcore.cerebellum.dwa import DWAConfig

MAPS = "procedural:1000:1010"
ARGS = [a for a in sys.argv[1:] if not a.startswith("--")]
SAFETY_PASS = "--safety" in sys.argv[1:]
ROBOTS = ("g1", "go2", "wheeled", "0.5x0.7", "1.2x0.8") if SAFETY_PASS else ("go2", "0.9x0.6")
EPISODES = int(ARGS[0]) if ARGS else 10


def main() -> None:
    rows = []
    # a first pass (8 configs, stopped for CPU time) found safety 0.03 m clearly better than 0.06 m
    # (0.85 vs 0.60 success at no collisions); this pass varies the weights at 0.03 m
    grid = [(0.2, 0.1, 0.03), (0.6, 0.1, 0.03), (0.2, 0.4, 0.03)]
    if SAFETY_PASS:
        grid = [(0.6, 0.1, 0.015), (0.6, 0.1, 0.02), (0.6, 0.1, 0.03)]
    for w_clear, w_head, safety in grid:
        cfg = replace(DWAConfig(), w_clearance=w_clear, w_heading=w_head, safety=safety)
        res = {r: run_bench("dwa", r, MAPS, EPISODES, seed=11, dwa=cfg) for r in ROBOTS}
        row = {"config": {"w_clearance": w_clear, "w_heading": w_head, "safety": safety},
               "success": float(np.mean([v["success_rate"] for v in res.values()])),
               "collision": float(np.mean([v["collision_rate"] for v in res.values()])),
               "time_s": float(np.mean([v["mean_time_to_goal_s"] or 99.0 for v in res.values()])),
               "per_robot": {r: {k: v[k] for k in ("success_rate", "collision_rate", "timeout_rate", "mean_time_to_goal_s")}
                             for r, v in res.items()}}
        rows.append(row)
        print(json.dumps(row), file=sys.stderr, flush=True)
    best = max(rows, key=lambda r: (r["success"], -r["collision"], -r["time_s"]))
    print(json.dumps({"maps": MAPS, "robots": ROBOTS, "episodes": EPISODES, "default": asdict(DWAConfig()),
                      "rows": rows, "best": best}, indent=2))


if __name__ == "__main__":
    main()
