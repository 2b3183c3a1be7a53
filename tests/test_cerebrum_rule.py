"""The rule layer with a scripted VLM: cooldown sequences and two-stage verification."""

import math
from collections import deque
from dataclasses import replace

import numpy as np
import pytest

from navcore.cerebrum.config import CerebrumConfig
from navcore.cerebrum.fakes import Box, BoxRobot, ScriptedVLM, room_world
from navcore.cerebrum.rounds import run_round
from navcore.cerebrum.rule import RuleLayer
from navcore.cerebrum.scene_graph import SceneGraph
from navcore.cerebrum.semantic import SemanticMap, lift_detection
from navcore.cerebrum.spatial import SpatialLayer
from navcore.embodiment import PRESETS
from navcore.events import CooldownData, MissionStatusData, TargetData, VerificationData
from navcore.types import ContextRelation, Detection, Pose2D, TargetProfile

RED, BLUE = 5, 6


def _scene(near=True):
    # two chairs in view: a red one (the target) and a blue distractor; close enough to be "good views"
    x = 2.6 if near else 5.0
    world = room_world(7.0, [
        Box(x, 2.2, x + 0.5, 2.7, 0.9, RED, "chair", (200, 30, 30)),
        Box(x, 3.5, x + 0.5, 4.0, 0.9, BLUE, "chair", (30, 30, 200)),
    ])
    robot = BoxRobot(world, Pose2D(1.0, 3.1, 0.0))
    return robot, robot.observe()


def _box_of(robot, box_id):
    vs, us = np.nonzero(robot.last_ids == box_id)
    return (float(us.min()), float(vs.min()), float(us.max() + 1), float(vs.max() + 1))


def _rule(obs, cfg=None, profile=None):
    cfg = cfg or CerebrumConfig()
    cfg = replace(cfg, rule=replace(cfg.rule, initial_spin=False))
    spatial = SpatialLayer(cfg, PRESETS["habitat"], obs.pose)
    spatial.update(obs)
    sem = SemanticMap(cfg.rule)
    rule = RuleLayer(cfg, profile or TargetProfile("chair", {"color": "red"}), spatial, sem, SceneGraph(sem.nodes))
    return rule


def _drive(rule, vlm, obs, steps):
    rounds = []
    for step in range(steps):
        if rule.wants_round(step):
            rounds.append(step)
            rule.apply(run_round(vlm, rule.make_request(obs, step)), step)
    return rounds


def test_cooldown_after_absent_waits_t_long_steps():
    robot, obs = _scene()
    vlm = ScriptedVLM()  # no detections at all: target absent every round
    cfg = CerebrumConfig(waypoint=replace(CerebrumConfig().waypoint, enabled=False))
    rule = _rule(obs, replace(cfg, rule=replace(cfg.rule, redundant_view=0.0)))  # the paper's cooldown alone
    t_long = rule.rc.t_long
    rounds = _drive(rule, vlm, obs, 12)
    assert rounds == list(range(0, 12, t_long + 1))
    cds = [e.payload for e in rule.outbox if isinstance(e.payload, CooldownData)]
    assert all(c.kind == "long" and c.steps == t_long for c in cds)


def test_no_cooldown_ablation_queries_every_step():
    robot, obs = _scene()
    rule = _rule(obs, CerebrumConfig.for_ablation("no_cooldown"))
    assert _drive(rule, ScriptedVLM(), obs, 6) == [0, 1, 2, 3, 4, 5]


