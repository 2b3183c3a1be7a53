"""The privileged training teacher drives bodies to their goals, and its labels shape the actor."""

import numpy as np
import pytest
import torch

from navcore.cerebellum.curriculum import STAGES, BodyRange, Curriculum
from navcore.cerebellum.env import NavEnv, stage_sampler
from navcore.cerebellum.expert import GeodesicExpert
from navcore.cerebellum.features import N_SECTORS, STATE_DIM
from navcore.cerebellum.train import SAC, Replay, TrainConfig


def _run(env: NavEnv, expert: GeodesicExpert, episodes: int):
    env.reset()
    outs = []
    while len(outs) < episodes:
        outs += env.step(expert.act(env))[-1]
    return outs[:episodes]


def test_teacher_reaches_goals_in_clutter_without_collisions():
    env = NavEnv(8, stage_sampler(Curriculum(), STAGES, BodyRange(), 0.0, fixed_stage=2), seed=3, noise=False)
    outs = _run(env, GeodesicExpert(), 16)
    success = np.mean([o.success for o in outs])
    collision = np.mean([o.collision for o in outs])
    assert success >= 0.75 and collision <= 0.15, (success, collision)


def test_teacher_actions_are_normalised_and_stop_parking():
    env = NavEnv(4, stage_sampler(Curriculum(), STAGES, BodyRange(), 0.0, fixed_stage=0, map_cells=128), seed=1,
                 grid_shape=(128, 128), noise=False)
    env.reset()
    a = GeodesicExpert().act(env)
    assert a.shape == (4, 2) and a.dtype == np.float32
    assert np.all(np.abs(a) <= 1.0)
    # at rest on an open map something other than (v=0, w=0) is always safe
    assert not np.any((a[:, 0] == -1.0) & (a[:, 1] == 0.0))


@pytest.mark.parametrize("qfilter", [False, True])
def test_bc_term_pulls_the_actor_toward_the_teacher(qfilter):
    torch.manual_seed(0)
    cfg = TrainConfig(batch_size=64, bc_qfilter=qfilter)
    agent = SAC(cfg)
    rng = np.random.default_rng(0)
    replay = Replay(256, N_SECTORS, STATE_DIM)
    obs = {"phi": rng.uniform(-3, 3, (256, N_SECTORS)).astype(np.float32),
           "d": rng.uniform(0.5, 5, (256, N_SECTORS)).astype(np.float32),
           "state": rng.uniform(0, 1, (256, STATE_DIM)).astype(np.float32)}
    teacher = np.tile(np.array([[0.8, -0.5]], np.float32), (256, 1))
    # reward the teacher's action so the critic learns to prefer it (a Q-filter then keeps the BC term)
    actions = rng.uniform(-1, 1, (256, 2)).astype(np.float32)
    actions[::2] = teacher[::2]
    reward = -np.linalg.norm(actions - teacher, axis=1).astype(np.float32)
    replay.add(obs, actions, reward, obs, np.ones(256, np.float32), teacher)
    b = replay.sample(rng, 256)
    with torch.no_grad():
        feat = agent.encoder(b["phi"], b["d"], b["state"][:, 9:12])
        before = float(((torch.tanh(agent.actor(feat, b["state"])[0]) - b["teacher"]) ** 2).sum(-1).mean())
    for _ in range(300):
        stats = agent.update(replay.sample(rng, 64), bc_weight=1.0)
    with torch.no_grad():
        feat = agent.encoder(b["phi"], b["d"], b["state"][:, 9:12])
        after = float(((torch.tanh(agent.actor(feat, b["state"])[0]) - b["teacher"]) ** 2).sum(-1).mean())
    assert after < 0.5 * before, (before, after)
    assert 0.0 <= stats["bc_keep"] <= 1.0


def test_house_windows_are_training_maps_from_stage_1():
    from navcore.cerebellum.maps import MAP_SIZE_CELLS, house_grid, house_window

    house = house_grid(5000)
    win = house_window(np.random.default_rng(0), house)
    assert win.shape == (MAP_SIZE_CELLS, MAP_SIZE_CELLS)
    assert 0.25 <= 1.0 - win.occ.mean() < 1.0  # real floor, walls and furniture
    cur = Curriculum()
    cur.stage = [1, 1, 1, 1]
    env = NavEnv(4, stage_sampler(cur, STAGES, BodyRange(), 0.0, house_prob=1.0, house_seeds=[5000, 5001]), seed=2,
                 noise=False)
    env.reset()
    names = [s.grid.name for s in env.specs]
    assert sum(n.startswith("house:") for n in names) >= 3, names  # review episodes (stage 0) stay procedural
