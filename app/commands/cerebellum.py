"""fsunav cerebellum train | bench: train the DRL local planner and compare local planners."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import typer

from app.commands._common import fail, info

app = typer.Typer(no_args_is_help=True)


@app.command("train")
def train_command(
    steps: int = typer.Option(1_000_000, "--steps", help="Environment steps (all vectorised envs together)."),
    out: Path = typer.Option(Path("runs/cerebellum"), "--out", help="Run directory: checkpoint, policy.npz, card, curve."),
    resume: bool = typer.Option(False, "--resume", help="Continue from OUT/checkpoint.pt."),
    seed: int = typer.Option(0, "--seed", help="One fixed seed gives a reproducible run."),
    envs: int = typer.Option(32, "--envs", help="Vectorised environments."),
    eval_every: int = typer.Option(100_000, "--eval-every", help="Env steps between held-out evaluations."),
    checkpoint_every: int = typer.Option(25_000, "--checkpoint-every", help="Env steps between checkpoints."),
    promote_at: float = typer.Option(0.9, "--promote-at", help="Curriculum: window success rate that promotes a group."),
    start_stage: int = typer.Option(0, "--start-stage", help="Curriculum: the stage every group starts on (0 = open rooms, 3 = the benchmark's clutter)."),
    window: int = typer.Option(100, "--window", help="Curriculum: episodes per group in the promotion window."),
    teacher: bool = typer.Option(True, "--teacher/--no-teacher", help="Privileged geodesic teacher: behaviour cloning + teacher-driven envs."),
    bc_weight: float | None = typer.Option(None, "--bc-weight", help="Behaviour-cloning weight, held constant (default: 1.0 fading to 0.5)."),
    teacher_envs: float | None = typer.Option(None, "--teacher-envs", help="Share of envs the teacher drives, held constant (default: 0.25 fading to 0.1)."),
    teacher_speed_margin: float = typer.Option(0.0, "--teacher-speed-margin", help="Extra teacher clearance at full speed (m)."),
    teacher_safety: float = typer.Option(0.04, "--teacher-safety", help="Teacher's minimum footprint clearance (m)."),
    teacher_horizon: float = typer.Option(1.5, "--teacher-horizon", help="Teacher rollout length before its stopping time (s)."),
    teacher_clearance_weight: float = typer.Option(0.6, "--teacher-clearance-weight", help="Teacher: m of progress traded per m of clearance."),
    teacher_heading_weight: float = typer.Option(0.0, "--teacher-heading-weight", help="Teacher: score per m of geodesic descent its rollout ends facing (turns in tight spots toward the way on)."),
    teacher_samples: str = typer.Option("5x9", "--teacher-samples", help="Teacher's target speeds x turn rates, e.g. 7x17."),
    imitate_until: int = typer.Option(0, "--imitate-until", help="DAgger toward the teacher until this env step of the run, then SAC."),
    imitation_lr: float = typer.Option(3e-4, "--imitation-lr", help="Adam learning rate of the DAgger regression."),
    shield_in_loop: bool = typer.Option(False, "--shield-in-loop", help="DAgger through the deployed safety filter: policy-driven envs execute the filtered command."),
    imitation_warmup: int = typer.Option(0, "--imitation-warmup", help="DAgger: transitions collected with the starting policy before the regression starts (a fine-tune's data set begins with its states)."),
    visible_subgoal_share: float = typer.Option(0.0, "--visible-subgoal-share", help="Share of training episodes given the bench's and navigator's visible sub-goal rule."),
    body_min_length: float = typer.Option(0.2, "--body-min-length", help="Shortest body length sampled, 0.05-0.3 m (the range runs to 1.6)."),
    init: Path | None = typer.Option(None, "--init", help="Start encoder + actor from an exported policy.npz (a fine-tune; not with --resume)."),
) -> None:
    """Train the PointNet + SAC planner with the size curriculum."""
    if steps <= 0 or envs <= 0 or eval_every <= 0 or checkpoint_every <= 0 or window <= 0:
        fail("--steps, --envs, --eval-every, --checkpoint-every and --window must be positive")
    if not 0.0 < promote_at <= 1.0:
        fail("--promote-at must be in (0, 1]")
    from navcore.cerebellum.curriculum import STAGES

    if not 0 <= start_stage < len(STAGES):
        fail(f"--start-stage must be 0-{len(STAGES) - 1}")
    if (bc_weight is not None and bc_weight < 0) or (teacher_envs is not None and not 0.0 <= teacher_envs <= 1.0) \
            or teacher_speed_margin < 0:
        fail("--bc-weight and --teacher-speed-margin must be >= 0, --teacher-envs in [0, 1]")
    if imitate_until < 0:
        fail("--imitate-until must be >= 0")
    if teacher_horizon <= 0 or teacher_clearance_weight < 0 or imitation_lr <= 0 or teacher_safety < 0 or teacher_heading_weight < 0:
        fail("--teacher-horizon and --imitation-lr must be positive, --teacher-clearance-weight, --teacher-safety and "
             "--teacher-heading-weight >= 0")
    try:
        v_samples, w_samples = (int(x) for x in teacher_samples.lower().split("x"))
    except ValueError:
        v_samples = w_samples = 0
    if v_samples < 2 or w_samples < 3:
        fail(f"bad --teacher-samples {teacher_samples!r}: use VxW with V >= 2 speeds and W >= 3 turn rates, e.g. 7x17")
    if init is not None and resume:
        fail("--init starts a new run from weights; --resume continues OUT's checkpoint: use one")
    if init is not None and not init.is_file():
        fail(f"--init: no weights at {init}")
    if imitate_until and not teacher:
        fail("--imitate-until needs the teacher (drop --no-teacher)")
    if shield_in_loop and not imitate_until:
        fail("--shield-in-loop applies to the DAgger phase: give --imitate-until")
    if imitation_warmup < 0 or (imitation_warmup and not imitate_until):
        fail("--imitation-warmup must be >= 0 and applies to the DAgger phase: give --imitate-until")
    from navcore.cerebellum.train import TrainConfig

    if imitation_warmup > TrainConfig.buffer_size:  # the data set never holds more: the regression would never start
        fail(f"--imitation-warmup must be at most the replay buffer's {TrainConfig.buffer_size} transitions")
    if not 0.0 <= visible_subgoal_share <= 1.0:
        fail("--visible-subgoal-share must be in [0, 1]")
    if not 0.05 <= body_min_length <= 0.3:  # longer, and the smallest perimeter group has hardly a body left
        fail("--body-min-length must be in [0.05, 0.3] m (the smallest perimeter group needs short bodies)")
    if resume and not (out / "checkpoint.pt").is_file():
        fail(f"--resume: no checkpoint at {out / 'checkpoint.pt'}")
    from navcore.cerebellum.train import train

    cfg = TrainConfig(seed=seed, total_steps=steps, n_envs=envs, eval_every=eval_every, checkpoint_every=checkpoint_every,
                      promote_at=promote_at, promote_window=window, start_stage=start_stage, shield_in_loop=shield_in_loop, teacher=teacher,
                      teacher_safety=teacher_safety, teacher_speed_margin=teacher_speed_margin, teacher_horizon=teacher_horizon,
                      teacher_w_clearance=teacher_clearance_weight, teacher_v_samples=v_samples, teacher_w_samples=w_samples,
                      teacher_w_heading=teacher_heading_weight,
                      imitation_until=imitate_until, imitation_lr=imitation_lr, imitation_warmup=imitation_warmup,
                      visible_subgoal_share=visible_subgoal_share, body_min_length=body_min_length)
    if bc_weight is not None:
        cfg = replace(cfg, bc_weight=bc_weight, bc_weight_final=bc_weight)
    if teacher_envs is not None:
        cfg = replace(cfg, teacher_envs=teacher_envs, teacher_envs_final=teacher_envs)
    from navcore.cerebellum.policy import WeightsError

    try:
        train(cfg, out, resume=resume, init=init)
    except WeightsError as exc:  # --init: not exported weights, or another network shape
        fail(str(exc))
    info(f"done: {out / 'policy.npz'}, {out / 'card.json'}, {out / 'learning_curve.png'}")


@app.command("bench")
def bench_command(
    planner: str = typer.Option("drl", "--planner", help="drl | dwa | straight | teacher (privileged reference: reads the true map)"),
    robot: str = typer.Option("go2", "--robot", help="g1 | go2 | wheeled | LxW in metres (e.g. 0.9x0.6), optionally :field=value,... (e.g. 0.9x0.6:v_max=0.5,v_min=0), or a body .json"),
    maps: str = typer.Option("procedural:0:20", "--maps", help="procedural:A:B (held-out seeds), house:A:B (simulator houses) or rosmap:PATH.yaml"),
    episodes: int = typer.Option(50, "--episodes", help="Episodes in total."),
    dynamic: bool = typer.Option(False, "--dynamic", help="People cross the robot's path."),
    out: Path = typer.Option(Path("bench.json"), "--out", help="Where the JSON result goes."),
    weights: Path | None = typer.Option(None, "--weights", help="policy.npz for --planner drl (default: shipped)."),
    seed: int = typer.Option(0, "--seed", help="Start/goal and people sampling seed."),
    shield: bool = typer.Option(True, "--shield/--no-shield", help="drl: the footprint safety filter and stall recovery (default on)."),
    crowd: bool | None = typer.Option(None, "--crowd/--no-crowd", help="The moving-obstacle guard: people tracked in the scan, commands that would meet one changed (default: on for drl with its filter, off for dwa)."),
) -> None:
    """Run a local planner on held-out maps and write success / collision / timeout / latency JSON."""
    from navcore.cerebellum.bench import BenchError, run_bench
    from navcore.embodiment import EmbodimentError

    if episodes <= 0:
        fail("--episodes must be positive")
    if crowd and planner not in ("drl", "dwa"):
        fail("--crowd applies to --planner drl or dwa")
    if crowd and planner == "drl" and not shield:
        fail("--crowd goes with the safety filter: drop --no-shield (the policy alone is the drl-raw row)")
    try:
        result = run_bench(planner, robot, maps, episodes, dynamic=dynamic, weights=weights, seed=seed, shield=shield,
                           crowd=crowd)
    except (BenchError, EmbodimentError) as exc:
        fail(str(exc))
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    keys = ("success_rate", "collision_rate", "timeout_rate", "mean_time_to_goal_s", "step_latency_ms_p50")
    info(f"{planner} on {robot} ({maps}{', dynamic' if dynamic else ''}): " + ", ".join(f"{k}={result[k]}" for k in keys))
