"""The benchmark harness: run episodes through SimMission, aggregate the paper's table.

Every episode runs in the embedded simulator with the chosen VLM, ablation,
planner and body, is judged by :mod:`navcore.metrics`, and becomes one row.
``evaluate`` fans the episodes over a process pool (``workers``); results do
not depend on the worker count (each episode seeds its own VLM and world).

Summary fields (fractions 0-1): ``sr``, ``spl``, ``vlm_calls_per_episode``,
``collisions_per_episode``, ``mean_episode_seconds`` (wall time per episode on
this machine, VLM latency *not* waited for), ``wrong_object_stops`` (episodes
ending ``stopped_wrong_object``), ``failure_causes`` (counts), and the
``per_episode`` rows.
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from navcore.cerebrum.config import ABLATIONS

TASK_NAMES = {"objectnav": "ObjectNav", "iin": "InstanceImageNav", "textnav": "TextNav", "ovon": "OpenVocab"}


@dataclass(frozen=True)
class EvalOptions:
    task: str
    vlm: str = "sim"
    vlm_preset: str = "default"
    ablation: str = "none"
    planner: str = "fmm"
    robot: str = "habitat"
    max_steps: int | None = None  # None: the episode's own limit (500)
    vlm_options: dict[str, Any] = field(default_factory=dict)
    cooldown: tuple[int, int] | None = None  # (T_long, T_short) instead of the config's; None: the defaults

    def config(self):
        """The cerebrum configuration of this run: the ablation's, with the cooldown override if any."""
        from dataclasses import replace

        from navcore.cerebrum.config import CerebrumConfig

        cfg = CerebrumConfig.for_ablation(self.ablation)
        if self.cooldown is None:
            return cfg
        t_long, t_short = self.cooldown
        return replace(cfg, rule=replace(cfg.rule, t_long=int(t_long), t_short=int(t_short)))

    @property
    def label(self) -> str:
        """What results are grouped by: the ablation, plus the cooldown when it was overridden."""
        if self.cooldown is None:
            return self.ablation
        return f"{self.ablation}@cooldown={self.cooldown[0]}:{self.cooldown[1]}"


def run_episode(episode, opts: EvalOptions) -> dict[str, Any]:
    """One episode -> one result row (plain JSON types)."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from navcore.events import EventBus
    from navcore.simrun import SimMission
    from navcore.types import Goal

    t0 = time.perf_counter()
    scene = episode.scene()
    placeholder = Goal("category", category=episode.object_category or "object")
    mission = SimMission(
        placeholder, scene=scene, robot=opts.robot, planner=opts.planner, vlm=opts.vlm, vlm_preset=opts.vlm_preset,
        max_steps=opts.max_steps or episode.max_steps, seed=_episode_seed(episode.episode_id),
        target_instance_ids=list(episode.target_instance_ids), start=episode.start_pose,
        geodesic_distance=episode.geodesic_distance, ablation=opts.ablation, config=opts.config(),
        publish_maps=False, publish_images=False, vlm_options=opts.vlm_options,
    )
    mission.goal = episode.goal(mission.world).validate()  # iin: rendered and registered in this world
    result = mission.run(EventBus())
    out = mission.outcome
    return {
        "episode_id": episode.episode_id,
        "scene_id": episode.scene_id,
        "goal": episode.object_category or episode.goal_text or "(image)",
        "success": bool(result.success),
        "spl": round(result.spl, 4),
        "path_length": round(result.path_length, 3),
        "geodesic_distance": round(episode.geodesic_distance, 3),
        "distance_to_goal": None if result.distance_to_goal is None else round(result.distance_to_goal, 3),
        "steps": result.steps,
        "collisions": result.collisions,
        "vlm_calls": result.vlm_calls,
        "vlm_latency_s": round(result.vlm_latency_s, 3),
        "failure_cause": result.failure_cause,
        "end_reason": out.end_reason,
        "start_moved_m": round(mission.start_moved_m, 3),  # > 0: this body did not fit at the episode's start
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def _episode_seed(episode_id: str) -> int:
    import zlib

    return zlib.crc32(episode_id.encode()) & 0x7FFFFFFF


def planner_provenance(planner: str) -> dict[str, Any] | None:
    """What drove the robot, for the result file: ``drl`` the weights' sha256 and the planner's settings
    (its recovery included), ``dwa`` the DWA settings; None for the discrete ``fmm`` follower. A row can
    then be traced to the local planner that produced it (the closed-loop rows move with it)."""
    key = planner.strip().lower()
    if key not in ("drl", "dwa"):
        return None
    from navcore.cerebellum.crowd import CrowdConfig
    from navcore.cerebellum.dwa import DWAConfig
    from navcore.cerebellum.planner import DEFAULT_WEIGHTS, PlannerConfig, weights_sha256
    from navcore.cerebellum.shield import ShieldConfig

    if key == "dwa":  # the navigator's DWA is the classical one (no moving-obstacle guard)
        return {"dwa_config": asdict(DWAConfig()), "crowd": False}
    return {"weights": DEFAULT_WEIGHTS.name, "weights_sha256": weights_sha256(), "planner_config": asdict(PlannerConfig()),
            "shield_config": asdict(ShieldConfig()), "crowd": True, "crowd_config": asdict(CrowdConfig())}


def summarize(rows: Sequence[dict[str, Any]], opts: EvalOptions) -> dict[str, Any]:
    n = len(rows)

    def mean(key: str) -> float:
        return float(sum(float(r[key]) for r in rows) / n) if n else math.nan

    causes = Counter(r["failure_cause"] for r in rows if r["failure_cause"])
    return {
        "task": opts.task,
        "ablation": opts.ablation,
        "cooldown": list(opts.cooldown) if opts.cooldown is not None else None,
        "vlm": opts.vlm,
        "vlm_preset": opts.vlm_preset,
        "planner": opts.planner,
        "robot": opts.robot,
        "episodes": n,
        "sr": round(mean("success"), 4) if n else None,
        "spl": round(mean("spl"), 4) if n else None,
        "vlm_calls_per_episode": round(mean("vlm_calls"), 2) if n else None,
        "collisions_per_episode": round(mean("collisions"), 3) if n else None,
        "mean_episode_seconds": round(mean("wall_s"), 2) if n else None,
        "mean_steps": round(mean("steps"), 1) if n else None,
        "wrong_object_stops": causes.get("stopped_wrong_object", 0),
        "failure_causes": dict(sorted(causes.items())),
        "options": asdict(opts),
        "local_planner": planner_provenance(opts.planner),
        "per_episode": list(rows),
    }


def evaluate(
    episodes: Sequence,
    opts: EvalOptions,
    workers: int = 1,
    on_done: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Run all episodes (``workers`` processes; 1 = in this process) and summarize."""
    if opts.ablation not in ABLATIONS:
        raise ValueError(f"unknown ablation {opts.ablation!r}: use one of {', '.join(ABLATIONS)}")
    rows: list[dict[str, Any]] = []
    if workers <= 1:
        for ep in episodes:
            row = run_episode(ep, opts)
            rows.append(row)
            if on_done:
                on_done(row)
    else:
        with cf.ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_episode, ep, opts) for ep in episodes]
            for fut in cf.as_completed(futures):
                row = fut.result()
                rows.append(row)
                if on_done:
                    on_done(row)
        order = {ep.episode_id: i for i, ep in enumerate(episodes)}
        rows.sort(key=lambda r: order.get(r["episode_id"], 0))
    return summarize(rows, opts)


