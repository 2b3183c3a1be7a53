"""Smoke training: the SAC losses go down, a run writes its artefacts, resumes and is reproducible."""

import json

import numpy as np
import pytest
import torch

from navcore.cerebellum.curriculum import STAGES, BodyRange, Curriculum
from navcore.cerebellum.env import NavEnv, stage_sampler
from navcore.cerebellum.features import N_SECTORS, STATE_DIM
from navcore.cerebellum.policy import NumpyPolicy
from navcore.cerebellum.train import SAC, Replay, TrainConfig, train

SMALL = dict(n_envs=8, map_cells=128, learning_starts=160, updates_per_step=2, batch_size=64, buffer_size=5000,
             log_every_s=0.0, eval_every=10**9, checkpoint_every=10**9)


def test_critic_loss_goes_down_on_collected_experience():
    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = TrainConfig(**SMALL)
    env = NavEnv(8, stage_sampler(Curriculum(), STAGES, BodyRange(), 0.5, map_cells=128), seed=0, grid_shape=(128, 128))
    rng = np.random.default_rng(0)
    replay = Replay(2000, N_SECTORS, STATE_DIM)
    obs = env.reset()
    for _ in range(120):
        a = rng.uniform(-1, 1, (8, 2)).astype(np.float32)
        nobs, r, term, _, final, _ = env.step(a)
        replay.add(obs, a, r, final, term.astype(np.float32))
        obs = nobs
    agent = SAC(cfg)
    probe = replay.sample(np.random.default_rng(1), 512)
    with torch.no_grad():
        before = float(agent.critic_loss(probe)[0])
    for _ in range(250):
        agent.update(replay.sample(rng, 64))
    with torch.no_grad():
        after = float(agent.critic_loss(probe)[0])
    assert after < 0.5 * before, (before, after)


def test_smoke_run_writes_artefacts_resumes_and_repeats(tmp_path):
    cfg = TrainConfig(total_steps=8 * 40, seed=5, **SMALL)
    log = train(cfg, tmp_path / "a", quiet=True)
    for name in ("checkpoint.pt", "policy.npz", "card.json", "learning_curve.png", "train_log.json"):
        assert (tmp_path / "a" / name).is_file(), name
    card = json.loads((tmp_path / "a" / "card.json").read_text())
    assert card["training_steps"] == 320 and card["seed"] == 5
    assert set(card["final_stage_per_group"]) == {"0", "1", "2", "3"}
    NumpyPolicy(tmp_path / "a" / "policy.npz")  # loads for inference
    # the same seed gives the same run
    log_b = train(cfg, tmp_path / "b", quiet=True)
    qa = [r.get("q_loss") for r in log["rows"]]
    qb = [r.get("q_loss") for r in log_b["rows"]]
    assert qa == qb
    # resume continues from the checkpoint's step
    cfg2 = TrainConfig(total_steps=8 * 60, seed=5, **SMALL)
    log2 = train(cfg2, tmp_path / "a", resume=True, quiet=True)
    assert log2["rows"][-1]["step"] == 480
    assert json.loads((tmp_path / "a" / "card.json").read_text())["training_steps"] == 480


def test_dagger_phase_fits_the_teacher_then_hands_over_to_sac(tmp_path):
    from navcore.cerebellum.expert import GeodesicExpert

    torch.set_num_threads(1)
    torch.manual_seed(0)
    cfg = TrainConfig(**SMALL)
    env = NavEnv(8, stage_sampler(Curriculum(), STAGES, BodyRange(), 0.0, map_cells=128), seed=1, grid_shape=(128, 128))
    teacher = GeodesicExpert()
    replay = Replay(2000, N_SECTORS, STATE_DIM)
    obs = env.reset()
    for _ in range(100):
        labels = teacher.act(env)
        nobs, r, term, _, final, _ = env.step(labels)
        replay.add(obs, labels, r, final, term.astype(np.float32), labels)
        obs = nobs
    agent = SAC(cfg)
    probe = replay.sample(np.random.default_rng(2), 512)

    def mse() -> float:
        with torch.no_grad():
            feat = agent.encoder(probe["phi"], probe["d"], probe["state"][:, 9:12])
            return float(((torch.tanh(agent.actor(feat, probe["state"])[0]) - probe["teacher"]) ** 2).sum(-1).mean())

    before = mse()
    rng = np.random.default_rng(0)
    for _ in range(300):
        agent.imitate(replay.sample(rng, 64))
    assert mse() < 0.6 * before
    # a run with a DAgger phase logs the regression loss first, then SAC's
    log = train(TrainConfig(total_steps=8 * 40, seed=3, imitation_until=8 * 20, **SMALL), tmp_path / "d", quiet=True)
    keys = [set(r) for r in log["rows"]]
    assert any("bc_mse" in k for k in keys) and "q_loss" in keys[-1]


