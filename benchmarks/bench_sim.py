"""Simulator speed: render time, world step time, lidar, observe, episode generation. Prints JSON.

    .venv/bin/python benchmarks/bench_sim.py [--renders 40] [--steps 2000] [--houses 3]

Targets (issue 2): median render at 640x480 <= 50 ms on one core; a world step
without rendering < 1 ms. Everything runs single-threaded (open3d nthreads=1);
the load average is printed because on a shared machine it moves the numbers,
and render CPU time (time.process_time) is given beside wall time: with more
runnable processes than cores, wall time includes waiting for a core.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time

import numpy as np


def _ms(xs: list[float]) -> dict[str, float]:
    xs = sorted(xs)
    return {"median_ms": round(statistics.median(xs) * 1000, 3), "p90_ms": round(xs[int(0.9 * (len(xs) - 1))] * 1000, 3),
            "min_ms": round(xs[0] * 1000, 3), "n": len(xs)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--renders", type=int, default=40)
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--houses", type=int, default=3)
    args = ap.parse_args()

    import torch

    torch.set_num_threads(1)
    from navcore.embodiment import PRESETS
    from navcore.sim.episodes import TASKS, generate_episodes
    from navcore.sim.generate import generate_house
    from navcore.sim.render import RenderConfig, Renderer, camera_rotation
    from navcore.sim.world import World
    from navcore.types import DiscreteAction, Pose2D

    load_before = os.getloadavg()
    body = PRESETS["habitat"]
    cam = body.camera()
    rng = np.random.default_rng(0)

    # ---- rendering at 640x480 from random navigable poses in several houses
    render_t, render_cpu, exact_t, cast_t, build_t, tris, recast = [], [], [], [], [], [], []
    for seed in range(args.houses):
        scene = generate_house(seed)
        t = time.perf_counter()
        r = Renderer(scene)
        build_t.append(time.perf_counter() - t)
        exact = Renderer(scene, RenderConfig(adaptive=False))
        tris.append(len(r.soup.triangles))
        world = World(scene, body, Pose2D(0, 0, 0))
        poses = [Pose2D(*world.sample_navigable(rng), float(rng.uniform(-math.pi, math.pi))) for _ in range(max(1, args.renders // args.houses))]
        r.render(poses[0], cam)  # warm the per-camera ray cache
        exact.render(poses[0], cam)
        for pose in poses:  # the default (adaptive) renderer
            t, c = time.perf_counter(), time.process_time()
            r.render(pose, cam)
            render_t.append(time.perf_counter() - t)
            render_cpu.append(time.process_time() - c)
            recast.append(r.last_recast_fraction)
        for pose in poses:  # one ray per pixel, for comparison
            t = time.perf_counter()
            exact.render(pose, cam)
            exact_t.append(time.perf_counter() - t)
        rot, origin = camera_rotation(poses[0], cam)
        rays = exact.rays_for(exact._camera_rays(cam.intrinsics), None, rot, origin)
        for _ in poses:  # open3d's cast of all 307k rays alone
            t = time.perf_counter()
            exact.cast(rays)
            cast_t.append(time.perf_counter() - t)

    # ---- world steps without rendering
    scene = generate_house(1)
    w0 = World(scene, body, Pose2D(0, 0, 0))
    x, y = w0.sample_navigable(rng)
    w = World(scene, body, Pose2D(x, y, 0.0))
    acts = [DiscreteAction.MOVE_FORWARD, DiscreteAction.MOVE_FORWARD, DiscreteAction.TURN_LEFT, DiscreteAction.MOVE_FORWARD, DiscreteAction.TURN_RIGHT]
    disc = []
    for k in range(args.steps):
        t = time.perf_counter()
        w.step_discrete(acts[k % len(acts)])
        disc.append(time.perf_counter() - t)
    go2 = World(scene, PRESETS["go2"], Pose2D(x, y, 0.0))
    vel = []
    for k in range(args.steps):
        t = time.perf_counter()
        go2.step_velocity(0.5, 0.6 * math.sin(k / 15))
        vel.append(time.perf_counter() - t)
    lidar, observe = [], []
    for _ in range(200):
        t = time.perf_counter()
        w.lidar_scan()
        lidar.append(time.perf_counter() - t)
    for _ in range(10):
        t = time.perf_counter()
        w.observe()
        observe.append(time.perf_counter() - t)

    # ---- episode generation, per house and task
    gen = {}
    for task in TASKS:
        t = time.perf_counter()
        eps = generate_episodes(task, range(100, 100 + args.houses), 5, rng_seed=1)
        gen[task] = {"s_per_scene": round((time.perf_counter() - t) / args.houses, 3), "episodes": len(eps)}
    t = time.perf_counter()
    n_houses = 20  # houses range from 3 to 8 rooms: average over enough of them
    for s in range(n_houses):
        generate_house(200 + s)
    house_s = (time.perf_counter() - t) / n_houses

    render = _ms(render_t)
    step = _ms(disc)
    out = {
        "machine": {"cpu_count": os.cpu_count(), "python": platform.python_version(),
                    "loadavg_before": [round(v, 2) for v in load_before], "loadavg_after": [round(v, 2) for v in os.getloadavg()]},
        "render_640x480": {**render, "target_ms": 50.0, "meets_target": render["median_ms"] <= 50.0,
                           # CPU time of this process per frame: the one-core cost when other
                           # processes share the cores (wall time then includes waiting)
                           "cpu_time": _ms(render_cpu),
                           "rays_cast_fraction_median": round(statistics.median(recast), 3),
                           "one_ray_per_pixel": _ms(exact_t), "open3d_cast_307k_rays": _ms(cast_t),
                           "triangles_median": int(statistics.median(tris)),
                           "renderer_build": _ms(build_t)},
        "world_step_discrete": {**step, "target_ms": 1.0, "meets_target": step["median_ms"] < 1.0},
        "world_step_velocity_go2": _ms(vel),
        "lidar_scan_180": _ms(lidar),
        "observe_640x480": _ms(observe),
        "house_generation_s": round(house_s, 4),
        "episode_generation": gen,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
