"""The closed loop over a small box world (no simulator): events, control hooks, faults."""

import math
import threading
import time
from collections import deque

import pytest

from navcore.cerebrum.config import CerebrumConfig
from navcore.cerebrum.fakes import Box, BoxRobot, BoxVLM, ScriptedVLM, room_world
from navcore.events import EVENT_TYPES, EventBus
from navcore.navigator import MissionControl, Navigator, NavigatorOptions
from navcore.planners import PlannerError, make_planner
from navcore.types import Goal, GoalError, Pose2D

CHAIR, TABLE = 5, 6


def _setup(max_steps=200, vlm=None, realtime=False):
    world = room_world(6.0, [Box(4.5, 4.5, 5.0, 5.0, 0.6, CHAIR, "chair", (200, 0, 0)),
                             Box(2.5, 0.5, 3.5, 1.0, 0.8, TABLE, "table", (0, 200, 0))])
    robot = BoxRobot(world, Pose2D(1.0, 1.0, math.pi))
    vlm = vlm or BoxVLM(robot, {CHAIR: "chair", TABLE: "table"}, {CHAIR})
    nav = Navigator(robot, vlm, make_planner("fmm", robot.embodiment), CerebrumConfig(),
                    NavigatorOptions(max_steps=max_steps, realtime=realtime))
    bus = EventBus()
    events = []
    bus.subscribe(lambda e, blobs: events.append((e, dict(blobs))))
    return robot, nav, bus, events


def test_loop_finds_the_chair_and_every_decision_is_an_event():
    robot, nav, bus, events = _setup()
    outcome, result = nav.run(Goal("category", category="chair"), bus)
    assert outcome.called_stop and outcome.end_reason == "stopped_at_goal"
    # stopped within 1 m of the chair's surface (box [4.5, 5] x [4.5, 5])
    p = robot.pose
    d = math.hypot(max(4.5 - p.x, 0, p.x - 5.0), max(4.5 - p.y, 0, p.y - 5.0))
    assert d <= 1.0
    types = [e.type for e, _ in events]
    assert set(types) <= set(EVENT_TYPES)
    for needed in ("mission.status", "step", "map.update", "detections", "verification", "cooldown",
                   "scene_graph", "target", "vlm.call", "mission.result"):
        assert needed in types, needed
    assert [e.seq for e, _ in events] == list(range(1, len(events) + 1))
    # the first map arrives before the robot moves, with its PNG beside it
    first_map = types.index("map.update")
    assert first_map < types.index("step")
    ev, blobs = events[first_map]
    assert blobs[ev.data["map_ref"]][:4] == b"\x89PNG"
    # every verification carries its stage, verdict and the frame it judged
    for ev, blobs in events:
        if ev.type == "verification" and ev.data["frame_ref"]:
            assert ev.data["frame_ref"] in blobs
    goal_targets = [e.data for e, _ in events if e.type == "target" and e.data["source"] == "goal"]
    assert goal_targets and "stage 2" in goal_targets[0]["reason"]
    assert types[-1] == "mission.status" and events[-1][0].data["status"] == "succeeded"
    for ev, _ in events:
        ev.payload()  # every payload validates against its model


def test_bad_goals_are_refused_before_anything_moves():
    robot, nav, bus, events = _setup()
    start = robot.pose
    with pytest.raises(GoalError, match="non-empty"):
        nav.run(Goal("text", text="   "), bus)
    with pytest.raises(GoalError, match="at least 32 px"):
        import numpy as np

        nav.run(Goal("image", image=np.zeros((10, 10, 3), np.uint8)), bus)
    with pytest.raises(GoalError):
        nav.run(Goal("category", category="!!!"), bus)
    assert robot.pose == start and not any(e.type == "step" for e, _ in events)


def test_cancel_ends_the_mission_as_canceled():
    robot, nav, bus, events = _setup(max_steps=400)
    control = MissionControl()
    bus.subscribe(lambda e, b: control.cancel() if e.type == "step" and e.data["step"] == 5 else None)
    outcome, result = nav.run(Goal("category", category="sofa"), bus, control)
    assert outcome.end_reason == "canceled" and result.failure_cause == "canceled"
    assert outcome.steps <= 7


def test_pause_blocks_until_resume():
    robot, nav, bus, events = _setup(max_steps=30)
    control = MissionControl()
    paused_at = {}

    def sub(e, b):
        if e.type == "step" and e.data["step"] == 3 and "t" not in paused_at:
            control.pause()
            paused_at["t"] = time.monotonic()
            threading.Timer(0.4, control.resume).start()

    bus.subscribe(sub)
    t0 = time.monotonic()
    nav.run(Goal("category", category="sofa"), bus, control)
    statuses = [e.data["status"] for e, _ in events if e.type == "mission.status"]
    assert "paused" in statuses
    assert time.monotonic() - t0 >= 0.4


def test_vlm_failure_mid_episode_continues_on_geometry():
    vlm = ScriptedVLM(detections=deque([[]] * 3))
    vlm.scene = deque()
    robot, nav, bus, events = _setup(max_steps=40, vlm=vlm)

    # every detect call after the third fails like a dead server
    orig = vlm.detect

    def detect(image, profile):
        dets, call = orig(image, profile)
        if vlm.count("detect") > 3:
            call.error = "connection refused"
        return dets, call

    vlm.detect = detect
    outcome, result = nav.run(Goal("category", category="chair"), bus)
    msgs = [e.data["message"] for e, _ in events if e.type == "mission.status"]
    assert any("continuing on geometric exploration" in m for m in msgs)
    assert any(e.type == "vlm.call" and e.data["error"] for e, _ in events)
    assert outcome.path_length > 1.0  # it kept exploring


def test_realtime_mode_runs_rounds_in_a_worker_and_applies_them_later():
    robot, nav, bus, events = _setup(max_steps=120, realtime=True)
    nav.opt.step_period_s = 0.0
    outcome, _ = nav.run(Goal("category", category="chair"), bus)
    assert outcome.called_stop


def test_unknown_planner_is_a_clear_error():
    from navcore.embodiment import PRESETS

    with pytest.raises(PlannerError, match="unknown planner"):
        make_planner("astar", PRESETS["habitat"])


def test_velocity_mode_look_around_gives_way_when_turning_in_place_is_blocked():
    from navcore.types import ActResult, VelocityCommand

    class WedgedRobot(BoxRobot):
        """Turning in place always scrapes; driving works."""

        def act(self, command):
            if isinstance(command, VelocityCommand) and not command.stop and command.v == 0.0 and command.w != 0.0:
                self.turns.append(command.w)
                return ActResult(collided=True, moved=0.0)
            return super().act(command)

    class RecordingPlanner:
        discrete = False
        last_status = "ok"

        def __init__(self):
            self.calls = 0

        def plan(self, observation, target_xy, bev_map):
            self.calls += 1
            return VelocityCommand(0.0, 0.0)

    world = room_world(6.0, [Box(4.5, 4.5, 5.0, 5.0, 0.6, CHAIR, "chair", (200, 0, 0))])
    robot = WedgedRobot(world, Pose2D(1.0, 1.0, 0.0))
    robot.turns = []
    planner = RecordingPlanner()
    nav = Navigator(robot, BoxVLM(robot, {CHAIR: "chair"}, {CHAIR}), planner, CerebrumConfig(),
                    NavigatorOptions(max_steps=30))
    nav.run(Goal("category", category="chair"), EventBus())
    assert robot.turns[:2] == [robot.embodiment.w_max * 0.5, -robot.embodiment.w_max * 0.5]  # the other way first
    assert planner.calls > 0  # the look-around ended and the planner took over