def test_stage1_yes_stage2_no_distractor_then_the_target_commits():
    robot, obs = _scene()
    red, blue = _box_of(robot, RED), _box_of(robot, BLUE)
    # the blue distractor is listed first and is bigger on screen in neither case: order by area
    dets = [Detection(blue, "chair", 0.9), Detection(red, "chair", 0.8)]
    vlm = ScriptedVLM(detections=deque([dets, dets]), scene=deque(["yes", "yes"]),
                      instance=deque(["no", "yes"]))
    rule = _rule(obs)
    rule.apply(run_round(vlm, rule.make_request(obs, 0)), 0)
    # round 1: stage 1 said yes; stage 2 rejected the first crop and accepted the second
    answers = [e for e in vlm.log if e[0] == "verify_instance"]
    assert [a[2] for a in answers] == ["no", "yes"]
    assert rule.mode == "approach"
    committed = rule.committed
    assert committed is not None
    # the committed node is the red chair: its position lies at the red box
    assert 2.4 < committed.position[0] < 3.2 and 2.1 < committed.position[1] < 2.8
    states = {n.node_id: n.state for n in rule.semantic.nodes.values()}
    assert sorted(states.values()) == ["rejected", "verified"]
    ver = [e.payload for e in rule.outbox if isinstance(e.payload, VerificationData)]
    assert [(v.stage, v.verdict) for v in ver] == [(1, "yes"), (2, "no"), (2, "yes")]
    tgt = [e.payload for e in rule.outbox if isinstance(e.payload, TargetData)][-1]
    assert tgt.source == "goal" and tgt.node_id == committed.node_id and "stage 2" in tgt.reason


def test_stage2_mismatch_waits_t_short_and_the_rejected_node_is_not_asked_again():
    robot, obs = _scene()
    blue = _box_of(robot, BLUE)
    dets = [Detection(blue, "chair", 0.9)]
    vlm = ScriptedVLM(detections=deque([dets] * 5), scene=deque(["yes"] * 5), instance=deque(["no"] * 5))
    rule = _rule(obs)
    rule.apply(run_round(vlm, rule.make_request(obs, 0)), 0)
    assert rule.cooldown_until == 1 + rule.rc.t_short
    cd = [e.payload for e in rule.outbox if isinstance(e.payload, CooldownData)][-1]
    assert cd.kind == "short"
    rule.apply(run_round(vlm, rule.make_request(obs, rule.cooldown_until)), rule.cooldown_until)
    # the blue chair was rejected from a good view: no second stage-2 call for it
    assert vlm.count("verify_instance") == 1
    assert rule.mode == "explore"


def test_stage1_no_skips_stage2_and_counts_as_absent():
    robot, obs = _scene()
    dets = [Detection(_box_of(robot, RED), "chair", 0.9)]
    vlm = ScriptedVLM(detections=deque([dets]), scene=deque(["no"]))
    rule = _rule(obs)
    rule.apply(run_round(vlm, rule.make_request(obs, 0)), 0)
    assert vlm.count("verify_instance") == 0
    assert rule.cooldown_until == 1 + rule.rc.t_long


def test_single_stage_commits_on_detection_without_verification():
    robot, obs = _scene()
    dets = [Detection(_box_of(robot, BLUE), "chair", 0.9)]
    vlm = ScriptedVLM(detections=deque([dets]))
    rule = _rule(obs, CerebrumConfig.for_ablation("single_stage"))
    rule.apply(run_round(vlm, rule.make_request(obs, 0)), 0)
    assert rule.mode == "approach"
    assert vlm.count("verify_scene") == 0 and vlm.count("verify_instance") == 0


def _far_commit_then_no_from_closer():
    robot, obs = _scene(near=False)
    red = _box_of(robot, RED)
    vlm = ScriptedVLM(detections=deque([[Detection(red, "chair", 0.9)]]), scene=deque(["yes"]),
                      instance=deque(["yes"]))
    rule = _rule(obs)
    rule.apply(run_round(vlm, rule.make_request(obs, 0)), 0)
    node = rule.committed
    assert node is not None and rule.records[node.node_id].needs_reverify
    # right next to the node the rule still refuses to stop before the second look
    near = Pose2D(node.position[0] - 0.5, node.position[1], 0.0)
    assert not rule.should_stop(near)
    # closer now: the robot sees the chair again and stage 2 says no
    robot.pose = Pose2D(3.5, 2.45, 0.0)
    obs2 = robot.observe()
    rule.spatial.update(obs2)
    vlm.detections.append([Detection(_box_of(robot, RED), "chair", 0.9)])
    vlm.instance.append("no")
    assert rule.wants_round(1)
    rule.apply(run_round(vlm, rule.make_request(obs2, 1)), 1)
    assert rule.committed is None and rule.mode == "explore"
    # one "no" against one "yes" is a dispute, not a rejection: the node stays a candidate ...
    assert node.state == "candidate"
    reasons = [e.payload.reason for e in rule.outbox if isinstance(e.payload, TargetData)]
    assert any("disputed" in r for r in reasons)
    return rule, robot, vlm, node