def test_shield_in_the_loop_only_slows_the_policy_driven_envs(tmp_path):
    from navcore.cerebellum.features import action_to_velocity
    from navcore.cerebellum.train import shielded

    curriculum = Curriculum()
    curriculum.stage = [3] * curriculum.n_groups  # cluttered maps: robots driving straight ahead soon meet a wall

    def run(filtered: bool) -> int:
        env = NavEnv(16, stage_sampler(curriculum, STAGES, BodyRange(), 0.0), seed=3, grid_shape=(256, 256))
        env.reset()
        full = np.tile(np.array([[1.0, 0.0]], np.float32), (16, 1))  # everyone full speed straight ahead
        collisions = 0
        for _ in range(60):
            raw = action_to_velocity(full, env.world.limits)
            out = shielded(env, full, first=4) if filtered else raw
            np.testing.assert_array_equal(out[:4], raw[:4])  # the teacher-driven envs are left alone
            assert (out[:, 0] <= raw[:, 0] + 1e-12).all() and (np.abs(out[:, 1]) <= np.abs(raw[:, 1]) + 1e-12).all()
            *_, outcomes = env.step_velocity(out)
            collisions += sum(o.collision for o in outcomes if o.env >= 4)
        return collisions

    # the filter works from the noisy scan while collisions are judged on the true map, so it is not a
    # guarantee in training; it still removes most of them
    unfiltered, filtered = run(False), run(True)
    assert unfiltered >= 8 and filtered <= unfiltered // 2, (unfiltered, filtered)
    # a DAgger run through the filter trains and records the option on its card
    train(TrainConfig(total_steps=8 * 10, seed=2, imitation_until=8 * 10, shield_in_loop=True, **SMALL), tmp_path / "s", quiet=True)
    assert json.loads((tmp_path / "s" / "card.json").read_text())["config"]["shield_in_loop"] is True


def test_fine_tune_starts_from_exported_weights_with_the_configured_teacher(tmp_path):
    from navcore.cerebellum.policy import NetConfig, load_actor
    from navcore.cerebellum.train import teacher_config

    # export a small run's actor, start a second run from it: before any update it acts identically
    train(TrainConfig(total_steps=8 * 20, seed=2, imitation_until=8 * 20, **SMALL), tmp_path / "a", quiet=True)
    src = tmp_path / "a" / "policy.npz"
    cfg = TrainConfig(seed=9, **SMALL)
    agent = SAC(cfg)
    load_actor(agent.encoder, agent.actor, src)
    ref = NumpyPolicy(src)
    rng = np.random.default_rng(4)
    phi = np.sort(rng.uniform(-np.pi, np.pi, (1, N_SECTORS))).astype(np.float32)
    d = rng.uniform(0.3, 4.0, (1, N_SECTORS)).astype(np.float32)
    state = rng.normal(0, 0.5, (1, STATE_DIM)).astype(np.float32)
    state[0, 9:12] = (0.3, 0.2, 0.25)
    mine = agent.act({"phi": phi, "d": d, "state": state}, deterministic=True)[0]
    np.testing.assert_allclose(mine, ref.act(phi[0].astype(np.float64), d[0].astype(np.float64), state[0, 9:12].astype(np.float64),
                                             state[0].astype(np.float64)), atol=1e-4)
    # a network of another shape is a clear error
    small = SAC(TrainConfig(net=NetConfig(point_hidden=16), **SMALL))
    with pytest.raises(ValueError, match="layer 0"):
        load_actor(small.encoder, small.actor, src)
    # the run records where it started, and the teacher options reach the teacher
    log = train(TrainConfig(total_steps=8 * 10, seed=2, imitation_until=8 * 10, **SMALL), tmp_path / "b", quiet=True, init=src)
    assert log["init"] == "policy.npz"
    # a fine-tune may start every group on a later curriculum stage; the card records where they ended
    train(TrainConfig(total_steps=8 * 10, seed=2, start_stage=2, **{**SMALL, "map_cells": 256}), tmp_path / "c", quiet=True, init=src)
    card = json.loads((tmp_path / "c" / "card.json").read_text())
    assert all(s >= 2 for s in card["final_stage_per_group"].values())
    assert card["config"]["start_stage"] == 2
    t = teacher_config(TrainConfig(teacher_horizon=1.0, teacher_w_clearance=0.15, teacher_v_samples=7, teacher_w_samples=17,
                                   teacher_w_heading=0.3))
    assert (t.horizon_base, t.w_clearance, t.v_samples, t.w_samples, t.w_heading) == (1.0, 0.15, 7, 17, 0.3)
    assert teacher_config(TrainConfig()).w_heading == 0.0  # off unless asked for, as for the shipped weights


