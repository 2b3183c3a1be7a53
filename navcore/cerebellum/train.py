"""Soft Actor-Critic with the size curriculum, read top to bottom.

One shared PointNet encoder learns through the critic loss; the actor uses its
features detached. Hyper-parameters live in :class:`TrainConfig`. Outputs in
``out/``: ``checkpoint.pt`` (resumable), ``policy.npz`` (inference weights),
``card.json``, ``train_log.json`` and ``learning_curve.png``.
"""

from __future__ import annotations

import copy
import json
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from navcore.cerebellum.curriculum import STAGES, BodyRange, Curriculum
from navcore.cerebellum.env import EpisodeConfig, NavEnv, Outcome, stage_sampler
from navcore.cerebellum.features import N_SECTORS, STATE_DIM, action_to_velocity
from navcore.cerebellum.maps import MAP_SIZE_CELLS
from navcore.cerebellum.policy import (
    Actor,
    NetConfig,
    PointEncoder,
    TwinCritic,
    export_actor,
    load_actor,
)
from navcore.cerebellum.shield import SafetyShield
from navcore.cerebellum.world import DT

EVAL_SEED = 7_000_003  # held-out maps: the eval env's own stream, never the trainer's


@dataclass
class TrainConfig:
    seed: int = 0
    total_steps: int = 1_000_000  # env transitions (all envs together)
    n_envs: int = 32  # issue 5's prior experiment: 32 vectorised envs
    updates_per_step: int = 4  # SAC updates per vector step (UTD 1/8 at 32 envs: ~20 updates/s in the experiment)
    batch_size: int = 256  # SAC's standard batch
    buffer_size: int = 400_000
    learning_starts: int = 8_000  # transitions of random actions before learning
    resume_warmup: int = 2_000  # transitions of the current policy refilling the buffer after --resume
    gamma: float = 0.99
    tau: float = 0.005  # target networks' Polyak factor (SAC paper)
    lr: float = 3e-4  # Adam, SAC paper
    target_entropy: float = -2.0  # -|A|
    dynamic_prob: float = 0.5  # share of training episodes with people crossing
    house_prob: float = 0.25  # from stage 1 on, share of maps cut from the simulator's houses (TRAIN_HOUSE_SEEDS)
    promote_at: float = 0.9  # curriculum: success over the window that promotes a group (the paper's example)
    promote_window: int = 100  # curriculum: episodes per group in that window
    # DAgger through the deployed safety filter: the policy-driven envs execute the policy's command after
    # navcore.cerebellum.shield (as DRLPlanner does), so the policy visits, and the teacher labels, the
    # states the filter leads to (parked a few cm short of an obstacle) instead of only the unfiltered ones
    shield_in_loop: bool = False
    start_stage: int = 0  # curriculum: every group's first stage (a fine-tune may start on the harder maps)
    # share of training episodes whose sub-goal follows the bench's and the navigator's visible-carrot rule
    # (EpisodeSpec.visible_subgoal) instead of a point a lookahead further along the path
    visible_subgoal_share: float = 0.0
    body_min_length: float = BodyRange().length[0]  # m; the shortest body sampled (BodyRange.length)
    # DAgger: transitions collected with the starting policy (labelled, no regression) before the regression
    # starts, so that a fine-tune's aggregated data set begins with the states of the policy it refines
    # (after --resume too: the data set is not saved, so the warm-up is collected again)
    imitation_warmup: int = 0
    # Promotion counts static episodes only: people here walk into the robot, so even the privileged
    # teacher collides in 30-50 % of the dynamic episodes of stages 1-3 and a 0.9 bar could never be met.
    promote_on_static: bool = True
    eval_every: int = 100_000
    eval_episodes_per_group: int = 16
    eval_stage: int = len(STAGES) - 1  # evaluate on the hardest stage
    checkpoint_every: int = 25_000
    log_every_s: float = 30.0
    map_cells: int = MAP_SIZE_CELLS  # procedural maps are map_cells x map_cells at 0.05 m (smaller only for smoke runs)
    # The privileged teacher (navcore.cerebellum.expert): its action labels every stored state; the actor
    # gets a Q-filtered behaviour-cloning term (weight bc_weight x mean|Q| / 2.5, the TD3+BC scale), and a
    # share of the envs is driven by the teacher. Both fade linearly to *_final by teacher_fade_steps.
    teacher: bool = True
    bc_weight: float = 1.0
    bc_weight_final: float = 0.5
    bc_qfilter: bool = False  # keep the BC term only where Q(teacher) > Q(actor); off: the critic over-rated the actor
    teacher_envs: float = 0.25  # share of envs the teacher drives (their episodes do not count for the curriculum)
    teacher_envs_final: float = 0.1
    teacher_fade_steps: int = 600_000
    teacher_safety: float = 0.04  # m, the teacher's minimum footprint clearance (ExpertConfig.safety)
    teacher_speed_margin: float = 0.0  # m of extra teacher clearance at full speed (ExpertConfig.speed_margin)
    teacher_horizon: float = 1.5  # s of rollout before its stopping time (ExpertConfig.horizon_base)
    teacher_w_clearance: float = 0.6  # m of progress per m of clearance (ExpertConfig.w_clearance)
    teacher_v_samples: int = 5  # target speeds (ExpertConfig.v_samples)
    teacher_w_samples: int = 9  # target turn rates (ExpertConfig.w_samples)
    teacher_w_heading: float = 0.0  # score per m of geodesic descent the rollout ends facing (ExpertConfig.w_heading)
    # DAgger (Ross et al. 2011, "A Reduction of Imitation Learning and Structured Prediction to No-Regret
    # Online Learning"): until env step ``imitation_until`` the policy drives (its deterministic action plus
    # a little noise; a share of envs follows the teacher), every visited state is labelled by the teacher,
    # and encoder + actor are fitted to the labels by regression; the critics are not updated. SAC (with the
    # BC term above) takes over afterwards and finds every stored transition, rewards included, in the buffer.
    imitation_until: int = 0
    imitation_updates_per_step: int = 4
    imitation_lr: float = 3e-4
    imitation_noise: float = 0.1  # std of the Gaussian added to the policy's normalised action
    imitation_teacher_envs: float = 0.25  # share of envs the teacher drives during imitation
    imitation_log_std: float = -1.5  # the actor's log-std head is pulled here, so SAC starts from a calm policy
    net: NetConfig = field(default_factory=NetConfig)