def test_far_commit_is_reverified_from_closer_and_a_no_drops_it():
    _far_commit_then_no_from_closer()


@pytest.mark.parametrize("third", ["no", "yes"])
def test_a_disputed_node_is_decided_by_the_next_stage2_answer(third):
    rule, robot, vlm, node = _far_commit_then_no_from_closer()
    obs = robot.observe()
    # ... and is asked again on the next round that sees it (it is not skipped like a rejected node)
    vlm.detections.append([Detection(_box_of(robot, RED), "chair", 0.9)])
    vlm.scene.append("yes")
    vlm.instance.append(third)
    step = 10
    assert rule.wants_round(step)
    rule.apply(run_round(vlm, rule.make_request(obs, step)), step)
    if third == "no":  # two good-view "no" against one "yes": rejected for the rest of the episode
        assert node.state == "rejected" and rule.committed is None
        vlm.detections.append([Detection(_box_of(robot, RED), "chair", 0.9)])
        vlm.scene.append("yes")
        n_calls = len(vlm.log)
        rule.apply(run_round(vlm, rule.make_request(obs, step + 5)), step + 5)
        assert all(name != "verify_instance" for name, *_ in vlm.log[n_calls:])
    else:  # two "yes" against one "no": the goal again, from a good view (no further re-verification)
        assert rule.committed is node and node.state == "verified"
        assert not rule.records[node.node_id].needs_reverify


def test_vlm_failure_is_an_event_and_exploration_goes_on():
    robot, obs = _scene()
    dets = [Detection(_box_of(robot, RED), "chair", 0.9)]
    vlm = ScriptedVLM(detections=deque([dets]), scene=deque(["unknown"]))
    rule = _rule(obs)
    rule.apply(run_round(vlm, rule.make_request(obs, 0)), 0)
    msgs = [e.payload.message for e in rule.outbox if isinstance(e.payload, MissionStatusData)]
    assert any("VLM call failed" in m for m in msgs)
    assert rule.mode == "explore"
    t = rule.choose_target(1)
    assert t.source in ("frontier", "none")


def test_lifting_uses_robust_depth_not_the_box_corner():
    robot, obs = _scene()
    x1, y1, x2, y2 = _box_of(robot, RED)
    # a box padded well past the chair: its corners see the far wall, its centre the chair
    padded = Detection((x1 - 6, y1 - 6, x2 + 6, y2 + 6), "chair")
    lf = lift_detection(padded, obs)
    assert lf is not None
    assert lf.distance == pytest.approx(1.6, abs=0.15)  # chair front face at x = 2.6, camera at x = 1.0


def test_sightings_merge_by_label_and_distance():
    robot, obs = _scene()
    sem = SemanticMap(CerebrumConfig().rule)
    red = Detection(_box_of(robot, RED), "chair")
    blue = Detection(_box_of(robot, BLUE), "chair")
    for _ in range(3):
        sem.add(lift_detection(red, obs), obs)
    sem.add(lift_detection(blue, obs), obs)
    sem.add(lift_detection(Detection(red.box, "backpack"), obs), obs)  # other label, same place
    assert len(sem.nodes) == 3
    red_node = max(sem.nodes.values(), key=lambda n: len(n.views))
    assert len(red_node.views) == 3


def test_text_goal_context_from_the_scene_graph_can_veto_a_stage2_yes():
    robot, obs = _scene()
    prof = TargetProfile("chair", context=[ContextRelation("next to", "bed")])
    rule = _rule(obs, profile=prof)
    red = Detection(_box_of(robot, RED), "chair")
    node = rule.semantic.add(lift_detection(red, obs), obs)
    rule.semantic.add(lift_detection(red, obs), obs)
    # a bed known 5 m away from the chair
    from navcore.types import SemanticNode
    rule.semantic.nodes["bed"] = SemanticNode("bed", "bed", (node.position[0] + 5, node.position[1], 0.3), (1.5, 1.5, 0.5))
    verdict, why = rule.graph.context_check(node, prof)
    assert verdict == "contradicted" and "5.0 m" in why
    rule.semantic.nodes["bed"].position = (node.position[0] + 1.0, node.position[1], 0.3)
    assert rule.graph.context_check(node, prof)[0] == "supported"


