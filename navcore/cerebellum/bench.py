"""Benchmark local planners on held-out maps: success, collisions, timeouts, time, latency.

Episodes: start/goal pairs 3-10 m apart along a geodesic path for this body
(Fast Marching on the map, obstacles inflated by half the body width). The
planner never sees the map: like in the navigator, it gets a sub-goal
``SUBGOAL_AHEAD`` metres along that global path, plus the lidar points, the
odometry pose and velocity. Episode k is the same for every planner (its own
seed), so planners are compared on identical start/goal pairs and people.
``step_latency_ms_*`` time ``planner.plan`` only (features + network or DWA
rollouts, plus the DRL planner's safety filter when it is on), not the
simulator's ray casting.

``teacher`` is a reference, not a planner a robot can run: the privileged
training teacher (:mod:`navcore.cerebellum.expert`), which reads the true map,
the geodesic distance to the goal and the people's motion. What it fails is
hard for any local planner with this body (e.g. a long body that cannot turn
where the path bends in a narrow corridor: planners drive forward only).
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from navcore.cerebellum.curriculum import STAGES
from navcore.cerebellum.dwa import DWAConfig
from navcore.cerebellum.env import EpisodeConfig, EpisodeSpec, NavEnv
from navcore.cerebellum.maps import (
    MAP_RES,
    MAP_SIZE_CELLS,
    GridMap,
    MapError,
    load_rosmap,
    procedural_map,
)
from navcore.cerebellum.planner import PlannerConfig, make_planner
from navcore.cerebellum.shield import ShieldConfig
from navcore.cerebellum.world import DT
from navcore.embodiment import Embodiment, parse_body
from navcore.types import Observation, Pose2D

BENCH_SALT = 90_210  # procedural:A:B maps are SeedSequence([BENCH_SALT, seed]): never a training map
BENCH_STAGE = len(STAGES) - 1  # benchmark maps are as cluttered and narrow as the last curriculum stage
SUBGOAL_AHEAD = 2.5  # m along the global path, the middle of training's 1.5-3.5 m
BATCH = 16  # episodes simulated side by side (the planners still run one robot at a time)


class BenchError(ValueError):
    """Bad benchmark arguments (planner, maps) or a map this body cannot use."""


def parse_maps(spec: str, body: Embodiment) -> list[GridMap]:
    kind, _, rest = spec.partition(":")
    if kind == "procedural":
        try:
            a, b = (int(x) for x in rest.split(":"))
        except ValueError:
            raise BenchError(f"bad --maps {spec!r}: use procedural:A:B (seeds A..B-1), e.g. procedural:0:20") from None
        if a < 0 or b <= a:
            raise BenchError(f"bad --maps {spec!r}: need 0 <= A < B")
        out = []
        for s in range(a, b):
            g = procedural_map(np.random.default_rng([BENCH_SALT, s]), STAGES[BENCH_STAGE], body.width,
                               n=MAP_SIZE_CELLS, res=MAP_RES)
            g.name = f"procedural:{s}:{g.name}"
            out.append(g)
        return out
    if kind == "house":
        try:
            a, b = (int(x) for x in rest.split(":"))
        except ValueError:
            raise BenchError(f"bad --maps {spec!r}: use house:A:B (simulator house seeds A..B-1)") from None
        if a < 0 or b <= a:
            raise BenchError(f"bad --maps {spec!r}: need 0 <= A < B")
        return _houses(range(a, b))
    if kind == "rosmap":
        if not rest:
            raise BenchError(f"bad --maps {spec!r}: use rosmap:PATH.yaml")
        try:
            return [load_rosmap(Path(rest))]
        except MapError as exc:
            raise BenchError(str(exc)) from None
    raise BenchError(f"bad --maps {spec!r}: use procedural:A:B, house:A:B or rosmap:PATH.yaml")


def _houses(seeds: range) -> list[GridMap]:
    """The simulator's generated houses (navcore.sim.generate) rasterised at 0.05 m, padded to one shape."""
    from navcore.sim.generate import generate_house
    from navcore.sim.navgrid import build_occupancy

    grids = []
    for s in seeds:
        occ = build_occupancy(generate_house(s), MAP_RES)
        grids.append(GridMap(np.pad(occ.blocked, 4, constant_values=True), MAP_RES,
                             (occ.origin[0] - 4 * MAP_RES, occ.origin[1] - 4 * MAP_RES), name=f"house:{s}"))
    h = max(g.shape[0] for g in grids)
    w = max(g.shape[1] for g in grids)
    for g in grids:  # one batch holds one grid shape: pad with walls at the top and right
        g.occ = np.pad(g.occ, ((0, h - g.shape[0]), (0, w - g.shape[1])), constant_values=True)
    return grids


def _body_array(b: Embodiment) -> np.ndarray:
    return np.array([b.l_front, b.l_rear, b.width / 2, b.v_max, b.w_max, b.a_v_max, b.a_w_max])


