"""Prompt templates for the six VLM calls, and the JSON each answer must follow.

Every template names the exact JSON it wants and carries a JSON schema that a
server can enforce (Ollama's ``format``, OpenAI's ``response_format``). The
parser (``navcore/vlm/parse.py``) still reads answers that ignore the schema:
not every server enforces it, and some models wrap JSON in prose or fences.

``PROMPT_VERSION`` is recorded in every ``VLMCall``; change it whenever a
template or schema changes, so that logged answers can be matched to the
prompt that produced them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from navcore.types import RELATIONS, TargetProfile

PROMPT_VERSION = "v1-2026-12-13"

# How each coordinate convention is explained to the model. The convention is
# a per-model setting (see parse.coords_for_model); the prompt must ask for the
# one the model was trained on, or its boxes come back in the wrong frame.
COORD_PHRASES = {
    "rel1000": "as integers on a 0-1000 scale relative to the image width and height",
    "pixels": "in absolute pixel coordinates of the image you see",
    "unit": "as fractions from 0.0 to 1.0 of the image width and height",
}

_BOX = {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}
_POINT = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}

DETECT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "detections": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "label": {"type": "string"},
                    "bbox_2d": _BOX,
                    "score": {"type": "number"},
                },
                "required": ["label", "bbox_2d"],
            },
        }
    },
    "required": ["detections"],
}

VERDICT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "answer": {"type": "string", "enum": ["yes", "no"]},
        "reason": {"type": "string"},
        "confidence": {"type": "number"},
    },
    "required": ["answer", "reason"],
}

WAYPOINT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "waypoint": {"type": "boolean"},
        "point_2d": _POINT,
        "reason": {"type": "string"},
    },
    "required": ["waypoint", "reason"],
}

GOAL_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "core": {"type": "string"},
        "attributes": {
            "type": "object",
            "properties": {
                "color": {"type": "string"},
                "material": {"type": "string"},
                "size": {"type": "string"},
            },
        },
        "context": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "relation": {"type": "string", "enum": list(RELATIONS)},
                    "object": {"type": "string"},
                },
                "required": ["relation", "object"],
            },
        },
        "room": {"type": "string"},
    },
    "required": ["core", "attributes", "context"],
}

RELATIONS_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {
        "relations": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "subject": {"type": "integer"},
                    "relation": {"type": "string", "enum": list(RELATIONS)},
                    "object": {"type": "integer"},
                },
                "required": ["subject", "relation", "object"],
            },
        }
    },
    "required": ["relations"],
}


@dataclass(frozen=True)
class Prompt:
    """One rendered prompt: what to send, which schema constrains the answer."""

    prompt_id: str
    text: str
    schema: dict[str, Any]
    version: str = PROMPT_VERSION


def _profile_text(profile: TargetProfile) -> str:
    return profile.summary() or profile.core


def detect_prompt(profile: TargetProfile, coords: str = "rel1000") -> Prompt:
    wanted = [profile.core] + [rel.object for rel in profile.context]
    names = ", ".join(dict.fromkeys(w for w in wanted if w))
    text = (
        f"Locate every instance of the following objects in the image: {names}.\n"
        f"Give each bounding box as [x1, y1, x2, y2] {COORD_PHRASES[coords]}.\n"
        'Answer only with JSON: {"detections": [{"label": "<object name>", '
        '"bbox_2d": [x1, y1, x2, y2], "score": <0-1>}]}. '
        'If none is visible answer {"detections": []}.'
    )
    return Prompt("detect", text, DETECT_SCHEMA)


def verify_scene_prompt(profile: TargetProfile) -> Prompt:
    text = (
        f"Is there a {_profile_text(profile)} anywhere in this image? "
        "Look carefully, including small or partly hidden objects.\n"
        'Answer only with JSON: {"answer": "yes" or "no", "reason": "<one sentence>", '
        '"confidence": <0-1>}.'
    )
    return Prompt("verify_scene", text, VERDICT_SCHEMA)


def verify_instance_prompt(profile: TargetProfile, with_goal_image: bool) -> Prompt:
    target = _profile_text(profile)
    if with_goal_image:
        ask = (
            "The first image is a crop around a candidate object; the second image is the "
            f"reference image of the goal, a {profile.core}. Is the candidate the very same "
            "object instance as in the reference image (same colour, material, shape and "
            "surroundings), not just the same kind of object?"
        )
    else:
        ask = (
            f"This image is a crop around a candidate object. Is it a {target}? "
            "Check the object category, and every stated colour, material, size and "
            "relation; answer no if any of them does not hold."
        )
    text = ask + (
        '\nAnswer only with JSON: {"answer": "yes" or "no", "reason": "<one sentence>", '
        '"confidence": <0-1>}.'
    )
    return Prompt("verify_instance", text, VERDICT_SCHEMA)


def waypoint_prompt(profile: TargetProfile, coords: str = "rel1000") -> Prompt:
    text = (
        f"A robot is searching for a {_profile_text(profile)}, which is not visible here. "
        "Pick one point on the visible floor that is safe and reachable (open floor, not on "
        "furniture or walls) and most likely leads toward the goal: think about which rooms "
        "such an object is usually in, and prefer doorways toward unexplored space.\n"
        f"Give the point as [x, y] {COORD_PHRASES[coords]}.\n"
        'Answer only with JSON: {"waypoint": true, "point_2d": [x, y], "reason": "<one '
        'sentence>"}, or {"waypoint": false, "reason": "..."} if no floor leads toward it.'
    )
    return Prompt("propose_waypoint", text, WAYPOINT_SCHEMA)


def goal_text_prompt(text_goal: str) -> Prompt:
    text = (
        "A robot must navigate to the object described below. Split the description into "
        "the core object category, its attributes (color, material, size) and its context "
        f"relations to other things (one of: {', '.join(RELATIONS)}), and the room if one "
        f"is named.\nDescription: {text_goal!r}\n"
        'Answer only with JSON: {"core": "<category noun>", "attributes": {"color": ..., '
        '"material": ..., "size": ...}, "context": [{"relation": "next to", "object": '
        '"<noun>"}], "room": "<room type or empty>"}. Leave out attributes that are not stated.'
    )
    return Prompt("parse_goal", text, GOAL_SCHEMA)


def goal_category_prompt(category: str) -> Prompt:
    # A category goal needs no model at all; the prompt exists so that the
    # record of the call looks the same whichever path produced the profile.
    return Prompt("parse_goal", f"category goal: {category}", GOAL_SCHEMA)


def goal_image_prompt() -> Prompt:
    text = (
        "This is a reference image of an object a robot must find. Describe the main object "
        "in the centre: its category, its color, material and size, what it stands on or is "
        "next to, and the room it seems to be in.\n"
        'Answer only with JSON: {"core": "<category noun>", "attributes": {"color": ..., '
        '"material": ..., "size": ...}, "context": [{"relation": "next to", "object": '
        '"<noun>"}], "room": "<room type or empty>"}.'
    )
    return Prompt("parse_goal", text, GOAL_SCHEMA)


def relations_prompt(labels: list[str], boxes: list[tuple[float, float, float, float]], coords: str = "rel1000") -> Prompt:
    fmt = "{:.3f}" if coords == "unit" else "{:.0f}"
    lines = [
        f"{i}: {label} at [{', '.join(fmt.format(v) for v in box)}]"
        for i, (label, box) in enumerate(zip(labels, boxes, strict=True))
    ]
    text = (
        f"Objects in this image, with boxes [x1, y1, x2, y2] {COORD_PHRASES[coords]}:\n"
        + "\n".join(lines)
        + f"\nList the spatial relations between them, each one of: {', '.join(RELATIONS)} "
        '("subject relation object", e.g. the lamp is on the table).\n'
        'Answer only with JSON: {"relations": [{"subject": <number>, "relation": "on", '
        '"object": <number>}]}.'
    )
    return Prompt("relations", text, RELATIONS_SCHEMA)
