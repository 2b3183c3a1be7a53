"""fsunav eval: run a benchmark split and print the paper-style table."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from app.commands._common import fail, info, parse_seed_range

TASKS = ("objectnav", "iin", "textnav", "ovon")
VLMS = ("sim", "ollama", "openai")


def eval_command(
    task: str = typer.Option(..., "--task", help="objectnav | iin | textnav | ovon"),
    episodes: Path | None = typer.Option(None, "--episodes", help="episode file (.json.gz) from `fsunav episodes generate`"),
    seeds: str | None = typer.Option(None, "--seeds", help="house seeds A:B (B exclusive) to generate episodes in"),
    per_scene: int = typer.Option(1, "--per-scene", help="episodes per house with --seeds"),
    rng_seed: int = typer.Option(0, "--rng-seed", help="seed of episode generation with --seeds"),
    limit: int | None = typer.Option(None, "--limit", help="run only the first N episodes"),
    vlm: str = typer.Option("sim", "--vlm", help="sim | ollama | openai"),
    vlm_preset: str = typer.Option("default", "--vlm-preset", help="simulated VLM preset: perfect | default | hard"),
    vlm_model: str | None = typer.Option(None, "--vlm-model", help="model name for ollama / openai"),
    vlm_url: str | None = typer.Option(None, "--vlm-url", help="server URL for ollama / openai"),
    ablation: str = typer.Option("none", "--ablation", help="none | frontier_only | no_waypoints | single_stage | no_cooldown"),
    planner: str = typer.Option("fmm", "--planner", help="fmm | drl | dwa"),
    robot: str = typer.Option("habitat", "--robot", help="habitat | go2 | g1 | wheeled | LxW, optionally :field=value,... (e.g. go2:v_max=0.4), or a body .json"),
    max_steps: int | None = typer.Option(None, "--max-steps", help="override the episodes' step limit (500)"),
    cooldown: str | None = typer.Option(None, "--cooldown", help="T_LONG:T_SHORT steps of the adaptive cooldown (default 3:1)"),
    workers: int = typer.Option(1, "--workers", help="processes running episodes in parallel"),
    out: Path | None = typer.Option(None, "--out", help="write the results JSON here"),
) -> None:
    """Run a benchmark split and print the paper-style table (SR, SPL) with cost columns."""
    from navcore.cerebrum.config import ABLATIONS
    from navcore.embodiment import EmbodimentError, parse_body
    from navcore.planners import PLANNERS

    if task not in TASKS:
        fail(f"unknown task {task!r}: use one of {', '.join(TASKS)}")
    if vlm not in VLMS:
        fail(f"unknown VLM backend {vlm!r}: use one of {', '.join(VLMS)}")
    if ablation not in ABLATIONS:
        fail(f"unknown ablation {ablation!r}: use one of {', '.join(ABLATIONS)}")
    if planner not in PLANNERS:
        fail(f"unknown planner {planner!r}: use one of {', '.join(PLANNERS)}")
    if (episodes is None) == (seeds is None):
        fail("give exactly one of --episodes FILE or --seeds A:B")
    if workers < 1 or per_scene < 1 or (limit is not None and limit < 1) or (max_steps is not None and max_steps < 1):
        fail("--workers, --per-scene, --limit and --max-steps must be positive")
    try:
        parse_body(robot)
    except EmbodimentError as exc:
        fail(str(exc))
    if vlm == "sim" and vlm_preset not in ("perfect", "default", "hard"):
        fail(f"unknown simulated VLM preset {vlm_preset!r}: use perfect, default or hard")
    cooldown_steps = None
    if cooldown is not None:
        try:
            t_long, t_short = (int(x) for x in cooldown.split(":"))
        except ValueError:
            fail(f"bad --cooldown {cooldown!r}: use T_LONG:T_SHORT in steps, e.g. 3:1")
        if t_long < 0 or t_short < 0:
            fail(f"bad --cooldown {cooldown!r}: steps must be 0 or more")
        cooldown_steps = (t_long, t_short)
    if out is not None and out.parent and not out.parent.exists():
        fail(f"cannot write {out}: the folder {out.parent} does not exist")

    from navcore.evaluate import EvalOptions, evaluate, format_causes, format_table
    from navcore.sim.episodes import EpisodeError, generate_episodes, load_episodes

    try:
        if episodes is not None:
            if not episodes.exists():
                fail(f"{episodes}: no such file")
            eps = load_episodes(episodes)
        else:
            eps = generate_episodes(task, parse_seed_range(seeds or ""), per_scene, rng_seed=rng_seed)
    except EpisodeError as exc:
        fail(str(exc))
    eps = [e for e in eps if e.task == task]
    if limit is not None:
        eps = eps[:limit]
    if not eps:
        fail(f"no {task} episodes to run")

    vlm_options = {k: v for k, v in (("model", vlm_model), ("url", vlm_url)) if v}
    opts = EvalOptions(task=task, vlm=vlm, vlm_preset=vlm_preset, ablation=ablation, planner=planner, robot=robot,
                       max_steps=max_steps, vlm_options=vlm_options, cooldown=cooldown_steps)
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    done = {"ok": 0}
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("SR {task.fields[sr]}"),
                  TimeElapsedColumn(), transient=False) as progress:
        bar = progress.add_task(f"{task} / {opts.label}", total=len(eps), sr="-")

        def on_done(row: dict) -> None:
            done["ok"] += int(row["success"])
            n = progress.tasks[bar].completed + 1
            progress.update(bar, advance=1, sr=f"{done['ok'] / n:.2f}")
            if not progress.console.is_terminal:  # a log file gets one line per episode instead of a bar
                info(f"{n}/{len(eps)} {row['episode_id']} success={row['success']} spl={row['spl']:.2f} "
                     f"steps={row['steps']} cause={row['failure_cause'] or '-'} {row['wall_s']:.0f}s")

        try:
            result = evaluate(eps, opts, workers=workers, on_done=on_done)
        except (ValueError, RuntimeError) as exc:
            fail(f"evaluation failed: {exc}")
    typer.echo(format_table([result]))
    typer.echo("")
    typer.echo(format_causes([result]))
    if out is not None:
        out.write_text(json.dumps(result, indent=1))
        info(f"wrote {out}")
