"""Paired time-to-goal: two planners on the episodes both of them finished, from the benchmark cells on disk.

``mean_time_to_goal_s`` in a cell averages that planner's own successes, so a
planner that also finishes the hard episodes looks slower than it is. This
compares each body's DRL planner with DWA on the same episodes (the benchmark
gives every planner identical start/goal pairs and people) and prints JSON.
With the ``teacher`` cells on disk it also gives each planner's success on the
episodes the privileged teacher finished (those known to be solvable by a
forward-driving body of that shape).

Time-to-goal here is heavy-tailed (a typical episode is within 20 % of the
other planner, one with a stall and a recovery can take two to four times as
long), so one 30-episode cell cannot resolve a 5 % difference. Each row also
gives the median of the per-episode time ratios and paired bootstrap 95 %
intervals (episodes resampled with replacement, a fixed seed): of the ratio of
mean times and of the success-rate difference a - b. Several map sets given
together (``--maps procedural-100-200,procedural-200-400``) are pooled, their
episodes told apart by set.

    .venv/bin/python benchmarks/cerebellum_paired.py [--a drl] [--b dwa] [--maps procedural-0-20[,TAG...]]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
from cerebellum_table import OUT, ROBOTS  # noqa: E402

BOOTSTRAP = 10_000  # resamples per interval


def _resample(n: int) -> np.ndarray:
    """(BOOTSTRAP, n) episode indices drawn with replacement; the same draws for every run."""
    return np.random.default_rng(0).integers(0, n, (BOOTSTRAP, n))


def _interval(samples: np.ndarray) -> list[float]:
    return [round(float(np.percentile(samples, 2.5)), 3), round(float(np.percentile(samples, 97.5)), 3)]


def _cells(planner: str, robot: str, obstacles: str, maps: str) -> dict | None:
    """Episode results of one planner's cells, keyed (maps tag, episode); None if a cell is missing.
    ``maps`` is one tag or several joined by commas (their episodes pooled)."""
    out: dict = {}
    for tag in maps.split(","):
        p = OUT / f"{planner}_{robot}_{obstacles}_{tag}.json"
        if not p.is_file():
            return None
        out.update({(tag, r["episode"]): r for r in json.loads(p.read_text())["episode_results"]})
    return out


def paired(a: str, b: str, robot: str, obstacles: str, maps: str) -> dict | None:
    ra, rb = _cells(a, robot, obstacles, maps), _cells(b, robot, obstacles, maps)
    if ra is None or rb is None:
        return None
    both = sorted(k for k in ra if k in rb and ra[k]["success"] and rb[k]["success"])
    row: dict = {"robot": robot, "obstacles": obstacles, "maps": maps, "both_succeeded": len(both)}
    if both:
        for name, r in ((a, ra), (b, rb)):
            row[f"{name}_time_s"] = round(statistics.mean(r[k]["time_s"] for k in both), 2)
            row[f"{name}_path_m"] = round(statistics.mean(r[k]["path_length"] for k in both), 2)
        row["time_ratio"] = round(row[f"{a}_time_s"] / row[f"{b}_time_s"], 3)
        ta = np.array([ra[k]["time_s"] for k in both])
        tb = np.array([rb[k]["time_s"] for k in both])
        row["time_ratio_median"] = round(float(np.median(ta / tb)), 3)
        idx = _resample(len(both))
        row["time_ratio_ci95"] = _interval(ta[idx].mean(axis=1) / tb[idx].mean(axis=1))
    common = sorted(k for k in ra if k in rb)
    if common:
        sa = np.array([float(ra[k]["success"]) for k in common])
        sb = np.array([float(rb[k]["success"]) for k in common])
        row["episodes"] = len(common)
        row["success_diff"] = round(float(sa.mean() - sb.mean()), 3)
        idx = _resample(len(common))
        row["success_diff_ci95"] = _interval(sa[idx].mean(axis=1) - sb[idx].mean(axis=1))
    rt = _cells("teacher", robot, obstacles, maps)
    if rt is not None:
        solved = [k for k, r in rt.items() if r["success"]]
        row["teacher_solved"] = len(solved)
        for name, r in ((a, ra), (b, rb)):
            row[f"{name}_success_where_teacher_succeeded"] = (
                round(sum(r[k]["success"] for k in solved if k in r) / len(solved), 3) if solved else None)
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", default="drl")
    ap.add_argument("--b", default="dwa")
    ap.add_argument("--maps", default="procedural-0-20",
                    help="the maps tag of the cell files; several joined by commas are pooled")
    args = ap.parse_args()
    rows = [r for robot in ROBOTS for obstacles in ("static", "dynamic")
            if (r := paired(args.a, args.b, robot, obstacles, args.maps)) is not None]
    print(json.dumps({"a": args.a, "b": args.b, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