def episode_rng(seed: int, k: int) -> np.random.Generator:
    """The generator that places bench episode ``k`` (its start and goal) for ``--seed``."""
    return np.random.default_rng([BENCH_SALT, seed, k])


def episode_spec(grids: list[GridMap], body: Embodiment, k: int, dynamic: bool) -> EpisodeSpec:
    """Bench episode ``k``'s map (map k; the next one when no start/goal pair fits there) and settings."""
    return EpisodeSpec(grids[k % len(grids)], _body_array(body), BENCH_STAGE, 0, dynamic, STAGES[BENCH_STAGE].people,
                       360.0, False, SUBGOAL_AHEAD, body.v_min, visible_subgoal=True)


def run_bench(planner: str, robot: str, maps: str, episodes: int, dynamic: bool = False,
              weights: Path | None = None, seed: int = 0, dwa: DWAConfig | None = None, shield: bool = True,
              crowd: bool | None = None) -> dict:
    if planner not in ("drl", "dwa", "straight", "teacher"):
        raise BenchError(f"unknown planner {planner!r}: use drl, dwa, straight or teacher")
    body = parse_body(robot)
    grids = parse_maps(maps, body)
    shape = grids[0].shape
    if planner == "drl":
        try:
            make_planner("drl", body, weights)
        except FileNotFoundError as exc:
            raise BenchError(str(exc)) from None
    n = min(BATCH, episodes)
    queue = list(range(episodes))
    current = [-1] * n
    attempts = [0] * n

    def next_rng(i: int) -> np.random.Generator:
        current[i] = queue.pop(0) if queue else -1
        attempts[i] = 0
        return episode_rng(seed, max(current[i], 0) + (episodes if current[i] < 0 else 0))

    def sampler(i: int, rng: np.random.Generator) -> EpisodeSpec:
        k = max(current[i], 0) + attempts[i]
        attempts[i] += 1
        return episode_spec(grids, body, k, dynamic)

    env = NavEnv(n, sampler, seed=seed, grid_shape=shape, res=grids[0].res, episode=EpisodeConfig(), noise=False)
    env.rng_for_reset = next_rng
    teacher = None
    if planner == "teacher":
        from navcore.cerebellum.expert import GeodesicExpert
        from navcore.cerebellum.features import action_to_velocity

        teacher = GeodesicExpert(shipped_teacher(weights))
    planners = [] if teacher else [make_planner(planner, body, weights, dwa, shield, crowd) for _ in range(n)]
    try:
        env.reset()
    except RuntimeError:
        raise BenchError(f"no start/goal pair 3-10 m apart fits a {body.name} body on {maps}") from None
    starts: dict[int, dict] = {}  # episode -> its map, start pose and goal, read when it begins

    def record_start(i: int) -> None:
        if current[i] >= 0:
            starts[current[i]] = {"map": env.specs[i].grid.name,
                                  "start": [round(float(v), 4) for v in env.world.pose[i]],
                                  "goal": [round(float(v), 4) for v in env.goal[i]]}

    for i in range(n):
        record_start(i)
    camera = body.camera()
    blank_rgb, blank_depth = np.zeros((1, 1, 3), np.uint8), np.zeros((1, 1), np.float32)
    results: dict[int, dict] = {}
    latencies: list[float] = []
    t_start, steps = time.perf_counter(), 0
    desired = np.zeros((n, 2))
    while len(results) < episodes:
        if teacher is not None:  # all robots at once, from the true map
            t0 = time.perf_counter()
            desired = action_to_velocity(teacher.act(env), env.world.limits)
            latencies.append((time.perf_counter() - t0) / n)
            desired[np.array(current) < 0] = 0.0
        for i in range(n if teacher is None else 0):
            if current[i] < 0:
                desired[i] = 0.0
                continue
            x, y, yaw = env.world.pose[i]
            obs = Observation(blank_rgb, blank_depth, Pose2D(float(x), float(y), float(yaw)), camera, steps * DT,
                              points=env.points_xy(i), velocity=(float(env.world.vel[i, 0]), float(env.world.vel[i, 1])))
            t0 = time.perf_counter()
            cmd = planners[i].plan(obs, env.subgoal[i])
            latencies.append(time.perf_counter() - t0)
            desired[i] = (0.0, 0.0) if cmd.stop else (cmd.v, cmd.w)
        ids_before = list(current)  # step_velocity resets finished envs onto their next episode
        try:
            _, _, _, _, _, outcomes = env.step_velocity(desired)
        except RuntimeError:
            raise BenchError(f"no start/goal pair 3-10 m apart fits a {body.name} body on {maps}") from None
        steps += 1
        for o in outcomes:
            k = ids_before[o.env]
            if planners:
                planners[o.env].reset()
            if k >= 0 and k not in results:
                results[k] = {"episode": k, "success": o.success, "collision": o.collision, "timeout": o.timeout,
                              "reached_1m": o.reached_1m,
                              "time_s": round(o.steps * DT, 2), "path_length": round(o.path_length, 3),
                              "geodesic": round(o.geodesic, 3), **starts.get(k, {})}
            record_start(o.env)  # the env is already on its next episode (or idle: current < 0)
    rows = [results[k] for k in sorted(results)]
    out = summarise(planner, body, maps, dynamic, rows, latencies, time.perf_counter() - t_start, weights, seed)
    if planner == "drl":
        out["shield"] = shield  # the footprint safety filter and stall recovery (navcore.cerebellum.shield)
        out["shield_interventions"] = int(sum(p.shield.interventions for p in planners if p.shield is not None))
        out["recoveries"] = int(sum(p.recoveries for p in planners))
        if shield:  # the settings that move these rows (files before the exact scan lack them)
            out["shield_config"] = asdict(ShieldConfig())
            out["planner_config"] = asdict(PlannerConfig())
    elif planner == "dwa":
        out["dwa_config"] = asdict(dwa or DWAConfig())
    if planners and planners[0].crowd is not None:  # the moving-obstacle guard (navcore.cerebellum.crowd)
        out["crowd"] = True
        out["crowd_config"] = asdict(planners[0].crowd.cfg)
        out["crowd_interventions"] = int(sum(p.crowd.interventions for p in planners))
    elif planner in ("drl", "dwa"):
        out["crowd"] = False
    return out