def test_exploration_exhausted_when_nothing_is_left():
    # a closed, fully seen tiny map: no frontier, no waypoint
    robot, obs = _scene()
    rule = _rule(obs)
    rule.spatial.bev.grid[:] = 2
    ix, iy = rule.spatial.bev.world_to_cell(1.0, 3.1)
    rule.spatial.bev.grid[iy - 5:iy + 5, ix - 5:ix + 5] = 1
    rule.spatial.bev.version += 1
    n = rule.cfg.frontier.exhausted_after
    for step in range(n - 1):
        rule.choose_target(step)
    assert rule.mode == "explore"  # a full turn in place before giving up
    rule.choose_target(n)
    assert rule.mode == "done" and rule.end_reason == "exploration_exhausted"
    assert math.isfinite(rule.spatial.geodesic_to(1.0, 3.1))


def test_an_exploration_target_is_given_up_when_the_robot_stays_put():
    # swaying in place at a frontier it cannot clear from there (the planner says at_goal every step), or
    # wedged against furniture: after still_steps the frontier is blacklisted and exploration moves on
    robot, obs = _scene()
    rule = _rule(obs)
    t = rule.choose_target(0)
    assert t.source == "frontier"
    n = rule.rc.still_steps
    for step in range(1, n + 1):  # the first report anchors the spot
        rule.report_progress(step, obs.pose, "at_goal", 0.0)
    assert rule.target.source == "frontier" and not rule.spatial.frontier_blacklist
    rule.report_progress(n + 1, obs.pose, "at_goal", 0.0)
    assert rule.spatial.frontier_blacklist == [(t.x, t.y)]
    reasons = [e.payload.reason for e in rule.outbox if isinstance(e.payload, TargetData)]
    assert any("stayed within" in r for r in reasons)
    # looking around in place does not count toward it
    rule.choose_target(n + 2)
    rule.target.spin = True
    for step in range(n + 2, 3 * n):
        rule.report_progress(step, obs.pose, "ok", None)
    assert len(rule.spatial.frontier_blacklist) == 1


def test_a_round_marks_its_frame_looked_only_when_detect_answered():
    robot, obs = _scene()
    rule = _rule(obs)
    bev = rule.spatial.bev
    ok = ScriptedVLM()
    rule.apply(run_round(ok, rule.make_request(obs, 0)), 0)
    looked = bev.looked.copy()
    assert looked[bev.world_to_cell(2.0, 3.1)[::-1]]  # 1 m ahead, in view
    assert not looked[bev.world_to_cell(0.3, 3.1)[::-1]]  # behind the camera

    class DownVLM(ScriptedVLM):
        def detect(self, image, profile):
            dets, call = super().detect(image, profile)
            return [], replace(call, error="connection refused")

    rule2 = _rule(obs)
    rule2.apply(run_round(DownVLM(), rule2.make_request(obs, 0)), 0)
    assert not rule2.spatial.bev.looked.any()


def test_with_no_frontier_left_the_robot_goes_to_look_at_what_it_only_mapped():
    robot, obs = _scene()
    rule = _rule(obs)
    bev = rule.spatial.bev
    # a closed 4 x 2 m room, all mapped; the detector looked at its left half only
    bev.grid[:] = 2
    X, Y = np.meshgrid(*bev.cell_to_world(np.arange(bev.shape[1]), np.arange(bev.shape[0])))
    room = (X > 0.5) & (X < 4.5) & (Y > 2.1) & (Y < 4.1)
    bev.grid[room] = 1
    bev.looked[:] = room & (X < 2.0)
    bev.version += 1
    t = rule.choose_target(0)
    assert t.source == "frontier" and "never looked at" in t.reason
    assert 1.5 <= t.x <= 2.2
    bev.looked[:] = True  # now it has looked everywhere: exhausted after the usual turn in place
    for step in range(1, 40):
        rule._last_frontier_step = -10**9
        rule.choose_target(step)
        if rule.mode == "done":
            break
    assert rule.mode == "done" and rule.end_reason == "exploration_exhausted"



