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
