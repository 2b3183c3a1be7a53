"""The answer parser, on real model answers and on every malformed case we know."""

from pathlib import Path

import pytest

from navcore.vlm.answers import parse_profile, parse_relations, parse_verdict
from navcore.vlm.parse import ParseError, coords_for_model, parse_detections, parse_point

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
FIXTURE = SHARED / "fixtures" / "vlm" / "qwen3vl_grounding_640x479.txt"


@pytest.fixture(scope="module")
def qwen3_answer() -> str:
    if not FIXTURE.exists():
        pytest.skip(f"shared fixtures absent ({FIXTURE})")
    return FIXTURE.read_text()


def test_qwen3vl_fixture_exact_pixels(qwen3_answer):
    dets = parse_detections(qwen3_answer, 640, 479)
    assert len(dets) == 27
    first = dets[0]
    assert first.label == "plate/dish"
    # [74, 361, 324, 808] on the 0-1000 scale of a 640x479 image
    assert first.box == pytest.approx((47.36, 172.919, 207.36, 387.032), abs=1e-9)
    assert [round(v, 1) for v in first.box] == [47.4, 172.9, 207.4, 387.0]
    labels = [d.label for d in dets]
    assert labels.count("plate/dish") == 6 and labels.count("chopsticks") == 3
    # every box inside the image, none degenerate
    for d in dets:
        x1, y1, x2, y2 = d.box
        assert 0 <= x1 < x2 <= 640 and 0 <= y1 < y2 <= 479


def test_fixture_without_fence_and_with_prose(qwen3_answer):
    body = qwen3_answer.replace("```json", "").replace("```", "")
    wrapped = "Sure! Here are the objects I found:\n" + body + "\nLet me know if you need more."
    assert [d.box for d in parse_detections(wrapped, 640, 479)] == [
        d.box for d in parse_detections(qwen3_answer, 640, 479)
    ]


def test_bare_object_and_key_variants():
    for key in ("bbox_2d", "bbox", "box"):
        dets = parse_detections(f'{{"{key}": [100, 200, 300, 400], "label": "chair"}}', 1000, 500)
        assert [d.box for d in dets] == [(100.0, 100.0, 300.0, 200.0)]
    wrapped = '{"detections": [{"label": "sofa", "bbox_2d": [0, 0, 500, 500], "score": 0.7}]}'
    d = parse_detections(wrapped, 640, 480)[0]
    assert d.label == "sofa" and d.score == pytest.approx(0.7) and d.box == (0.0, 0.0, 320.0, 240.0)


def test_unit_floats_detected_whatever_the_setting():
    dets = parse_detections('[{"bbox_2d": [0.1, 0.2, 0.5, 0.9], "label": "tv"}]', 640, 480, coords="rel1000")
    assert dets[0].box == pytest.approx((64.0, 96.0, 320.0, 432.0))
    # integers 0/1 are not "unit": they stay on the 0-1000 scale
    dets = parse_detections('[{"bbox_2d": [0, 0, 1, 1], "label": "tv"}]', 1000, 1000)
    assert dets[0].box == pytest.approx((0.0, 0.0, 1.0, 1.0))


def test_pixels_in_the_resized_frame_map_back():
    # Qwen2.5-VL saw a 448x336 resize of a 640x480 frame
    dets = parse_detections('[{"bbox_2d": [224, 168, 448, 336], "label": "bed"}]', 640, 480,
                            coords="pixels", model_size=(448, 336))
    assert dets[0].box == pytest.approx((320.0, 240.0, 640.0, 480.0))
    dets = parse_detections('[{"bbox_2d": [10, 20, 30, 40], "label": "bed"}]', 640, 480, coords="pixels")
    assert dets[0].box == (10.0, 20.0, 30.0, 40.0)


def test_legacy_box_tokens():
    text = ("<|object_ref_start|>the red chair<|object_ref_end|><|box_start|>(100,250),(300,750)<|box_end|> and "
            "<|box_start|>(0,0),(10,10)<|box_end|>")
    dets = parse_detections(text, 640, 480)
    assert dets[0].label == "the red chair"
    assert dets[0].box == pytest.approx((64.0, 120.0, 192.0, 360.0))
    assert dets[1].label == "object"


def test_clip_swap_and_drop():
    text = ('[{"bbox_2d": [900, 800, 1200, 1100], "label": "a"},'
            ' {"bbox_2d": [500, 600, 100, 200], "label": "b"},'
            ' {"bbox_2d": [1100, 100, 1300, 200], "label": "outside"},'
            ' {"bbox_2d": [100, 100, 100, 300], "label": "empty"}]')
    dets = parse_detections(text, 1000, 1000)
    assert [d.label for d in dets] == ["a", "b"]
    assert dets[0].box == (900.0, 800.0, 1000.0, 1000.0)
    assert dets[1].box == (100.0, 200.0, 500.0, 600.0)