def _committed_from_a_good_view():
    """A rule layer that committed the red chair from a good view (no re-verification due), and the node."""
    robot, obs = _scene()
    dets = [Detection(_box_of(robot, RED), "chair", 0.9)]
    rule = _rule(obs)
    rule.apply(run_round(ScriptedVLM(detections=deque([dets]), scene=deque(["yes"]), instance=deque(["yes"])),
                        rule.make_request(obs, 0)), 0)
    return rule, rule.committed


def test_stops_as_close_as_the_map_allows_after_the_planner_says_so_for_a_while():
    # a node the robot cannot get within stop_distance of (it stands behind furniture in the inflated map): the
    # planner reports "at_goal" where it is; the rule stops after closest_patience such steps, not at once, and
    # a step that was not "at_goal" restarts the count (traced: a robot sat 425 steps 1.1 m from a TV)
    rule, node = _committed_from_a_good_view()
    assert node is not None and not rule.records[node.node_id].needs_reverify
    far = Pose2D(node.position[0] - 1.2, node.position[1], 0.0)  # beyond success_distance of the surface point
    assert not rule.should_stop(far)  # not at goal: keep approaching
    patience = rule.rc.closest_patience
    assert [rule.should_stop(far, planner_at_goal=True) for _ in range(patience - 1)] == [False] * (patience - 1)
    assert not rule.should_stop(far)  # the planner moved again: the count starts over
    assert [rule.should_stop(far, planner_at_goal=True) for _ in range(patience)] == [False] * (patience - 1) + [True]
    reasons = [e.payload.reason for e in rule.outbox if isinstance(e.payload, TargetData)]
    assert "as close as the map allows" in reasons[-1]


def test_a_view_with_nothing_new_waits_for_a_new_view_or_revisit_steps():
    robot, obs = _scene()
    vlm = ScriptedVLM()
    rule = _rule(obs, CerebrumConfig(waypoint=replace(CerebrumConfig().waypoint, enabled=False)))
    rc = rule.rc
    assert rule.spatial.bev.frame_novelty(rule.cfg.frontier.look_range) == 1.0  # nothing looked at yet
    # the robot stands still: after the first round the same frame is redundant, rounds come every revisit_steps
    rounds = _drive(rule, vlm, obs, 2 * rc.revisit_steps + 1)
    assert rounds == [0, rc.revisit_steps, 2 * rc.revisit_steps]
    views = [e.payload for e in rule.outbox if isinstance(e.payload, CooldownData) and e.payload.kind == "view"]
    assert len(views) == 2 and views[0].until_step == rc.revisit_steps  # one event per wait, not one per step
    # the robot turns to face the unseen half of the room: a new view gets its round when the cooldown ends
    robot.pose = Pose2D(robot.pose.x, robot.pose.y, math.pi)
    obs2 = robot.observe()
    rule.spatial.update(obs2)
    assert rule.spatial.bev.frame_novelty(rule.cfg.frontier.look_range) > rc.redundant_view
    step = 2 * rc.revisit_steps + rc.t_long + 1
    assert rule.wants_round(step)
    # the no_cooldown ablation asks on every step, redundant or not
    rule2 = _rule(obs, CerebrumConfig.for_ablation("no_cooldown"))
    assert _drive(rule2, vlm, obs, 4) == [0, 1, 2, 3]


def test_the_at_goal_count_starts_over_with_each_approach():
    # steps "at_goal" during one approach must not count toward the next one (a goal dropped and another
    # committed later): the new approach gets its own closest_patience
    rule, node = _committed_from_a_good_view()
    far = Pose2D(node.position[0] - 1.2, node.position[1], 0.0)
    patience = rule.rc.closest_patience
    assert not any(rule.should_stop(far, planner_at_goal=True) for _ in range(patience - 1))
    rule.mode = "explore"  # the goal was dropped ...
    assert not rule.should_stop(far, planner_at_goal=True)
    rule.mode = "approach"  # ... and a node committed again
    assert not rule.should_stop(far, planner_at_goal=True)