def test_fine_tune_options_warmup_visible_subgoals_and_short_bodies(tmp_path):
    from dataclasses import replace

    from navcore.cerebellum.curriculum import sample_body

    train(TrainConfig(total_steps=8 * 20, seed=2, imitation_until=8 * 20, **SMALL), tmp_path / "a", quiet=True)
    src = tmp_path / "a" / "policy.npz"
    ref = np.load(src)
    # a DAgger warm-up longer than the run: states are collected and labelled, the actor is never fitted
    opts = dict(total_steps=8 * 10, seed=2, imitation_until=8 * 10, visible_subgoal_share=1.0, body_min_length=0.1)
    log = train(TrainConfig(imitation_warmup=10**6, **opts, **SMALL), tmp_path / "w", quiet=True, init=src)
    assert all(row["updates"] == 0 for row in log["rows"])
    same = np.load(tmp_path / "w" / "policy.npz")
    assert all(np.array_equal(ref[k], same[k]) for k in ref.files)
    card = json.loads((tmp_path / "w" / "card.json").read_text())["config"]
    assert (card["imitation_warmup"], card["visible_subgoal_share"], card["body_min_length"]) == (10**6, 1.0, 0.1)
    # a warm-up shorter than the run: the regression starts once the data set holds that many transitions
    log = train(TrainConfig(imitation_warmup=8 * 5, **opts, **SMALL), tmp_path / "v", quiet=True, init=src)
    assert log["rows"][-1]["updates"] > 0
    moved = np.load(tmp_path / "v" / "policy.npz")
    assert not all(np.array_equal(ref[k], moved[k]) for k in ref.files)
    # the sampler gives a share of the episodes with a path the visible sub-goal rule, and none by default
    curriculum = Curriculum()
    rng = np.random.default_rng(5)
    for share, want in ((1.0, True), (0.0, False)):
        sample = stage_sampler(curriculum, STAGES, BodyRange(), 0.0, map_cells=128, visible_share=share)
        specs = [sample(0, rng) for _ in range(12)]
        assert all(s.visible_subgoal == (want and not s.direct) for s in specs)
        assert any(not s.direct for s in specs)
    # a visible-sub-goal episode steps like any other, its sub-goal handed a lookahead on (or the goal)
    env = NavEnv(4, stage_sampler(curriculum, STAGES, BodyRange(), 0.0, map_cells=128, visible_share=1.0), seed=1,
                 grid_shape=(128, 128))
    env.reset()
    for _ in range(5):
        env.step(np.tile(np.array([[0.5, 0.0]], np.float32), (4, 1)))
    assert np.isfinite(env.subgoal).all() and env.visible[~env.direct].all()
    # the shorter body range reaches below the default's 0.2 m
    short = replace(BodyRange(), length=(0.1, BodyRange().length[1]))
    lengths = [sum(sample_body(rng, 0, short)[:2]) for _ in range(200)]
    assert min(lengths) < 0.2 <= BodyRange().length[0] and min(lengths) >= 0.1
