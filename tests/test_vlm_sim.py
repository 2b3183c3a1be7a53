"""The simulated VLM on hand-made ground truth: `perfect` is perfect, the error
rates of `default` converge to their configured values, and its answers read
exactly like a real model's."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from navcore.sim.scene import Door, Room, Scene, SceneObject
from navcore.sim.truth import GroundTruth
from navcore.sim.vlm import SimulatedVLM
from navcore.sim.vlm_presets import DEFAULT, HARD, PRESETS, SimVLMConfig, floor_violations
from navcore.types import (
    CameraIntrinsics,
    CameraSpec,
    ContextRelation,
    Goal,
    Pose2D,
    SemanticNode,
    TargetProfile,
)
from navcore.vlm.answers import parse_profile, parse_verdict
from navcore.vlm.base import VLM
from navcore.vlm.factory import make_vlm
from navcore.vlm.parse import parse_detections, parse_point

W, H = 640, 480
CAMERA = CameraSpec(CameraIntrinsics.from_hfov(W, H, 79.0), height=0.88)
N = 2000  # calls per measured rate: binomial std <= 0.011, so +-0.04 is > 3.5 sigma


def obj(iid, category, color, material, room, pos, size, support=None, near=()):
    return SceneObject(iid, category, color, material, "medium", room, pos, size, support=support, near=list(near))


def make_truth() -> GroundTruth:
    # kitchen on the robot's left (y > 0), bedroom on its right (y < 0); the robot at the origin looks along +x
    rooms = [Room("k", "kitchen", [(-1, 0), (12, 0), (12, 6), (-1, 6)]),
             Room("b", "bedroom", [(-1, -6), (12, -6), (12, 0), (-1, 0)])]
    objects = [
        obj(1, "chair", "red", "wood", "k", (3, 1, 0.45), (0.5, 0.5, 0.9), near=[3]),
        obj(2, "chair", "blue", "fabric", "b", (3, -1, 0.45), (0.5, 0.5, 0.9)),
        obj(3, "dining_table", "brown", "wood", "k", (4, 1.5, 0.375), (0.9, 1.6, 0.75), near=[1]),
        obj(4, "tv_monitor", "black", "plastic", "b", (5, -2, 0.9), (0.2, 1.0, 0.6), support=5),
        obj(5, "dresser", "brown", "wood", "b", (5, -2, 0.3), (0.5, 1.2, 0.6)),
        obj(6, "sofa", "gray", "fabric", "b", (6, -3, 0.4), (0.9, 2.0, 0.85)),
        obj(7, "plant", "green", "ceramic", "k", (2, 2, 0.5), (0.4, 0.4, 1.0)),
        obj(8, "refrigerator", "white", "metal", "k", (10, 5, 0.9), (0.7, 0.7, 1.8)),
        obj(9, "chair", "red", "wood", "b", (7, -1, 0.45), (0.5, 0.5, 0.9)),  # a twin of chair 1
    ]
    scene = Scene("handmade", rooms=rooms, objects=objects, doors=[], bounds=(-1, -6, 12, 6))
    return GroundTruth(scene)


_counter = [0]


def frame(truth: GroundTruth, boxes: dict[int, tuple[int, int, int, int]], depth: dict[int, float] | None = None,
          pose: Pose2D | None = None) -> np.ndarray:
    """Register a synthetic frame: objects painted as rectangles; optional per-object depth (then with camera)."""
    _counter[0] += 1
    rgb = np.full((H, W, 3), _counter[0] % 250, np.uint8)
    rgb[0, :8, 0] = np.frombuffer(np.int64(_counter[0]).tobytes(), np.uint8)  # unique content
    ids = np.zeros((H, W), np.int32)
    dep = None if depth is None else floor_depth()
    for iid, (x1, y1, x2, y2) in boxes.items():
        ids[y1:y2, x1:x2] = iid
        if dep is not None:
            dep[y1:y2, x1:x2] = depth[iid]
    cam = CAMERA if depth is not None else None
    truth.register_frame(rgb, ids, pose=pose or Pose2D(0, 0, 0), camera=cam, depth=dep)
    return rgb


def floor_depth() -> np.ndarray:
    """Depth of a flat floor below the horizon and a far wall above it (pitch 0, camera 0.88 m)."""
    intr = CAMERA.intrinsics
    v = np.arange(H, dtype=np.float64)[:, None] + 0.0 * np.arange(W)[None, :]
    below = v > intr.cy + 2
    d = np.where(below, CAMERA.height * intr.fy / np.maximum(v - intr.cy, 1e-6), 10.0)
    return np.minimum(d, 30.0).astype(np.float32)


SCENE_BOXES = {1: (60, 200, 160, 400), 3: (170, 260, 300, 400), 2: (420, 220, 500, 380),
               4: (520, 100, 600, 160), 7: (320, 300, 340, 330)}


@pytest.fixture
def truth() -> GroundTruth:
    return make_truth()


def rate(flags) -> float:
    flags = list(flags)
    return sum(flags) / len(flags)


# --------------------------------------------------------------------------- presets


def test_default_meets_the_floors_and_hard_is_harder_on_every_line():
    assert floor_violations(DEFAULT) == []
    assert floor_violations(HARD) == []
    assert floor_violations(PRESETS["qwen3vl-32b-2x4090"]) == []
    assert floor_violations(PRESETS["perfect"])  # perfect is, by design, below the floors
    for f in dataclasses.fields(SimVLMConfig):
        harder = f.metadata["harder"]
        a, b = getattr(DEFAULT, f.name), getattr(HARD, f.name)
        if harder == "higher":
            assert b > a, f.name
        elif harder == "lower":
            assert b < a, f.name
        assert f.metadata["doc"], f.name


def test_unknown_preset_is_a_clear_error(truth):
    with pytest.raises(ValueError, match="unknown simulated-VLM preset 'easy'; use one of perfect, default"):
        SimulatedVLM(truth, "easy")
    with pytest.raises(ValueError, match="ground truth"):
        make_vlm("sim")


# --------------------------------------------------------------------------- perfect


def test_perfect_detects_exactly(truth):
    vlm = SimulatedVLM(truth, "perfect")
    assert isinstance(vlm, VLM) and vlm.available
    img = frame(truth, SCENE_BOXES)
    dets, call = vlm.detect(img, TargetProfile("chair"))
    assert call.ok and call.backend == "sim" and call.prompt_id == "detect"
    assert sorted(d.box for d in dets) == [(60.0, 200.0, 160.0, 400.0), (420.0, 220.0, 500.0, 380.0)]
    assert {d.label for d in dets} == {"chair"}
    # synonyms and context objects are understood
    dets, _ = vlm.detect(img, TargetProfile("tv", context=[ContextRelation("next to", "potted plant")]))
    assert sorted((d.label, d.box) for d in dets) == [("potted plant", (320.0, 300.0, 340.0, 330.0)),
                                                      ("tv", (520.0, 100.0, 600.0, 160.0))]
    dets, _ = vlm.detect(img, TargetProfile("sofa"))
    assert dets == []


def test_perfect_verifies_exactly(truth):
    vlm = SimulatedVLM(truth, "perfect")
    img = frame(truth, SCENE_BOXES)
    empty = frame(truth, {3: (100, 100, 300, 300)})
    red_chair = TargetProfile("chair", {"color": "red", "material": "wood"}, [ContextRelation("next to", "dining table")],
                              room="kitchen")
    for _ in range(50):
        assert vlm.verify_scene(img, red_chair)[0].answer == "yes"
        assert vlm.verify_scene(empty, red_chair)[0].answer == "no"
        assert vlm.verify_instance(img[200:400, 60:160], red_chair)[0].answer == "yes"
        assert vlm.verify_instance(img[220:380, 420:500], red_chair)[0].answer == "no"  # blue chair
        assert vlm.verify_instance(img[260:400, 170:300], red_chair)[0].answer == "no"  # a table
    # the twin (red wooden chair in the bedroom) fails on context, not on looks
    twin = frame(truth, {9: (100, 100, 300, 400)})
    v, _ = vlm.verify_instance(twin[100:400, 100:300], red_chair)
    assert v.answer == "no" and "next to" in v.reason


def test_perfect_image_goal_and_instance_check(truth):
    vlm = SimulatedVLM(truth, "perfect")
    goal_img = frame(truth, {1: (200, 100, 440, 420), 3: (440, 200, 640, 420)})
    profile, call = vlm.parse_goal(Goal("image", image=goal_img))
    assert call.ok and profile.core == "chair" and profile.attributes == {"color": "red", "material": "wood"}
    assert ContextRelation("next to", "dining_table") in profile.context
    view = frame(truth, {1: (0, 0, 100, 200), 9: (300, 0, 400, 200)})
    assert vlm.verify_instance(view[0:200, 0:100], profile, goal_image=goal_img)[0].answer == "yes"
    # the twin looks identical: perfect still tells them apart (truth), default only by chance
    assert vlm.verify_instance(view[0:200, 300:400], profile, goal_image=goal_img)[0].answer == "no"


def test_perfect_parses_generated_text_goals(truth):
    vlm = SimulatedVLM(truth, "perfect")
    p, call = vlm.parse_goal(Goal("text", text="the blue fabric sofa next to the plant in the living room"))
    assert (p.core, p.attributes, p.room) == ("sofa", {"color": "blue", "material": "fabric"}, "living_room")
    assert p.context == [ContextRelation("next to", "plant")]
    p, _ = vlm.parse_goal(Goal("text", text="The large brown wooden dining table in the kitchen."))
    assert (p.core, p.attributes, p.room) == ("dining_table", {"size": "large", "color": "brown", "material": "wood"},
                                              "kitchen")
    p, _ = vlm.parse_goal(Goal("text", text="a black tv monitor on the dresser"))
    assert p.core == "tv_monitor" and p.context == [ContextRelation("on", "dresser")]
    p, _ = vlm.parse_goal(Goal("text", text="the green umbrella stand"))  # open vocabulary: kept as said
    assert p.core == "umbrella_stand" and p.attributes == {"color": "green"}
    p, call = vlm.parse_goal(Goal("category", category="Chair"))
    assert p.core == "chair" and call.ok


def test_perfect_relations(truth):
    vlm = SimulatedVLM(truth, "perfect")
    img = frame(truth, {4: (100, 100, 200, 160), 5: (80, 160, 220, 260), 1: (300, 100, 400, 300), 3: (400, 150, 600, 300)})
    nodes = [(SemanticNode("tv", "tv monitor", (0, 0, 0)), (100, 100, 200, 160)),
             (SemanticNode("dr", "dresser", (0, 0, 0)), (80, 160, 220, 260)),
             (SemanticNode("ch", "chair", (0, 0, 0)), (300, 100, 400, 300)),
             (SemanticNode("tb", "table", (0, 0, 0)), (400, 150, 600, 300))]
    rels, call = vlm.relations(img, nodes)
    got = {(r.subject, r.relation, r.object) for r in rels}
    assert ("tv", "on", "dr") in got and ("ch", "next to", "tb") in got
    assert all(r.relation in ("on", "under", "next to", "in") for r in rels)


def test_perfect_waypoints_go_to_the_room_of_the_prior(truth):
    vlm = SimulatedVLM(truth, "perfect")
    img = frame(truth, {}, depth={})
    for _ in range(50):
        (u, v), call = vlm.propose_waypoint(img, TargetProfile("refrigerator"))
        assert call.ok and u < W / 2 and v > H / 2  # kitchen floor: left half, below the horizon
        (u, v), _ = vlm.propose_waypoint(img, TargetProfile("bed"))
        assert u > W / 2


def test_doorway_into_unexplored_room_is_preferred(truth):
    # a door on the bedroom side leads into an unvisited bathroom
    truth.scene.rooms.append(Room("t", "bathroom", [(8, -6), (12, -6), (12, -3), (8, -3)]))
    truth.scene.doors.append(Door((3.0, -1.0), 0.9, ("b", "t")))
    truth.visited_rooms.update({"k", "b"})  # the world marks rooms the robot has been in
    vlm = SimulatedVLM(truth, "perfect")
    img = frame(truth, {}, depth={})
    (u, v), _ = vlm.propose_waypoint(img, TargetProfile("toilet"))
    from navcore.geometry import pixel_to_world
    d = floor_depth()[int(v), int(u)]
    x, y, _ = pixel_to_world(u, v, float(d), CAMERA, Pose2D(0, 0, 0))
    assert np.hypot(x - 3.0, y + 1.0) < 0.9
    truth.visited_rooms.add("t")  # once explored, the doorway is no better than bedroom floor
    picks = [vlm.propose_waypoint(img, TargetProfile("toilet"))[0] for _ in range(20)]
    assert any(np.hypot(*(np.array(pixel_to_world(p[0], p[1], float(floor_depth()[int(p[1]), int(p[0])]), CAMERA,
                                                   Pose2D(0, 0, 0))[:2]) - (3.0, -1.0))) > 1.0 for p in picks)


# --------------------------------------------------------------------------- default: rates


def test_recall_is_capped_and_falls_with_area(truth):
    vlm = SimulatedVLM(truth, "default", seed=1)
    big = frame(truth, {1: (0, 0, 200, 240)})  # 15.6 % of the image
    small = frame(truth, {1: (0, 0, 40, 40)})  # 0.52 %
    r_big = rate(len(vlm.detect(big, TargetProfile("chair"))[0]) > 0 for _ in range(N))
    r_small = rate(len(vlm.detect(small, TargetProfile("chair"))[0]) > 0 for _ in range(N))
    c = DEFAULT
    # a chair relabelled "sofa" is not returned for "chair"; hallucinated boxes count as found
    expect_big = c.recall_max * (1 - c.lookalike_confusion)
    expect_big += (1 - expect_big) * c.spurious_detection
    p_small = c.recall_max * (1 - c.lookalike_confusion) * (1600 / (W * H) / c.area_full) ** c.area_exponent
    expect_small = p_small + (1 - p_small) * c.spurious_detection
    assert r_big == pytest.approx(expect_big, abs=0.03) and r_big <= 0.92
    assert r_small == pytest.approx(expect_small, abs=0.04) and r_small < r_big - 0.3


def test_occlusion_lowers_recall(truth):
    from navcore.sim.vlm_perception import projected_box

    pose = Pose2D(1.0, 1.0, 0.0)  # 2 m in front of chair 1: it fills ~8 % of the view, untruncated
    x1, y1, x2, y2 = (int(round(v)) for v in projected_box(truth.object(1), pose, CAMERA))
    whole = frame(truth, {1: (x1, y1, x2, y2)}, depth={1: 2.0}, pose=pose)
    xm = (x1 + x2) // 2  # a plant 1 m away hides the chair's left half: still > 2 % of the image
    occluded = frame(truth, {1: (x1, y1, x2, y2), 7: (x1, y1, xm, y2)}, depth={1: 2.0, 7: 1.0}, pose=pose)
    vlm = SimulatedVLM(truth, "default", seed=2)

    def found(img):
        def hit(d):  # the real chair, not a hallucinated box elsewhere
            return d.box[0] < x2 and d.box[2] > xm and d.box[1] < y2 and d.box[3] > y1
        return rate(any(hit(d) for d in vlm.detect(img, TargetProfile("chair"))[0]) for _ in range(N))

    c = DEFAULT
    r_whole, r_occ = found(whole), found(occluded)
    base = c.recall_max * (1 - c.lookalike_confusion)
    assert r_whole == pytest.approx(base, abs=0.035)
    assert r_occ == pytest.approx(base * (1 - c.occlusion_weight * 0.5), abs=0.035)


def test_lookalike_labels_are_wrong_at_the_configured_rate(truth):
    vlm = SimulatedVLM(truth, "default", seed=3)
    img = frame(truth, {1: (0, 0, 200, 300), 4: (300, 0, 500, 200)})  # chair and tv monitor
    wrong = total = 0
    truth_label = {(0.0, 0.0): "chair", (300.0, 0.0): "tv monitor"}
    for _ in range(N // 2):
        for d in vlm.detect(img, TargetProfile("object"))[0]:
            key = min(truth_label, key=lambda k: abs(k[0] - d.box[0]) + abs(k[1] - d.box[1]))
            total += 1
            wrong += d.label != truth_label[key]
    assert wrong / total == pytest.approx(DEFAULT.lookalike_confusion, abs=0.025)
    assert wrong / total >= 0.10


def test_box_jitter(truth):
    vlm = SimulatedVLM(truth, "default", seed=4)
    img = frame(truth, {1: (100, 100, 300, 400)})
    edges = np.array([d.box for _ in range(500) for d in vlm.detect(img, TargetProfile("chair"))[0]
                      if abs(d.box[0] - 100) < 60 and abs(d.box[3] - 400) < 90])
    assert np.std(edges[:, 0]) == pytest.approx(DEFAULT.box_jitter * 200, rel=0.2)
    assert np.mean(edges[:, 0]) == pytest.approx(100, abs=3)


def test_stage1_false_positives_and_negatives(truth):
    vlm = SimulatedVLM(truth, "default", seed=5)
    with_chair = frame(truth, {1: (0, 0, 200, 300)})
    without = frame(truth, {3: (0, 0, 300, 300)})  # only a table
    fn = rate(vlm.verify_scene(with_chair, TargetProfile("chair"))[0].answer == "no" for _ in range(N))
    fp = rate(vlm.verify_scene(without, TargetProfile("chair"))[0].answer == "yes" for _ in range(N))
    assert fn == pytest.approx(DEFAULT.stage1_fn, abs=0.025) and fn >= 0.10 - 0.02
    assert fp == pytest.approx(DEFAULT.stage1_fp, abs=0.02) and fp >= 0.05 - 0.015


def test_stage2_accepts_wrong_attribute_distractors_sometimes(truth):
    c = DEFAULT
    red_chair = TargetProfile("chair", {"color": "red"})
    accepted = []
    target_ok = []
    img = frame(truth, {2: (0, 0, 200, 300), 1: (300, 0, 500, 300)})
    for seed in range(N):  # new model per seed: persistent perception mistakes average out
        vlm = SimulatedVLM(truth, "default", seed=seed)
        accepted.append(vlm.verify_instance(img[0:300, 0:200], red_chair)[0].is_yes)
        target_ok.append(vlm.verify_instance(img[0:300, 300:500], red_chair)[0].is_yes)
    # a blue chair: rejected unless the colour is misperceived as red, then the usual false accept
    p_misread_red = c.attribute_error / (len(SimulatedVLM(truth).vocab.colors) - 1)
    expect = c.stage2_distractor_accept * (1 - p_misread_red) + (1 - c.stage2_fn) * p_misread_red
    assert rate(accepted) == pytest.approx(expect, abs=0.025) and rate(accepted) >= 0.10
    expect_target = (1 - c.attribute_error) * (1 - c.stage2_fn) + c.attribute_error * c.stage2_distractor_accept
    assert rate(target_ok) == pytest.approx(expect_target, abs=0.025)


def test_goal_parsing_errors(truth):
    text = "the red wooden chair next to the dining table in the kitchen"
    wrong = 0
    for seed in range(N):
        p, _ = SimulatedVLM(truth, "default", seed=seed).parse_goal(Goal("text", text=text))
        assert p.core == "chair"
        wrong += p.attributes != {"color": "red", "material": "wood"}
    assert wrong / N == pytest.approx(DEFAULT.goal_attribute_error, abs=0.02) and wrong / N >= 0.05 - 0.015


def test_attribute_perception_rate_from_reference_images(truth):
    goal_img = frame(truth, {1: (200, 100, 440, 420)})
    wrong_color = 0
    for seed in range(N):
        p, _ = SimulatedVLM(truth, "default", seed=seed).parse_goal(Goal("image", image=goal_img))
        wrong_color += p.attributes.get("color") != "red"
    assert wrong_color / N == pytest.approx(DEFAULT.attribute_error, abs=0.02)


def test_waypoints_toward_the_right_room_at_most_70_percent(truth):
    vlm = SimulatedVLM(truth, "default", seed=6)
    img = frame(truth, {}, depth={})
    answers = [vlm.propose_waypoint(img, TargetProfile("refrigerator"))[0] for _ in range(N)]
    given = [a for a in answers if a is not None]
    none_rate = 1 - len(given) / N
    right = rate(u < W / 2 for u, _ in given)  # kitchen floor
    assert none_rate == pytest.approx(DEFAULT.waypoint_none, abs=0.025)
    assert right == pytest.approx(1 - DEFAULT.waypoint_misdirect, abs=0.03) and right <= 0.70
    assert rate(a is not None and a[0] < W / 2 for a in answers) <= 0.70


def test_hard_is_worse_than_default(truth):
    img = frame(truth, {1: (0, 0, 200, 300)})
    scores = {}
    for preset in ("default", "hard"):
        vlm = SimulatedVLM(truth, preset, seed=7)
        scores[preset] = rate(vlm.verify_scene(img, TargetProfile("chair"))[0].is_yes for _ in range(1000))
    assert scores["hard"] < scores["default"] - 0.05


# --------------------------------------------------------------------------- behaviour as a backend


def test_same_seed_same_answers(truth):
    img = frame(truth, SCENE_BOXES)
    runs = []
    for _ in range(2):
        vlm = SimulatedVLM(truth, "default", seed=11)
        runs.append([(tuple(d.box for d in vlm.detect(img, TargetProfile("chair"))[0]),
                      vlm.verify_scene(img, TargetProfile("chair"))[0].answer) for _ in range(30)])
    assert runs[0] == runs[1]


def test_latency_model_is_reported_not_slept(truth):
    img = frame(truth, SCENE_BOXES)
    vlm = SimulatedVLM(truth, "qwen3vl-32b-2x4090")
    t0 = time.perf_counter()
    calls = [vlm.detect(img, TargetProfile("chair"))[1] for _ in range(100)]
    calls += [vlm.verify_scene(img, TargetProfile("chair"))[1] for _ in range(100)]
    assert time.perf_counter() - t0 < 2.0
    lat = np.array([c.latency_s for c in calls])
    assert all(c.simulated_latency for c in calls)
    assert lat.min() >= 0.6 and lat.max() <= 3.5 and 1.0 <= lat.mean() <= 3.0
    assert SimulatedVLM(truth).detect(img, TargetProfile("chair"))[1].latency_s == 0.0


def test_answers_read_like_a_real_models(truth):
    """The raw text of every simulated call parses, with our parser, to the result returned."""
    vlm = SimulatedVLM(truth, "default", seed=8)
    img = frame(truth, SCENE_BOXES, depth={k: 3.0 for k in SCENE_BOXES})
    for _ in range(20):
        dets, call = vlm.detect(img, TargetProfile("chair"))
        parsed = parse_detections(call.raw_text, W, H)
        assert [d.label for d in parsed] == [d.label for d in dets]
        for a, b in zip(parsed, dets, strict=True):
            assert a.box == pytest.approx(b.box, abs=0.6)  # 0-1000 rounding
        v, call = vlm.verify_scene(img, TargetProfile("chair"))
        assert parse_verdict(call.raw_text).answer == v.answer
        pt, call = vlm.propose_waypoint(img, TargetProfile("bed"))
        back = parse_point(call.raw_text, W, H)
        assert (back is None) == (pt is None) and (pt is None or back == pytest.approx(pt, abs=0.6))
    p, call = vlm.parse_goal(Goal("text", text="the red wooden chair in the kitchen"))
    assert parse_profile(call.raw_text).core == p.core
    assert call.prompt_version and call.tokens_in and call.tokens_out


def test_unknown_images_fail_softly(truth):
    vlm = SimulatedVLM(truth, "default")
    stranger = np.zeros((H, W, 3), np.uint8) + 7
    dets, call = vlm.detect(stranger, TargetProfile("chair"))
    assert dets == [] and "not known" in call.error
    v, call = vlm.verify_instance(stranger[:50, :50], TargetProfile("chair"))
    assert v.answer == "unknown" and not call.ok
    p, call = vlm.parse_goal(Goal("image", image=stranger))
    assert p.core == "object" and not call.ok
    assert vlm.propose_waypoint(stranger, TargetProfile("chair"))[0] is None


def test_real_time_sleeps_the_modelled_latency(truth):
    img = frame(truth, SCENE_BOXES)
    config = dataclasses.replace(DEFAULT, latency_base_s=0.15, latency_max_s=0.15)
    vlm = make_vlm("sim", truth=truth, preset=config, seed=0, real_time=True)
    t0 = time.perf_counter()
    _, call = vlm.verify_scene(img, TargetProfile("chair"))
    assert call.latency_s == pytest.approx(0.15) and time.perf_counter() - t0 >= 0.15
    assert vlm.model == "sim:custom"


def test_reference_image_outlives_the_truths_frame_buffer(truth):
    vlm = SimulatedVLM(truth, "perfect")
    goal_img = frame(truth, {1: (200, 100, 440, 420)})
    profile, _ = vlm.parse_goal(Goal("image", image=goal_img))
    for _ in range(70):  # more frames than the truth keeps (64): the goal image is evicted
        view = frame(truth, {9: (300, 0, 400, 200), 1: (0, 0, 100, 200)})
    assert truth.lookup(goal_img) is None
    assert vlm.verify_instance(view[0:200, 0:100], profile, goal_image=goal_img)[0].answer == "yes"
    assert vlm.verify_instance(view[0:200, 300:400], profile, goal_image=goal_img)[0].answer == "no"  # the twin


def test_relations_are_dropped_and_invented_at_the_configured_rates(truth):
    vlm = SimulatedVLM(truth, "default", seed=9)
    img = frame(truth, {4: (100, 100, 200, 160), 5: (80, 160, 220, 260)})
    nodes = [(SemanticNode("tv", "tv monitor", (0, 0, 0)), (100, 100, 200, 160)),
             (SemanticNode("dr", "dresser", (0, 0, 0)), (80, 160, 220, 260))]
    answers = [{(r.subject, r.relation, r.object) for r in vlm.relations(img, nodes)[0]} for _ in range(N)]
    kept = rate(("tv", "on", "dr") in a for a in answers)
    invented = rate(bool(a - {("tv", "on", "dr")}) for a in answers)
    assert kept == pytest.approx(1 - DEFAULT.relation_drop, abs=0.03)
    assert invented == pytest.approx(DEFAULT.relation_spurious, abs=0.02)


def test_calls_from_a_worker_while_the_world_registers_frames(truth):
    """Real-time mode: the VLM runs in a worker thread while new frames keep arriving."""
    import threading

    vlm = SimulatedVLM(truth, "default", seed=10)
    frames = [frame(truth, SCENE_BOXES) for _ in range(4)]
    ids = np.zeros((H, W), np.int32)
    stop = threading.Event()
    others = [np.full((H, W, 3), k, np.uint8) for k in range(8)]

    def world_loop():
        k = 0
        while not stop.is_set():
            truth.register_frame(others[k % 8], ids)
            k += 1

    t = threading.Thread(target=world_loop, daemon=True)
    t.start()
    try:
        for k in range(300):
            crop = frames[k % 4][200:400, 60:160]
            vlm.verify_instance(crop, TargetProfile("chair"))  # must not raise
            vlm.detect(frames[k % 4], TargetProfile("chair"))
    finally:
        stop.set()
        t.join(5)
