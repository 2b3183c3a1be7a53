"""Which benchmark episodes can a forward-driving rectangle solve at all? Feasibility of the bench cells.

Re-creates episode k of ``fsunav cerebellum bench`` exactly as ``run_bench``
samples it (the same seeds, map order and ``NavEnv._place``; static episodes:
people are placed after the start and goal, so those are the same in the
dynamic cells), decides with :mod:`navcore.cerebellum.feasibility` whether the
body can bring its drive centre within the success radius of the goal driving
forward only and also with reversing, and prints JSON: per cell the number of
episodes, how many are feasible each way, and, for every planner whose bench
JSON is on disk (``benchmarks/results/cerebellum/<planner>_<robot>_static_<maps>.json``,
joined by episode index), its success rate and its success on the feasible
episodes. A row joins only if it is the re-created episode: the same geodesic
length, and the same map, start and goal where the row names them (rows from
the current bench do); others are listed in ``other_episodes`` and left out. For every forward-feasible episode one lattice motion is
replayed in the simulator's contact test (``path_clearance_min`` > 0: the motion
really is collision free). ``contradictions`` lists episodes a planner solved that the
checker calls infeasible (there should be none: the checker would be too
conservative there).

    .venv/bin/python benchmarks/cerebellum_feasibility.py --robot 1.2x0.8 --maps procedural:0:20 --episodes 30
    .venv/bin/python benchmarks/cerebellum_feasibility.py --robot go2,wheeled --episodes 30 --per-episode
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
from cerebellum_table import ROBOTS, cell_path  # noqa: E402

from navcore.cerebellum.bench import episode_rng, episode_spec, parse_maps  # noqa: E402
from navcore.cerebellum.env import EpisodeConfig, EpisodeSpec, NavEnv  # noqa: E402
from navcore.cerebellum.feasibility import cspace_free, default_inflate, feasibility, path_clearance  # noqa: E402
from navcore.embodiment import parse_body  # noqa: E402

PLANNERS = ("drl", "drl-raw", "dwa", "teacher", "straight")


def bench_episodes(robot: str, maps: str, episodes: int, seed: int = 0) -> list[dict]:
    """Episode k = 0..episodes-1 of ``run_bench(robot=robot, maps=maps, seed=seed)``: its map, start, goal."""
    body = parse_body(robot)
    grids = parse_maps(maps, body)
    state = {"k": 0, "attempts": 0}

    def rng_for_reset(i: int) -> np.random.Generator:  # as run_bench's, for one queued episode
        state["attempts"] = 0
        return episode_rng(seed, state["k"])

    def sampler(i: int, rng: np.random.Generator) -> EpisodeSpec:
        k = state["k"] + state["attempts"]
        state["attempts"] += 1
        return episode_spec(grids, body, k, False)

    env = NavEnv(1, sampler, seed=seed, grid_shape=grids[0].shape, res=grids[0].res, episode=EpisodeConfig(),
                 noise=False)
    env.rng_for_reset = rng_for_reset
    out = []
    for k in range(episodes):
        state["k"] = k
        env._reset_one(0)
        out.append({"episode": k, "grid": env.specs[0].grid, "map": env.specs[0].grid.name,
                    "start": [float(v) for v in env.world.pose[0]], "goal": [float(v) for v in env.goal[0]],
                    "geodesic": float(env.geodesic[0])})
    return out


def load_cell(planner: str, robot: str, maps: str) -> dict | None:
    path = cell_path(planner, robot, False, maps)
    return json.loads(path.read_text()) if path.is_file() else None


def analyse(robot: str, maps: str, episodes: int, seed: int, margin: float, n_headings: int,
            per_episode: bool, inflate: float | None = None) -> dict:
    body = parse_body(robot)
    b = (body.l_front, body.l_rear, body.width / 2)
    goal_radius = EpisodeConfig().goal_tolerance
    eps = bench_episodes(robot, maps, episodes, seed)
    res = eps[0]["grid"].res
    grow = (default_inflate(b, res, n_headings) if inflate is None else inflate) + margin
    masks: dict[int, np.ndarray] = {}  # one configuration-space mask per map, shared by its episodes
    rows, times = [], []
    for e in eps:
        g = e["grid"]
        if id(g) not in masks:
            masks[id(g)] = cspace_free(g, b, n_headings, grow)
        row = {"episode": e["episode"], "map": e["map"], "start": [round(v, 4) for v in e["start"]],
               "goal": [round(v, 4) for v in e["goal"]], "geodesic": round(e["geodesic"], 3)}
        for name, rev in (("forward", False), ("reverse", True)):
            t0 = time.perf_counter()
            r = feasibility(g, b, e["start"], e["goal"], goal_radius, margin, rev, n_headings, inflate,
                            free=masks[id(g)])
            times.append(time.perf_counter() - t0)
            row[name] = r.feasible
            if name == "forward":
                row["start_free"] = r.start_free
                if r.feasible:  # replay one lattice motion in the simulator's own contact test
                    r = feasibility(g, b, e["start"], e["goal"], goal_radius, margin, rev, n_headings, inflate,
                                    return_path=True, free=masks[id(g)])
                    row["path_clearance"] = round(path_clearance(g, b, r.path, start=e["start"]), 4)
                    row["path_poses"] = len(r.path)
        rows.append(row)
    fwd = {r["episode"] for r in rows if r["forward"]}
    rev = {r["episode"] for r in rows if r["reverse"]}
    cell: dict = {"robot": robot, "maps": maps, "seed": seed, "episodes": len(rows),
                  "feasible_forward": len(fwd), "feasible_reverse": len(rev),
                  "infeasible_forward_episodes": sorted(set(range(len(rows))) - fwd),
                  # the forward-feasible episodes' lattice motions, replayed: the least clearance the simulator sees
                  # (> 0: a collision-free motion exists, the "feasible" is not an artefact of the lattice)
                  "path_clearance_min": min((r["path_clearance"] for r in rows if r["forward"]), default=None),
                  "paths_in_contact": sum(1 for r in rows if r["forward"] and r["path_clearance"] <= 0.0),
                  "inflate_m": round(grow, 4), "check_ms_mean": round(1000 * float(np.mean(times)), 1),
                  "check_ms_max": round(1000 * float(np.max(times)), 1), "planners": {}}
    for p in PLANNERS:
        d = load_cell(p, robot, maps)
        if d is None or d.get("seed", 0) != seed or d.get("maps") != maps:
            continue
        res_rows = {r["episode"]: r for r in d["episode_results"] if r["episode"] < len(rows)}
        # the same episode? its geodesic length, and its map, start and goal where the row names them; a cell
        # written by an older bench may hold other episodes for some k: those are left out of the join
        other = sorted(k for k, r in res_rows.items()
                       if abs(r["geodesic"] - rows[k]["geodesic"]) > 2e-3
                       or "start" in r and (r["map"] != rows[k]["map"]
                                            or not np.allclose(r["start"], rows[k]["start"], atol=1e-3)
                                            or not np.allclose(r["goal"], rows[k]["goal"], atol=1e-3)))
        res_rows = {k: r for k, r in res_rows.items() if k not in other}
        ok = {k for k, r in res_rows.items() if r["success"]}
        on_f = [k for k in sorted(fwd) if k in res_rows]
        cell["planners"][p] = {
            "episodes": len(res_rows),  # joined
            "success_rate_cell": d["success_rate"],  # as the cell reports it, over all its episodes
            "success_rate": round(len(ok) / len(res_rows), 3) if res_rows else None,  # over the joined ones
            "success_on_feasible_forward": round(len(ok & fwd) / len(on_f), 3) if on_f else None,
            "successes_on_feasible_forward": f"{len(ok & fwd)}/{len(on_f)}",
            "contradictions": sorted(ok - fwd),  # solved, yet called infeasible
            "other_episodes": other,  # not the re-created episode k (left out)
        }
    if per_episode:
        cell["episode_rows"] = rows
    return cell


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default=",".join(ROBOTS), help="comma-separated bodies (parse_body specs)")
    ap.add_argument("--maps", default="procedural:0:20")
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--margin", type=float, default=0.0, help="m of clearance on top of the lattice's inflation")
    ap.add_argument("--inflate", type=float, default=None,
                    help="m the lattice grows the body by (default: half a cell + the 5 deg turn's sweep)")
    ap.add_argument("--headings", type=int, default=72)
    ap.add_argument("--per-episode", action="store_true", help="also print every episode's start, goal and verdicts")
    args = ap.parse_args()
    cells = [analyse(r.strip(), args.maps, args.episodes, args.seed, args.margin, args.headings, args.per_episode,
                     args.inflate) for r in args.robot.split(",") if r.strip()]
    print(json.dumps({"maps": args.maps, "episodes": args.episodes, "cells": cells}, indent=1))


if __name__ == "__main__":
    main()