def shipped_teacher(weights: Path | None = None):
    """The teacher the weights were trained toward, from the ``card.json`` beside them (the shipped
    weights' card by default); the training defaults where a card or a field is missing."""
    import json
    from dataclasses import fields

    from navcore.cerebellum.planner import DEFAULT_WEIGHTS
    from navcore.cerebellum.train import TrainConfig, teacher_config

    card = (Path(weights) if weights else DEFAULT_WEIGHTS).parent / "card.json"
    saved = json.loads(card.read_text()).get("config", {}) if card.is_file() else {}
    keys = {f.name for f in fields(TrainConfig) if f.name.startswith("teacher_")}
    return teacher_config(TrainConfig(**{k: v for k, v in saved.items() if k in keys}))


def summarise(planner: str, body: Embodiment, maps: str, dynamic: bool, rows: list[dict], latencies: list[float],
              wall: float, weights: Path | None, seed: int) -> dict:
    ok = [r for r in rows if r["success"]]
    lat = np.array(latencies) * 1000.0
    mean = lambda xs: round(float(np.mean(xs)), 3) if xs else None  # noqa: E731
    spl = [r["geodesic"] / max(r["path_length"], r["geodesic"]) if r["success"] else 0.0 for r in rows]
    wpath = None
    if planner == "drl":
        from navcore.cerebellum.planner import DEFAULT_WEIGHTS, weights_sha256

        wp = Path(weights) if weights else DEFAULT_WEIGHTS
        wpath = {"path": wp.name, "sha256": weights_sha256(wp)}
    return {
        "planner": planner,
        "robot": body.name,
        "body": {k: v for k, v in asdict(body).items()
                 if k in ("l_front", "l_rear", "width", "v_max", "w_max", "a_v_max", "a_w_max", "v_min")},
        "maps": maps,
        "dynamic": dynamic,
        "episodes": len(rows),
        "success_rate": round(float(np.mean([r["success"] for r in rows])), 3),
        "collision_rate": round(float(np.mean([r["collision"] for r in rows])), 3),
        "timeout_rate": round(float(np.mean([r["timeout"] for r in rows])), 3),
        # the paper's success distance: within 1 m of the goal before any collision
        "success_rate_1m": round(float(np.mean([r["reached_1m"] for r in rows])), 3),
        "mean_time_to_goal_s": mean([r["time_s"] for r in ok]),
        "mean_path_length": mean([r["path_length"] for r in ok]),
        "mean_geodesic": mean([r["geodesic"] for r in rows]),
        "spl": round(float(np.mean(spl)), 3),
        "step_latency_ms_p50": round(float(np.percentile(lat, 50)), 4) if len(lat) else None,
        "step_latency_ms_p99": round(float(np.percentile(lat, 99)), 4) if len(lat) else None,
        "planner_calls": int(len(lat)),
        "wall_s": round(wall, 1),
        "seed": seed,
        "subgoal_ahead_m": SUBGOAL_AHEAD,
        # the path to the goal re-descended from the robot every step (EpisodeConfig.replan_subgoal); result
        # files without this field followed the start's path by nearest point
        "subgoal_replan": EpisodeConfig().replan_subgoal,
        # ... on a field that keeps off walls (EpisodeConfig.route_weight, maps.route_field); result files
        # without these fields descended the plain geodesic (route_weight 0)
        "subgoal_route_weight": EpisodeConfig().route_weight,
        "subgoal_route_reach_m": EpisodeConfig().route_reach,
        "weights": wpath,
        "episode_results": rows,
    }
