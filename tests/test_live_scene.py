"""The viser scene drawn from events: handles updated in place, every layer present, replay at a seq."""

from __future__ import annotations

import pytest
from conftest import free_port

from app.live import COVERAGE_COLOR, STATE_COLORS, LiveScenes
from missions.replay import replay_snapshot
from missions.scripted import ScriptedMission
from missions.store import Store
from navcore.events import EventBus


@pytest.fixture
def scenes(tmp_path):
    port = free_port()
    s = LiveScenes("127.0.0.1", port, 0, tmp_path)
    yield s
    s.stop()


def run_scripted(store: Store, scenes: LiveScenes):
    rec = store.create_mission(goal={"kind": "category", "category": "chair"}, scene={"seed": 0}, robot="go2",
                               planner="fmm", vlm="sim:default", max_steps=40, source="scripted")
    mission = ScriptedMission("chair")
    scenes.live.mission_started(rec, mission.scene)
    bus = EventBus()
    events = []
    bus.subscribe(lambda ev, blobs: store.append_events(rec.id, [ev], blobs))
    bus.subscribe(lambda ev, blobs: scenes.live.on_event(rec.id, ev, blobs))
    bus.subscribe(lambda ev, blobs: events.append(ev))
    map_handles = []
    bus.subscribe(lambda ev, blobs: map_handles.append(scenes.live._map) if ev.type == "map.update" else None)
    mission.run(bus)
    assert not bus.errors, bus.errors
    return store.get_mission(rec.id), mission, events, map_handles


def test_live_scene_draws_every_layer_and_updates_the_map_in_place(tmp_path, scenes):
    store = Store(tmp_path / "data")
    rec, mission, events, map_handles = run_scripted(store, scenes)
    live = scenes.live
    assert live.port != scenes.replay.port
    # one BEV plane for all map updates, textured with the latest map
    assert len(map_handles) >= 5 and all(h is map_handles[0] for h in map_handles)
    last_map = [e for e in events if e.type == "map.update"][-1].data
    assert live._map.image.shape[:2] == (last_map["height"], last_map["width"])
    assert live._map.render_width == pytest.approx(last_map["width"] * last_map["resolution"])
    # frontiers coloured by utility; the chosen one marked
    fr = [e for e in events if e.type == "frontiers"][-1].data
    assert live._frontiers.points.shape == (len(fr["frontiers"]), 3)
    assert len({tuple(c) for c in live._frontiers.colors}) == len(fr["frontiers"]), "distinct utilities, distinct colours"
    assert live._chosen.visible and tuple(live._chosen.position[:2]) == pytest.approx((fr["frontiers"][0]["x"], fr["frontiers"][0]["y"]))
    # coverage frontiers (mapped floor never looked at) have their own colour
    live._draw_frontiers({"frontiers": [{"x": 1.0, "y": 1.0, "utility": 2.0, "size": 9},
                                        {"x": 2.0, "y": 1.0, "utility": 1.0, "size": 9, "coverage": True}], "chosen": 0})
    assert tuple(live._frontiers.colors[1]) == COVERAGE_COLOR and tuple(live._frontiers.colors[0]) != COVERAGE_COLOR
    # the robot at its last pose, its body's footprint, the trajectory, the camera image on the frustum
    last_step = [e for e in events if e.type == "step"][-1].data
    assert tuple(live._robot.position[:2]) == pytest.approx((last_step["x"], last_step["y"]))
    assert tuple(live._footprint.dimensions[:2]) == pytest.approx((0.70, 0.31))  # the go2 body
    assert live._trajectory.points.shape[0] == len([e for e in events if e.type == "step"]) - 1
    assert live._frustum.image is not None and live._frustum.image.ndim == 3
    # semantic nodes coloured by verification state; edges with relation labels
    assert tuple(live._nodes["n1"][0].color) == STATE_COLORS["rejected"]
    assert tuple(live._nodes["n3"][0].color) == STATE_COLORS["verified"]
    assert "verified" in live._nodes["n3"][1].text
    assert live._edges.points.shape[0] == 2 and {lab.text for lab in live._edge_labels} == {"next to"}
    # the goal target and the VLM waypoint
    assert live._target.visible and "goal" in live._target_label.text
    assert len(live._waypoints) == 1
    # the house: every wall and every furniture part, toggleable as one node
    scene = mission.scene
    assert len(live._house_nodes) == len(scene.walls) + sum(len(o.parts) for o in scene.objects)
    assert live._house.visible


def test_replay_draws_the_mission_as_it_was_at_a_sequence_number(tmp_path, scenes):
    store = Store(tmp_path / "data")
    rec, _mission, events, _ = run_scripted(store, scenes)
    steps = [e for e in events if e.type == "step"]
    mid_step = steps[len(steps) // 2]
    snap = replay_snapshot(store, rec, mid_step.seq)
    scenes.show_replay(rec, snap, store.read_blob)
    rp = scenes.replay
    assert snap.seq == mid_step.seq
    assert tuple(rp._robot.position[:2]) == pytest.approx((mid_step.data["x"], mid_step.data["y"]))
    assert rp._trajectory.points.shape[0] == len(steps) // 2  # steps up to and including mid_step, minus one
    assert rp._map is not None and rp._map.visible
    assert "replay at event" in rp._status.content
    # the live scene is untouched by the replay
    assert tuple(scenes.live._robot.position[:2]) == pytest.approx((steps[-1].data["x"], steps[-1].data["y"]))
    # scrubbing back to the start hides what had not happened yet
    snap0 = replay_snapshot(store, rec, 1)  # only the goal-parsing VLM call has happened
    scenes.show_replay(rec, snap0, store.read_blob)
    assert not rp._map.visible and not rp._nodes and not rp._target.visible and not rp._robot.visible
