"""The full cerebrum + cerebellum loop in continuous control (10 Hz velocity commands) on a simulator house."""

import pytest

from navcore.evaluate import EvalOptions, run_episode
from navcore.sim.episodes import generate_episodes
from navcore.sim.world import World


@pytest.fixture(scope="module")
def episode():
    return generate_episodes("objectnav", range(1000, 1001), 1, rng_seed=0)[0]


def test_drl_planner_drives_a_rectangle_body_to_the_goal_without_scraping(episode, monkeypatch):
    # go2 is a 0.70 x 0.31 m rectangle: turning in place sweeps its corners. The navigator's look-around
    # spin used to scrape walls here (bumps counted as collisions); it now asks the planner's safety
    # filter first and turns the other way.
    commands = []
    step = World.step_velocity

    def record(self, v, w):
        commands.append((v, w))
        return step(self, v, w)

    monkeypatch.setattr(World, "step_velocity", record)
    row = run_episode(episode, EvalOptions(task="objectnav", planner="drl", robot="go2", max_steps=600))
    assert commands, "continuous mode drives with velocity commands"
    assert all(abs(v) <= 0.6 + 1e-9 and abs(w) <= 1.2 + 1e-9 for v, w in commands)  # go2's limits
    assert row["collisions"] == 0
    assert row["success"], row


def test_the_closed_loop_repeats_exactly_within_a_process(episode):
    """The same episode twice in one process: every figure identical (no state carried from one episode
    to the next in the cerebrum, the simulator or the planner; the closed-loop rows are comparable)."""
    opts = EvalOptions(task="objectnav", planner="drl", robot="habitat", max_steps=120)  # 12 s of driving
    keys = ("success", "steps", "path_length", "distance_to_goal", "collisions", "vlm_calls", "failure_cause")
    first, second = (run_episode(episode, opts) for _ in range(2))
    assert {k: first[k] for k in keys} == {k: second[k] for k in keys}
