"""Short end-to-end episodes in the embedded simulator with the `perfect` simulated VLM."""

import pytest

from navcore.evaluate import EvalOptions, run_episode
from navcore.events import EventBus
from navcore.simrun import SimMission
from navcore.types import Goal, GoalError

sim_episodes = pytest.importorskip("navcore.sim.episodes")
pytest.importorskip("navcore.sim.vlm")


def _nearest(task: str, seeds: range, k: int, max_geodesic: float):
    eps = sim_episodes.generate_episodes(task, seeds, 1, rng_seed=7)
    eps = sorted((e for e in eps if e.geodesic_distance <= max_geodesic), key=lambda e: e.geodesic_distance)
    assert len(eps) >= k, f"need {k} {task} episodes under {max_geodesic} m in seeds {seeds}"
    return eps[:k]


@pytest.mark.slow
def test_short_objectnav_episodes_succeed_with_a_perfect_vlm():
    for ep in _nearest("objectnav", range(200, 212), 2, 3.0):
        row = run_episode(ep, EvalOptions(task="objectnav", vlm_preset="perfect", max_steps=150))
        assert row["success"], row
        assert row["collisions"] == 0 and 0 < row["spl"] <= 1
        assert row["failure_cause"] == ""


@pytest.mark.slow
def test_short_image_goal_episode_succeeds_with_a_perfect_vlm():
    ep = _nearest("iin", range(200, 212), 1, 3.0)[0]
    row = run_episode(ep, EvalOptions(task="iin", vlm_preset="perfect", max_steps=150))
    assert row["success"], row


def test_free_goal_mission_reports_a_judged_result_and_publishes_a_map_first():
    m = SimMission(Goal("category", category="chair"), scene_seed=3, vlm="sim", vlm_preset="perfect", max_steps=20, seed=2)
    assert m.target_ids, "the house has chairs: they are the targets"
    bus = EventBus()
    events = []
    bus.subscribe(lambda e, b: events.append(e))
    result = m.run(bus)
    types = [e.type for e in events]
    assert types.index("map.update") < types.index("step")
    assert types[-2] == "mission.result" and result.steps <= 20
    assert result.geodesic_distance is not None and result.geodesic_distance > 0
    if not result.success:
        assert result.failure_cause  # a documented cause, never empty on failure


def test_bad_goal_is_refused_before_the_world_is_built():
    with pytest.raises(GoalError):
        SimMission(Goal("text", text=""), scene_seed=1)


def test_a_body_that_does_not_fit_the_episode_start_is_moved_to_the_nearest_free_pose():
    from navcore.sim.episodes import generate_episodes
    from navcore.simrun import SimMission, clear_start
    from navcore.types import Goal

    ep = generate_episodes("objectnav", range(1001, 1002), 1)[0]  # made for the habitat body
    m = SimMission(Goal("category", category=ep.object_category), scene=ep.scene(), robot="1.2x0.8",
                   start=ep.start_pose, max_steps=1, publish_maps=False, publish_images=False)
    assert not m.world.collides(m.world.pose)
    assert 0.0 < m.start_moved_m <= 0.6  # it did not fit where the habitat body starts
    assert clear_start(m.world, m.world.pose) == m.world.pose  # a free pose is its own nearest free pose


def test_a_body_boxed_in_at_the_episode_start_is_moved_where_it_can_turn():
    from navcore.embodiment import parse_body
    from navcore.sim.episodes import generate_episodes
    from navcore.sim.world import World
    from navcore.simrun import SimMission, can_turn_in_place, clear_start
    from navcore.types import Goal

    # seed 1001's habitat start: go2 (0.70 x 0.31 m) fits there only turned to one heading, and there it
    # cannot turn (it used to sit out the episode without moving: 21 bumps, "exploration_exhausted")
    ep = generate_episodes("objectnav", range(1001, 1002), 1)[0]
    world = World(ep.scene(), parse_body("go2"), ep.start_pose)
    fits = clear_start(world, ep.start_pose)
    assert fits is not None and (fits.x, fits.y) == (ep.start_pose.x, ep.start_pose.y)
    assert not can_turn_in_place(world, fits)
    m = SimMission(Goal("category", category=ep.object_category), scene=ep.scene(), robot="go2",
                   start=ep.start_pose, max_steps=1, publish_maps=False, publish_images=False)
    assert can_turn_in_place(m.world, m.world.pose)
    assert 0.0 < m.start_moved_m <= 0.6
    # the habitat disc turns wherever it fits: its start is never moved for this
    h = SimMission(Goal("category", category=ep.object_category), scene=ep.scene(), robot="habitat",
                   start=ep.start_pose, max_steps=1, publish_maps=False, publish_images=False)
    assert h.start_moved_m == 0.0 and h.world.pose == ep.start_pose