class Replay:
    """Ring buffer of transitions; points as float16 (mm resolution is plenty for a 2-D lidar)."""

    def __init__(self, size: int, k: int, state_dim: int):
        self.size, self.n, self.i = size, 0, 0
        self.phi = np.zeros((size, k), np.float16)
        self.d = np.zeros((size, k), np.float16)
        self.state = np.zeros((size, state_dim), np.float32)
        self.nphi = np.zeros((size, k), np.float16)
        self.nd = np.zeros((size, k), np.float16)
        self.nstate = np.zeros((size, state_dim), np.float32)
        self.action = np.zeros((size, 2), np.float32)
        self.teacher = np.zeros((size, 2), np.float32)  # the teacher's action in this state (zeros without one)
        self.reward = np.zeros(size, np.float32)
        self.done = np.zeros(size, np.float32)

    def add(self, obs: dict, action: np.ndarray, reward: np.ndarray, nobs: dict, done: np.ndarray,
            teacher: np.ndarray | None = None) -> None:
        m = len(reward)
        idx = (self.i + np.arange(m)) % self.size
        self.phi[idx], self.d[idx], self.state[idx] = obs["phi"], obs["d"], obs["state"]
        self.nphi[idx], self.nd[idx], self.nstate[idx] = nobs["phi"], nobs["d"], nobs["state"]
        self.action[idx], self.reward[idx], self.done[idx] = action, reward, done
        self.teacher[idx] = 0.0 if teacher is None else teacher
        self.i = (self.i + m) % self.size
        self.n = min(self.n + m, self.size)

    def sample(self, rng: np.random.Generator, b: int) -> dict[str, torch.Tensor]:
        j = rng.integers(0, self.n, b)
        t = lambda a: torch.from_numpy(np.asarray(a[j], dtype=np.float32))  # noqa: E731
        return {"phi": t(self.phi), "d": t(self.d), "state": t(self.state), "nphi": t(self.nphi), "nd": t(self.nd),
                "nstate": t(self.nstate), "action": t(self.action), "reward": t(self.reward), "done": t(self.done),
                "teacher": t(self.teacher)}