def test_truncated_list_keeps_complete_boxes():
    text = '```json\n[\n\t{"bbox_2d": [1, 2, 3, 4], "label": "cup"},\n\t{"bbox_2d": [5, 6, 7'
    dets = parse_detections(text, 1000, 1000)
    assert [d.label for d in dets] == ["cup"]


def test_empty_list_is_not_an_error():
    assert parse_detections("```json\n[]\n```", 640, 480) == []
    assert parse_detections('{"detections": []}', 640, 480) == []


@pytest.mark.parametrize(
    "text",
    [
        "",
        "I'm sorry, but I can't help with identifying objects in this image.",
        '{"message": "no objects"}',
        '"chair"',
        '[{"label": "chair"}]',
    ],
)
def test_unreadable_detection_answers_raise(text):
    with pytest.raises(ParseError):
        parse_detections(text, 640, 480)


def test_bad_arguments_are_value_errors():
    with pytest.raises(ValueError, match="coordinate convention"):
        parse_detections("[]", 640, 480, coords="percent")
    with pytest.raises(ValueError, match="positive"):
        parse_detections("[]", 0, 480)


@pytest.mark.parametrize(
    "text,answer",
    [
        ('{"answer": "yes", "reason": "a red chair", "confidence": 0.8}', "yes"),
        ('```json\n{"answer": "no", "reason": "it is blue"}\n```', "no"),
        ("Yes.", "yes"),
        ("No, this is a sofa, not a chair.", "no"),
        ("**Yes** - the lamp is on the table", "yes"),
        ('{"match": false}', "no"),
        ('Final answer: yes', "yes"),
    ],
)
def test_verdicts(text, answer):
    assert parse_verdict(text).answer == answer


def test_verdict_reason_and_confidence():
    v = parse_verdict('{"answer": "YES", "reason": "same mug", "confidence": 3}')
    assert v.answer == "yes" and v.reason == "same mug" and v.confidence == 1.0


@pytest.mark.parametrize("text", ["", "I cannot determine that from the image.", '{"answer": "maybe"}',
                                  "Nothing to say"])
def test_unreadable_verdicts_raise(text):
    with pytest.raises(ParseError):
        parse_verdict(text)


def test_points():
    assert parse_point('{"waypoint": true, "point_2d": [500, 750], "reason": "door"}', 640, 480) == (320.0, 360.0)
    assert parse_point('{"waypoint": false, "reason": "walls only"}', 640, 480) is None
    assert parse_point('{"point_2d": null, "reason": "none"}', 640, 480) is None
    assert parse_point('{"point_2d": [0.25, 0.5]}', 640, 480) == (160.0, 240.0)
    assert parse_point('{"point_2d": [1200, 500]}', 640, 480) is None  # outside: no waypoint
    with pytest.raises(ParseError):
        parse_point("go left", 640, 480)


def test_profile_from_answer():
    p = parse_profile('```json\n{"core": "Sofa", "attributes": {"color": "blue", "material": "fabric", '
                      '"size": "none"}, "context": [{"relation": "next_to", "object": "plant"}, '
                      '{"relation": "in front of", "object": "tv"}], "room": "living room"}\n```')
    assert p.core == "sofa"
    assert p.attributes == {"color": "blue", "material": "fabric"}
    assert [(c.relation, c.object) for c in p.context] == [("next to", "plant")]
    assert p.room == "living_room"
    with pytest.raises(ParseError):
        parse_profile('{"attributes": {}}')


def test_relations_by_index():
    ids = ["n1", "n2", "n3"]
    rels = parse_relations('{"relations": [{"subject": 0, "relation": "on top of", "object": 1},'
                           '{"subject": 2, "relation": "beside", "object": 1},'
                           '{"subject": 5, "relation": "on", "object": 1},'
                           '{"subject": 1, "relation": "behind", "object": 0}]}', ids)
    assert [(r.subject, r.relation, r.object) for r in rels] == [("n1", "on", "n2"), ("n3", "next to", "n2")]


def test_coords_per_model():
    assert coords_for_model("qwen3-vl:32b") == "rel1000"
    assert coords_for_model("Qwen/Qwen2.5-VL-7B-Instruct") == "pixels"
    assert coords_for_model("qwen2.5vl:7b") == "pixels"