def format_table(results: Sequence[dict[str, Any]]) -> str:
    """The paper-style table (SR / SPL in %) plus cost columns, as Markdown."""
    lines = [
        "| task | method | episodes | SR % | SPL % | VLM calls / ep | collisions / ep | wrong-object stops | s / ep |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in results:
        method = _method(r)
        lines.append(
            f"| {TASK_NAMES.get(r['task'], r['task'])} | {method} | {r['episodes']} | "
            f"{100 * (r['sr'] or 0):.1f} | {100 * (r['spl'] or 0):.1f} | {r['vlm_calls_per_episode']} | "
            f"{r['collisions_per_episode']} | {r['wrong_object_stops']} | {r['mean_episode_seconds']} |"
        )
    return "\n".join(lines)


def format_causes(results: Sequence[dict[str, Any]]) -> str:
    from navcore.metrics import FAILURE_CAUSES

    lines = ["| task | method | " + " | ".join(FAILURE_CAUSES) + " |", "|---|---|" + "---:|" * len(FAILURE_CAUSES)]
    for r in results:
        method = _method(r)
        lines.append(f"| {TASK_NAMES.get(r['task'], r['task'])} | {method} | "
                     + " | ".join(str(r["failure_causes"].get(c, 0)) for c in FAILURE_CAUSES) + " |")
    return "\n".join(lines)


def _method(r: dict[str, Any]) -> str:
    name = "FSUNav cerebrum" if r["ablation"] == "none" else r["ablation"]
    cd = r.get("cooldown")
    return name if not cd else f"{name} (T_long={cd[0]}, T_short={cd[1]})"


def _paired(full: dict[str, Any], other: dict[str, Any]) -> tuple[list[dict], list[dict]]:
    """The rows of both runs on the episodes they share (ablations may run fewer)."""
    ids = {r["episode_id"] for r in other["per_episode"]}
    a = [r for r in full["per_episode"] if r["episode_id"] in ids]
    keep = {r["episode_id"] for r in a}
    b = [r for r in other["per_episode"] if r["episode_id"] in keep]
    return a, b


def _rate(rows: list[dict], key: str) -> float:
    return sum(float(r[key]) for r in rows) / len(rows) if rows else math.nan


def _points(d: float) -> float:
    """A difference of rates in SR points, rounded past float noise (185/200 - 181/200 is 2 points, not more)."""
    return round(100.0 * d, 6)


def check_targets(results: Sequence[dict[str, Any]]) -> list[str]:
    """Issue 4's targets, each as a line with the measured figures and whether it holds."""
    by = {(r["task"], r["ablation"]): r for r in results if not r.get("cooldown")}  # the shipped defaults only
    lines: list[str] = []

    def verdict(ok: bool) -> str:
        return "met" if ok else "NOT met"

    for task, abl in (("objectnav", "frontier_only"), ("iin", "single_stage"), ("textnav", "single_stage")):
        full, other = by.get((task, "none")), by.get((task, abl))
        if full and other:
            a, b = _paired(full, other)
            sa, sb = _rate(a, "success"), _rate(b, "success")
            lines.append(f"- {TASK_NAMES[task]}: full SR {sa:.2f} vs {abl} {sb:.2f} on the same {len(a)} episodes: "
                         f"{verdict(sa > sb)}")
    for task in ("objectnav", "iin", "textnav"):
        full, other = by.get((task, "none")), by.get((task, "single_stage"))
        if full and other:
            a, b = _paired(full, other)
            wa = sum(r["failure_cause"] == "stopped_wrong_object" for r in a)
            wb = sum(r["failure_cause"] == "stopped_wrong_object" for r in b)
            lines.append(f"- {TASK_NAMES[task]}: wrong-object stops two-stage {wa} vs single-stage {wb} "
                         f"({len(a)} episodes): {verdict(wa * 2 <= wb and wb > 0)}")
    full, other = by.get(("objectnav", "none")), by.get(("objectnav", "no_cooldown"))
    if full and other:
        a, b = _paired(full, other)
        ca, cb = _rate(a, "vlm_calls"), _rate(b, "vlm_calls")
        sa, sb = _rate(a, "success"), _rate(b, "success")
        lines.append(f"- ObjectNav cooldown: {cb:.1f} -> {ca:.1f} VLM calls / episode ({cb / ca:.2f}x), SR {sb:.2f} -> {sa:.2f} "
                     f"({len(a)} episodes): {verdict(cb >= 3 * ca and _points(sb - sa) <= 2.0)}")
    floors = {"objectnav": (0.60, 0.30), "iin": (0.40, None), "textnav": (0.40, None), "ovon": (0.40, None)}
    for task, (sr_min, spl_min) in floors.items():
        r = by.get((task, "none"))
        if r:
            ok = r["sr"] >= sr_min and (spl_min is None or r["spl"] >= spl_min)
            need = f"SR >= {sr_min}" + (f", SPL >= {spl_min}" if spl_min else "")
            lines.append(f"- {TASK_NAMES[task]} floor ({need}): SR {r['sr']:.2f}, SPL {r['spl']:.2f} over {r['episodes']} episodes: {verdict(ok)}")
    return lines


def merge_results(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Runs of the same task, ablation and cooldown (e.g. on further seeds) become one, re-summarized."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for r in results:
        groups.setdefault((r["task"], r["ablation"], tuple(r.get("cooldown") or ())), []).append(r)
    out = []
    for runs in groups.values():
        if len(runs) == 1:
            out.append(runs[0])
            continue
        seen: set[str] = set()
        rows = []
        for r in runs:
            for row in r["per_episode"]:
                if row["episode_id"] not in seen:
                    seen.add(row["episode_id"])
                    rows.append(row)
        opts = dict(runs[0]["options"])
        if opts.get("cooldown") is not None:
            opts["cooldown"] = tuple(opts["cooldown"])
        merged = summarize(rows, EvalOptions(**opts))
        # what drove each run is what its file recorded, not what this code would use now
        recorded = [r.get("local_planner") for r in runs]
        merged["local_planner"] = recorded[0] if all(x == recorded[0] for x in recorded) else {"per_run": recorded}
        out.append(merged)
    return out


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m navcore.evaluate RESULTS.json ...``: the combined table and the target checks."""
    import json
    import sys
    from pathlib import Path

    paths = list(argv if argv is not None else sys.argv[1:])
    loaded = []
    for p in paths:
        data = json.loads(Path(p).read_text())
        if not isinstance(data, dict) or "per_episode" not in data or "task" not in data:
            print(f"skipping {p}: not an fsunav eval result", file=sys.stderr)
            continue
        loaded.append(data)
    results = merge_results(loaded)
    order = {t: i for i, t in enumerate(TASK_NAMES)}
    results.sort(key=lambda r: (order.get(r["task"], 9), r["ablation"] != "none", r["ablation"]))
    print(format_table(results))
    print()
    print(format_causes(results))
    print()
    print("\n".join(check_targets(results)))


if __name__ == "__main__":
    main()