def _dims(state: torch.Tensor) -> torch.Tensor:
    return state[:, 9:12]  # l_front, l_rear, half width (features.state_vector)


class SAC:
    def __init__(self, cfg: TrainConfig):
        self.cfg = cfg
        n = cfg.net
        self.encoder, self.actor, self.critic = PointEncoder(n), Actor(n), TwinCritic(n)
        self.encoder_t, self.critic_t = copy.deepcopy(self.encoder), copy.deepcopy(self.critic)
        for p in list(self.encoder_t.parameters()) + list(self.critic_t.parameters()):
            p.requires_grad_(False)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.q_opt = torch.optim.Adam(list(self.critic.parameters()) + list(self.encoder.parameters()), lr=cfg.lr)
        self.pi_opt = torch.optim.Adam(self.actor.parameters(), lr=cfg.lr)
        self.a_opt = torch.optim.Adam([self.log_alpha], lr=cfg.lr)
        self.im_opt = torch.optim.Adam(list(self.encoder.parameters()) + list(self.actor.parameters()), lr=cfg.imitation_lr)

    @torch.no_grad()
    def act(self, obs: dict, deterministic: bool = False) -> np.ndarray:
        phi, d, s = (torch.from_numpy(obs[k]) for k in ("phi", "d", "state"))
        feat = self.encoder(phi, d, _dims(s))
        if deterministic:
            return torch.tanh(self.actor(feat, s)[0]).numpy()
        return self.actor.sample(feat, s)[0].numpy()

    def critic_loss(self, b: dict[str, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Soft TD loss of both critics on a batch; also returns the encoder features and Q1."""
        cfg, alpha = self.cfg, self.log_alpha.exp().detach()
        with torch.no_grad():
            nfeat = self.encoder_t(b["nphi"], b["nd"], _dims(b["nstate"]))
            na, nlogp = self.actor.sample(nfeat, b["nstate"])
            q1t, q2t = self.critic_t(nfeat, b["nstate"], na)
            target = b["reward"] + cfg.gamma * (1.0 - b["done"]) * (torch.min(q1t, q2t) - alpha * nlogp)
        feat = self.encoder(b["phi"], b["d"], _dims(b["state"]))
        q1, q2 = self.critic(feat, b["state"], b["action"])
        return nn.functional.mse_loss(q1, target) + nn.functional.mse_loss(q2, target), feat, q1

    def update(self, b: dict[str, torch.Tensor], bc_weight: float = 0.0) -> dict[str, float]:
        cfg, alpha = self.cfg, self.log_alpha.exp().detach()
        q_loss, feat, q1 = self.critic_loss(b)
        self.q_opt.zero_grad(set_to_none=True)
        q_loss.backward()
        self.q_opt.step()

        featd = feat.detach()  # the actor reads the encoder, it does not train it
        for p in self.critic.parameters():
            p.requires_grad_(False)
        a, logp = self.actor.sample(featd, b["state"])
        q1p, q2p = self.critic(featd, b["state"], a)
        q_pi = torch.min(q1p, q2p)
        pi_loss = (alpha * logp - q_pi).mean()
        bc_share = 0.0
        if bc_weight > 0.0:
            # Q-filtered behaviour cloning toward the teacher (Nair et al. 2018), at TD3+BC's scale
            with torch.no_grad():
                if cfg.bc_qfilter:
                    qt1, qt2 = self.critic(featd, b["state"], b["teacher"])
                    keep = (torch.min(qt1, qt2) > q_pi).float()
                else:
                    keep = torch.ones_like(q_pi)
                scale = bc_weight * q_pi.abs().mean() / 2.5
            mean_a = torch.tanh(self.actor(featd, b["state"])[0])
            pi_loss = pi_loss + scale * (keep * ((mean_a - b["teacher"]) ** 2).sum(-1)).mean()
            bc_share = float(keep.mean())
        self.pi_opt.zero_grad(set_to_none=True)
        pi_loss.backward()
        self.pi_opt.step()
        for p in self.critic.parameters():
            p.requires_grad_(True)

        a_loss = -(self.log_alpha * (logp.detach() + cfg.target_entropy)).mean()
        self.a_opt.zero_grad(set_to_none=True)
        a_loss.backward()
        self.a_opt.step()

        with torch.no_grad():
            for net, targ in ((self.critic, self.critic_t), (self.encoder, self.encoder_t)):
                for p, pt in zip(net.parameters(), targ.parameters(), strict=True):
                    pt.mul_(1 - cfg.tau).add_(p, alpha=cfg.tau)
        return {"q_loss": float(q_loss.detach()), "pi_loss": float(pi_loss.detach()), "alpha": float(alpha), "q_mean": float(q1.mean().detach()),
                "beta": float(self.encoder.beta.detach()), "bc_keep": bc_share}

    def imitate(self, b: dict[str, torch.Tensor]) -> dict[str, float]:
        """One DAgger regression step: encoder + actor mean toward the teacher's labels."""
        feat = self.encoder(b["phi"], b["d"], _dims(b["state"]))
        mean, log_std = self.actor(feat, b["state"])
        err = ((torch.tanh(mean) - b["teacher"]) ** 2).sum(-1).mean()
        loss = err + 0.01 * ((log_std - self.cfg.imitation_log_std) ** 2).mean()
        self.im_opt.zero_grad(set_to_none=True)
        loss.backward()
        self.im_opt.step()
        return {"bc_mse": float(err.detach()), "beta": float(self.encoder.beta.detach())}

    def sync_targets(self) -> None:
        """Copy the encoder into its target (the critics' TD targets read it) when SAC takes over from imitation."""
        self.encoder_t.load_state_dict(self.encoder.state_dict())

    def state_dict(self) -> dict:
        return {k: getattr(self, k).state_dict() for k in ("encoder", "actor", "critic", "encoder_t", "critic_t",
                                                            "q_opt", "pi_opt", "a_opt", "im_opt")} | {"log_alpha": self.log_alpha.detach().clone()}

    def load_state_dict(self, d: dict) -> None:
        for k in ("encoder", "actor", "critic", "encoder_t", "critic_t", "q_opt", "pi_opt", "a_opt", "im_opt"):
            if k in d:  # checkpoints from before the imitation phase have no im_opt
                getattr(self, k).load_state_dict(d[k])
        with torch.no_grad():
            self.log_alpha.copy_(d["log_alpha"])


# --------------------------------------------------------------------------- bookkeeping


class Tally:
    """Rolling outcomes of the last ``n`` training episodes per group."""

    def __init__(self, groups: int, n: int = 100):
        self.n, self.rows = n, [[] for _ in range(groups)]

    def add(self, o: Outcome) -> None:
        r = self.rows[o.group]
        r.append((o.success, o.collision, o.timeout))
        del r[: -self.n]

    def rates(self, g: int) -> dict[str, float]:
        r = np.array(self.rows[g], dtype=float).reshape(-1, 3)
        if len(r) == 0:
            return {"success": 0.0, "collision": 0.0, "timeout": 0.0, "n": 0}
        return {"success": float(r[:, 0].mean()), "collision": float(r[:, 1].mean()), "timeout": float(r[:, 2].mean()), "n": len(r)}


def evaluate(agent: SAC, cfg: TrainConfig, curriculum: Curriculum, n_envs: int = 16) -> dict:
    """Deterministic policy on held-out maps of ``cfg.eval_stage``, static, the same maps every time."""
    from navcore.cerebellum.curriculum import sample_body
    from navcore.cerebellum.env import EpisodeSpec
    from navcore.cerebellum.maps import procedural_map

    groups = curriculum.n_groups
    counter = {"k": 0}

    def sampler(i: int, rng: np.random.Generator) -> EpisodeSpec:
        g = counter["k"] % groups
        counter["k"] += 1
        body = sample_body(rng, g, BodyRange())
        spec = STAGES[cfg.eval_stage]
        return EpisodeSpec(procedural_map(rng, spec, 2 * body[2]), body, cfg.eval_stage, g, False, (0, 0), 360.0, False, 2.5)

    env = NavEnv(n_envs, sampler, seed=EVAL_SEED, noise=False)
    obs = env.reset()
    want = cfg.eval_episodes_per_group
    res: list[list[Outcome]] = [[] for _ in range(groups)]
    while min(len(r) for r in res) < want:
        obs, _, _, _, _, outs = env.step(agent.act(obs, deterministic=True))
        for o in outs:
            if len(res[o.group]) < want:
                res[o.group].append(o)
    out = {}
    for g, r in enumerate(res):
        out[str(g)] = {"success": float(np.mean([o.success for o in r])), "collision": float(np.mean([o.collision for o in r])),
                       "timeout": float(np.mean([o.timeout for o in r])), "episodes": len(r)}
    return out


def plot_curves(log: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = log["rows"]
    if not rows:
        return
    groups = len(rows[0]["groups"])
    fig, axes = plt.subplots(groups, 1, figsize=(8, 2.4 * groups), sharex=True)
    steps = [r["step"] for r in rows]
    for g, ax in enumerate(np.atleast_1d(axes)):
        for key, colour in (("success", "tab:green"), ("collision", "tab:red"), ("timeout", "tab:orange")):
            ax.plot(steps, [r["groups"][g][key] for r in rows], color=colour, label=f"train {key}")
        ev = [(e["step"], e["groups"][str(g)]) for e in log["evals"]]
        if ev:
            ax.plot([s for s, _ in ev], [v["success"] for _, v in ev], "o--", color="tab:green", alpha=0.6, label="eval success")
            ax.plot([s for s, _ in ev], [v["collision"] for _, v in ev], "o--", color="tab:red", alpha=0.6, label="eval collision")
        ax2 = ax.twinx()
        ax2.step(steps, [r["groups"][g]["stage"] for r in rows], where="post", color="k", alpha=0.4)
        ax2.set_ylim(-0.2, len(STAGES) - 0.8)
        ax2.set_ylabel("stage")
        ax.set_ylim(0, 1)
        ax.set_ylabel(f"group {g}")
    np.atleast_1d(axes)[0].legend(loc="upper left", fontsize=7, ncol=3)
    np.atleast_1d(axes)[-1].set_xlabel("env steps")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _progress(step: int, total: int, t0: float, step0: int, extra: str) -> None:
    frac = step / max(total, 1)
    rate = (step - step0) / max(time.time() - t0, 1e-9)
    eta = (total - step) / max(rate, 1e-9)
    bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
    print(f"[{bar}] {step}/{total} {100 * frac:5.1f}% {rate:6.0f} steps/s eta {eta / 60:5.1f} min | {extra}", file=sys.stderr, flush=True)


def write_card(out: Path, cfg: TrainConfig, step: int, wall: float, curriculum: Curriculum, log: dict) -> dict:
    card = {
        "model": "PointNet (6-32-64, max-pool) + SAC actor (2x256), shared encoder",
        "training_steps": step,
        "wall_time_s": round(wall, 1),
        "seed": cfg.seed,
        "final_stage_per_group": {str(g): s for g, s in enumerate(curriculum.stage)},
        "stage_history": [{"step": s, "group": g, "stage": st} for s, g, st in curriculum.history],
        "last_eval": log["evals"][-1] if log["evals"] else None,
        "config": asdict(cfg),
    }
    (out / "card.json").write_text(json.dumps(card, indent=2))
    return card


def teacher_config(cfg: TrainConfig):
    """The privileged teacher a run trains toward (:class:`navcore.cerebellum.expert.ExpertConfig`)."""
    from navcore.cerebellum.expert import ExpertConfig

    return ExpertConfig(safety=cfg.teacher_safety, speed_margin=cfg.teacher_speed_margin, horizon_base=cfg.teacher_horizon,
                        w_clearance=cfg.teacher_w_clearance, v_samples=cfg.teacher_v_samples, w_samples=cfg.teacher_w_samples,
                        w_heading=cfg.teacher_w_heading)


def shielded(env: NavEnv, action: np.ndarray, first: int = 0) -> np.ndarray:
    """Normalised actions -> desired (v, w), envs ``first`` on through the safety filter of the deployed
    planner (each with its own body and its last scan)."""
    w = env.world
    desired = action_to_velocity(action, w.limits)
    for i in range(first, env.n):
        shield = SafetyShield(w.body[i, :3], w.limits[i], DT)
        desired[i] = shield.filter(env.points_xy(i), desired[i], w.vel[i])
    return desired


def train(cfg: TrainConfig, out: Path, resume: bool = False, quiet: bool = False, init: Path | None = None) -> dict:
    """Run (or resume) a training run into ``out``; returns the training log. ``init``: start the encoder
    and actor from an exported ``policy.npz`` (a fine-tune; the critics start fresh), not with ``resume``."""
    torch.set_num_threads(1)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed + 1)
    agent = SAC(cfg)
    curriculum = Curriculum(threshold=cfg.promote_at, window=cfg.promote_window)
    curriculum.stage = [cfg.start_stage] * curriculum.n_groups  # a resume restores the saved stages below
    log: dict = {"rows": [], "evals": [], "updates": []}
    step, wall0 = 0, 0.0
    ckpt = out / "checkpoint.pt"
    if resume:
        if not ckpt.is_file():
            raise FileNotFoundError(f"--resume: no checkpoint at {ckpt}")
        d = torch.load(ckpt, weights_only=False)
        agent.load_state_dict(d["agent"])
        curriculum.load_state_dict(d["curriculum"])
        log, step, wall0 = d["log"], d["step"], d["wall"]
        rng.bit_generator.state = d["rng"]
        torch.set_rng_state(d["torch_rng"])
    elif init is not None:
        load_actor(agent.encoder, agent.actor, init)  # before anything is written: bad weights change nothing
        log["init"] = str(Path(init).name)
    out.mkdir(parents=True, exist_ok=True)
    body_range = replace(BodyRange(), length=(cfg.body_min_length, BodyRange().length[1]))
    env = NavEnv(cfg.n_envs, stage_sampler(curriculum, STAGES, body_range, cfg.dynamic_prob, EpisodeConfig(),
                                           map_cells=cfg.map_cells, house_prob=cfg.house_prob,
                                           visible_share=cfg.visible_subgoal_share),
                 seed=cfg.seed + 2 + step, grid_shape=(cfg.map_cells, cfg.map_cells))
    replay = Replay(cfg.buffer_size, N_SECTORS, STATE_DIM)
    tally = Tally(curriculum.n_groups)
    obs = env.reset()
    t0, step0, last_log, n_upd = time.time(), step, 0.0, 0
    next_ckpt = (step // cfg.checkpoint_every + 1) * cfg.checkpoint_every
    next_eval = (step // cfg.eval_every + 1) * cfg.eval_every
    start_learning = step + cfg.resume_warmup if resume else cfg.learning_starts
    losses: list[dict] = []
    teacher = None
    if cfg.teacher:
        from navcore.cerebellum.expert import GeodesicExpert

        teacher = GeodesicExpert(teacher_config(cfg))

    def fade(start: float, final: float) -> float:
        f = min(step / max(cfg.teacher_fade_steps, 1), 1.0)
        return start + (final - start) * f

    def save() -> None:
        wall = wall0 + time.time() - t0
        torch.save({"agent": agent.state_dict(), "curriculum": curriculum.state_dict(), "log": log, "step": step,
                    "wall": wall, "rng": rng.bit_generator.state, "torch_rng": torch.get_rng_state(), "config": asdict(cfg)}, ckpt)
        export_actor(agent.encoder, agent.actor, out / "policy.npz", cfg.net)
        (out / "train_log.json").write_text(json.dumps(log))
        write_card(out, cfg, step, wall, curriculum, log)
        plot_curves(log, out / "learning_curve.png")

    if cfg.imitation_until > step and teacher is None:
        raise ValueError("imitation needs the teacher (TrainConfig.teacher)")
    was_imitating = False
    while step < cfg.total_steps:
        imitating = step < cfg.imitation_until
        if was_imitating and not imitating:
            agent.sync_targets()
        was_imitating = imitating
        if imitating:
            action = agent.act(obs, deterministic=True)
            action = np.clip(action + rng.normal(0.0, cfg.imitation_noise, action.shape), -1.0, 1.0).astype(np.float32)
        elif step < start_learning and not resume:
            action = rng.uniform(-1, 1, (cfg.n_envs, 2)).astype(np.float32)
        else:
            action = agent.act(obs)
        labels = teacher.act(env) if teacher is not None else None
        share = cfg.imitation_teacher_envs if imitating else fade(cfg.teacher_envs, cfg.teacher_envs_final)
        n_teach = int(round(share * cfg.n_envs)) if teacher is not None else 0
        if n_teach:  # the first n_teach envs follow the teacher, with a little exploration noise
            noise = rng.normal(0.0, 0.1, (n_teach, 2)).astype(np.float32)
            action[:n_teach] = np.clip(labels[:n_teach] + noise, -1.0, 1.0)
        if cfg.shield_in_loop and imitating:
            nobs, reward, term, trunc, final_obs, outcomes = env.step_velocity(shielded(env, action, n_teach))
        else:
            nobs, reward, term, trunc, final_obs, outcomes = env.step(action)
        replay.add(obs, action, reward, final_obs, term.astype(np.float32), labels)
        obs = nobs
        step += cfg.n_envs
        for o in outcomes:
            if o.env < n_teach:
                continue  # the teacher's episodes say nothing about the policy
            tally.add(o)
            if o.dynamic and cfg.promote_on_static:
                continue
            if curriculum.record(o.group, o.stage, o.success, step) and not quiet:
                print(f"step {step}: group {o.group} promoted to stage {curriculum.stage[o.group]}", file=sys.stderr, flush=True)
        if imitating:
            if replay.n >= max(cfg.batch_size, cfg.imitation_warmup):
                for _ in range(cfg.imitation_updates_per_step):
                    losses.append(agent.imitate(replay.sample(rng, cfg.batch_size)))
                    n_upd += 1
        elif step >= start_learning and replay.n >= cfg.batch_size:
            bc_w = fade(cfg.bc_weight, cfg.bc_weight_final) if teacher is not None else 0.0
            for _ in range(cfg.updates_per_step):
                losses.append(agent.update(replay.sample(rng, cfg.batch_size), bc_w))
                n_upd += 1
        now = time.time()
        if now - last_log >= cfg.log_every_s or step >= cfg.total_steps:
            last_log = now
            lo = {k: float(np.mean([x[k] for x in losses if k in x])) for k in sorted({k for x in losses for k in x})}
            losses.clear()
            row = {"step": step, "wall_s": round(wall0 + now - t0, 1), "updates": n_upd, **lo,
                   "groups": [tally.rates(g) | {"stage": curriculum.stage[g]} for g in range(curriculum.n_groups)]}
            log["rows"].append(row)
            if not quiet:
                groups = " ".join(f"g{g}:s{r['stage']} {r['success']:.2f}/{r['collision']:.2f}" for g, r in enumerate(row["groups"]))
                _progress(step, cfg.total_steps, t0, step0, (f"upd {n_upd} bc {lo['bc_mse']:.3f}" if "bc_mse" in lo else f"upd {n_upd} q {lo.get('q_loss', 0):.3f} a {lo.get('alpha', 0):.3f}") + f" | {groups}")
        if step >= next_eval:
            next_eval += cfg.eval_every
            ev = evaluate(agent, cfg, curriculum)
            log["evals"].append({"step": step, "groups": ev})
            if not quiet:
                print(f"eval @ {step}: " + " ".join(f"g{g} {v['success']:.2f}/{v['collision']:.2f}" for g, v in ev.items()), file=sys.stderr, flush=True)
        if step >= next_ckpt:
            next_ckpt += cfg.checkpoint_every
            save()
    save()
    return log
