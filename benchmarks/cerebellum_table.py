"""Run ``fsunav cerebellum bench`` for every robot x planner x static/dynamic and print the README table.

Each cell's JSON goes to ``benchmarks/results/cerebellum/<planner>_<robot>_<static|dynamic>_<maps>.json``
(the exact command is stored in it). Cells already on disk are reused unless
``--force``. Prints the markdown table on stdout.

    nice .venv/bin/python benchmarks/cerebellum_table.py --planners drl,drl-raw,dwa,straight --episodes 30

``drl`` is the shipped planner (policy + safety filter + stall recovery), ``drl-raw`` the policy alone.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "cerebellum"
# the presets, a short wide body and one larger than any preset (neither matches a preset)
ROBOTS = ("g1", "go2", "wheeled", "0.5x0.7", "1.2x0.8")


def cell_path(planner: str, robot: str, dynamic: bool, maps: str) -> Path:
    kind, _, rest = maps.partition(":")
    tag = f"rosmap-{Path(rest).stem}" if kind == "rosmap" else maps.replace(":", "-")
    return OUT / f"{planner}_{robot}_{'dynamic' if dynamic else 'static'}_{tag}.json"


def run_cell(planner: str, robot: str, dynamic: bool, maps: str, episodes: int, force: bool) -> dict:
    """``planner`` is drl (with its safety filter and moving-obstacle guard), drl-raw (the policy alone), dwa
    (classical), dwa-crowd (DWA with the same moving-obstacle guard) or straight."""
    path = cell_path(planner, robot, dynamic, maps)
    if path.is_file() and not force:
        return json.loads(path.read_text())
    base = {"drl-raw": "drl", "dwa-crowd": "dwa"}.get(planner, planner)
    cmd = ["fsunav", "cerebellum", "bench", "--planner", base, "--robot", robot, "--maps", maps,
           "--episodes", str(episodes), "--out", str(path.relative_to(ROOT))] + (["--dynamic"] if dynamic else []) \
        + (["--no-shield"] if planner == "drl-raw" else []) + (["--crowd"] if planner == "dwa-crowd" else [])
    OUT.mkdir(parents=True, exist_ok=True)
    subprocess.run([sys.executable, "-m", "app.cli", *cmd[1:]], cwd=ROOT, check=True)
    d = json.loads(path.read_text())
    d["command"] = " ".join(cmd)
    path.write_text(json.dumps(d, indent=2))
    return d


def fmt(d: dict) -> str:
    t = d["mean_time_to_goal_s"]
    name = d["planner"] + ("" if d.get("shield", True) else "-raw") + ("-crowd" if d["planner"] == "dwa" and d.get("crowd") else "")
    return (f"| {d['robot']} | {name} | {'dynamic' if d['dynamic'] else 'static'} | {d['episodes']} | "
            f"{d['success_rate']:.2f} | {d['collision_rate']:.2f} | {d['timeout_rate']:.2f} | "
            f"{'-' if d.get('success_rate_1m') is None else format(d['success_rate_1m'], '.2f')} | "
            f"{'-' if t is None else f'{t:.1f}'} | {d['spl']:.2f} | {d['step_latency_ms_p50']:.3f} | {d['step_latency_ms_p99']:.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--planners", default="drl,drl-raw,dwa,straight")
    ap.add_argument("--robots", default=",".join(ROBOTS))
    ap.add_argument("--maps", default="procedural:0:20")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--modes", default="static,dynamic")
    ap.add_argument("--force", action="store_true")
    ap.add_argument("--force-planners", default="", help="re-run only these planners' cells (e.g. drl,drl-raw)")
    args = ap.parse_args()
    rows = []
    for robot in args.robots.split(","):
        for mode in args.modes.split(","):
            for planner in args.planners.split(","):
                force = args.force or planner in args.force_planners.split(",")
                d = run_cell(planner, robot, mode == "dynamic", args.maps, args.episodes, force)
                rows.append(fmt(d))
                print(rows[-1], file=sys.stderr, flush=True)
    print("| robot | planner | obstacles | episodes | success | collision | timeout | within 1 m | time to goal (s) | SPL | step p50 (ms) | step p99 (ms) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
