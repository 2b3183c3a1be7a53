"""The simulated VLM's error model: one dataclass, three presets, and the tables
its "common sense" uses.

Every number here is an **assumption**, not a measurement of a real model.
They are set so that the rest of the system meets the kinds of mistakes a
real VLM makes (missed small objects, look-alike labels, wrong colours,
accepted distractors, misleading waypoints). ``DEFAULT_FLOORS`` are the
lower bounds of difficulty that ``default`` must respect (issue 3), so that
benchmark numbers measured with it mean something; ``hard`` is harder on
every line (each field's metadata says which direction is harder).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field


def _f(default: float, harder: str | None, doc: str) -> float:
    """A config field with the direction that makes the simulated model worse."""
    return field(default=default, metadata={"harder": harder, "doc": doc})


@dataclass(frozen=True)
class SimVLMConfig:
    """The error model. Rates are probabilities per call (or per object in a call)."""

    # ---- detection (detect)
    recall_max: float = _f(0.85, "lower", "recall of a fully visible object filling >= area_full of the image")
    area_full: float = _f(0.02, "higher", "image fraction above which size no longer lowers recall")
    area_exponent: float = _f(0.6, "higher", "recall ~ (area/area_full)^exponent below area_full")
    min_pixels: int = _f(40, "higher", "objects with fewer visible pixels are never detected")
    occlusion_weight: float = _f(0.4, "higher", "recall *= 1 - w * hidden share (truncation, walls, nearer objects)")
    box_jitter: float = _f(0.06, "higher", "std of each box edge, as a fraction of the box side")
    lookalike_confusion: float = _f(0.12, "higher", "P(a detected look-alike carries a look-alike's label)")
    spurious_detection: float = _f(0.05, "higher", "P(one hallucinated box of a queried category per call)")
    # ---- attributes as the model perceives them (colour, material, size)
    attribute_error: float = _f(0.08, "higher", "P(an attribute is perceived wrong)")
    attribute_persistence: float = _f(0.5, "higher", "share of attribute mistakes that repeat for the same object")
    # ---- stage 1 (verify_scene: is the target anywhere in the view?)
    stage1_fp: float = _f(0.07, "higher", "P(yes) when no object of the category is visible")
    stage1_fn: float = _f(0.12, "higher", "P(no) when one is clearly visible (>= area_full)")
    # ---- stage 2 (verify_instance: does this crop match the profile / reference image?)
    stage2_fn: float = _f(0.10, "higher", "P(no) for the true target")
    stage2_distractor_accept: float = _f(0.15, "higher", "P(yes) for a same-category object with wrong attributes or context")
    stage2_twin_accept: float = _f(0.5, "higher", "P(yes) for another instance that looks identical to the reference image")
    stage2_wrong_category_accept: float = _f(0.04, "higher", "P(yes) for an object of another category")
    # ---- goal parsing (parse_goal)
    goal_attribute_error: float = _f(0.07, "higher", "P(one stated attribute comes back wrong or missing)")
    goal_context_drop: float = _f(0.05, "higher", "P(a stated relation or room is dropped)")
    goal_image_category_error: float = _f(0.05, "higher", "P(a reference image's object is named as a look-alike)")
    # ---- waypoints (propose_waypoint)
    waypoint_none: float = _f(0.15, "higher", "P(no waypoint at all)")
    waypoint_misdirect: float = _f(0.35, "higher", "P(the waypoint ignores the room prior: floor elsewhere)")
    # ---- relations
    relation_drop: float = _f(0.15, "higher", "P(a true relation is left out)")
    relation_spurious: float = _f(0.05, "higher", "P(one made-up relation per call)")
    # ---- latency model (reported as simulated; never waited for unless real_time=True)
    latency_base_s: float = _f(0.0, None, "fixed cost per call (prefill, scheduling)")
    latency_per_image_s: float = _f(0.0, None, "vision encoder cost per image")
    latency_per_token_s: float = _f(0.0, None, "decode cost per output token")
    latency_jitter_s: float = _f(0.0, None, "std of a normal jitter")
    latency_min_s: float = _f(0.0, None, "clip")
    latency_max_s: float = _f(0.0, None, "clip (0: none)")


PERFECT = SimVLMConfig(
    recall_max=1.0, area_full=0.0, area_exponent=0.0, min_pixels=1, occlusion_weight=0.0, box_jitter=0.0,
    lookalike_confusion=0.0, spurious_detection=0.0, attribute_error=0.0, attribute_persistence=0.0,
    stage1_fp=0.0, stage1_fn=0.0, stage2_fn=0.0, stage2_distractor_accept=0.0, stage2_twin_accept=0.0,
    stage2_wrong_category_accept=0.0, goal_attribute_error=0.0, goal_context_drop=0.0,
    goal_image_category_error=0.0, waypoint_none=0.0, waypoint_misdirect=0.0, relation_drop=0.0,
    relation_spurious=0.0,
)

DEFAULT = SimVLMConfig()

HARD = SimVLMConfig(
    recall_max=0.75, area_full=0.04, area_exponent=0.8, min_pixels=80, occlusion_weight=0.6, box_jitter=0.10,
    lookalike_confusion=0.20, spurious_detection=0.10, attribute_error=0.15, attribute_persistence=0.7,
    stage1_fp=0.12, stage1_fn=0.20, stage2_fn=0.15, stage2_distractor_accept=0.25, stage2_twin_accept=0.6,
    stage2_wrong_category_accept=0.08, goal_attribute_error=0.12, goal_context_drop=0.10,
    goal_image_category_error=0.10, waypoint_none=0.25, waypoint_misdirect=0.50, relation_drop=0.30,
    relation_spurious=0.10,
)

# Qwen3-VL-32B on two RTX 4090 (the paper's setup), guessed: ~0.9 s prefill
# and scheduling, ~0.35 s per 640x480 image, ~50 output tokens/s. A short
# verdict then takes ~1.5 s and a 5-box detection ~2.5 s; clipped to 0.6-3.5 s.
QWEN3VL_32B_LATENCY = dict(
    latency_base_s=0.9, latency_per_image_s=0.35, latency_per_token_s=0.02, latency_jitter_s=0.2,
    latency_min_s=0.6, latency_max_s=3.5,
)

PRESETS: dict[str, SimVLMConfig] = {
    "perfect": PERFECT,
    "default": DEFAULT,
    "hard": HARD,
    "qwen3vl-32b-2x4090": dataclasses.replace(DEFAULT, **QWEN3VL_32B_LATENCY),
}

# Lower bounds of difficulty for ``default`` (issue 3). Each: (field, op, bound).
DEFAULT_FLOORS: tuple[tuple[str, str, float], ...] = (
    ("recall_max", "<=", 0.90),  # even objects over 2 % of the image are missed 10 % of the time
    ("area_full", ">=", 0.02),  # ... and recall falls below that size
    ("area_exponent", ">", 0.0),
    ("lookalike_confusion", ">=", 0.10),
    ("stage1_fp", ">=", 0.05),
    ("stage1_fn", ">=", 0.10),
    ("stage2_distractor_accept", ">=", 0.10),
    ("goal_attribute_error", ">=", 0.05),
    ("waypoint_misdirect", ">=", 0.30),  # waypoints toward the right room at most 70 % of the time
    ("attribute_error", ">", 0.0),
    ("box_jitter", ">", 0.0),
)


def floor_violations(config: SimVLMConfig) -> list[str]:
    """Which of ``DEFAULT_FLOORS`` a config breaks (empty: none)."""
    ops = {"<=": lambda a, b: a <= b, ">=": lambda a, b: a >= b, ">": lambda a, b: a > b}
    return [f"{name} = {getattr(config, name)} (needs {op} {bound})"
            for name, op, bound in DEFAULT_FLOORS if not ops[op](getattr(config, name), bound)]


def resolve_preset(preset: str | SimVLMConfig) -> tuple[str, SimVLMConfig]:
    """A preset name or a config -> (name, config). Unknown names: ValueError listing the known ones."""
    if isinstance(preset, SimVLMConfig):
        return "custom", preset
    key = str(preset).strip().lower()
    if key not in PRESETS:
        raise ValueError(f"unknown simulated-VLM preset {preset!r}; use one of {', '.join(PRESETS)}")
    return key, PRESETS[key]


# --------------------------------------------------------------------------- tables

# Categories a VLM mixes up. Symmetric where the confusion is.
LOOKALIKES: dict[str, tuple[str, ...]] = {
    "chair": ("sofa",),
    "sofa": ("chair", "bed"),
    "bed": ("sofa",),
    "tv_monitor": ("laptop",),
    "laptop": ("tv_monitor",),
    "plant": ("vase",),
    "vase": ("plant", "bottle"),
    "bottle": ("vase",),
    "toilet": ("sink",),
    "sink": ("toilet", "bathtub"),
    "bathtub": ("sink",),
    "dining_table": ("desk", "coffee_table"),
    "coffee_table": ("dining_table",),
    "desk": ("dining_table",),
    "cabinet": ("dresser", "nightstand"),
    "dresser": ("cabinet",),
    "nightstand": ("cabinet",),
    "lamp": ("table_lamp",),
    "table_lamp": ("lamp",),
    "mirror": ("painting",),
    "painting": ("mirror",),
    "oven": ("microwave",),
    "microwave": ("oven",),
    "refrigerator": ("wardrobe",),
    "wardrobe": ("refrigerator", "cabinet"),
    "cup": ("bottle",),
    "backpack": ("basket",),
    "basket": ("backpack",),
}

# Words people (and models) use for our categories.
SYNONYMS: dict[str, str] = {
    "tv": "tv_monitor", "television": "tv_monitor", "monitor": "tv_monitor", "tv monitor": "tv_monitor",
    "screen": "tv_monitor", "couch": "sofa", "settee": "sofa", "potted plant": "plant", "houseplant": "plant",
    "house plant": "plant", "fridge": "refrigerator", "bin": "trash_can", "trash can": "trash_can",
    "garbage can": "trash_can", "dustbin": "trash_can", "bookcase": "bookshelf", "book shelf": "bookshelf",
    "night stand": "nightstand", "bedside table": "nightstand", "armchair": "chair", "stool": "chair",
    "commode": "toilet", "bath": "bathtub", "tub": "bathtub", "closet": "wardrobe", "notebook": "laptop",
    "desk lamp": "table_lamp", "floor lamp": "lamp", "bag": "backpack", "mug": "cup", "picture": "painting",
    "teddy": "teddy_bear", "stuffed animal": "teddy_bear", "washer": "washing_machine",
}

# The simulated model's common sense: P(category is found in a room type).
# Hand-written from everyday knowledge, deliberately *not* copied from the
# scene generator's priors (that would let the model read the generator).
ROOM_PRIOR: dict[str, dict[str, float]] = {
    "bed": {"bedroom": 0.95, "living_room": 0.05},
    "nightstand": {"bedroom": 0.9},
    "wardrobe": {"bedroom": 0.8, "hallway": 0.2},
    "dresser": {"bedroom": 0.8, "living_room": 0.1},
    "teddy_bear": {"bedroom": 0.8, "living_room": 0.2},
    "sofa": {"living_room": 0.85, "office": 0.1, "bedroom": 0.05},
    "tv_monitor": {"living_room": 0.6, "office": 0.3, "bedroom": 0.2},
    "coffee_table": {"living_room": 0.9},
    "tv_stand": {"living_room": 0.9},
    "piano": {"living_room": 0.8},
    "speaker": {"living_room": 0.7, "office": 0.2},
    "rug": {"living_room": 0.5, "bedroom": 0.4},
    "toilet": {"bathroom": 0.98},
    "bathtub": {"bathroom": 0.98},
    "towel": {"bathroom": 0.9, "kitchen": 0.1},
    "mirror": {"bathroom": 0.6, "bedroom": 0.4, "hallway": 0.4},
    "sink": {"bathroom": 0.6, "kitchen": 0.6},
    "refrigerator": {"kitchen": 0.95},
    "oven": {"kitchen": 0.95},
    "microwave": {"kitchen": 0.9},
    "kettle": {"kitchen": 0.9},
    "toaster": {"kitchen": 0.9},
    "counter": {"kitchen": 0.95},
    "washing_machine": {"bathroom": 0.4, "kitchen": 0.4},
    "bottle": {"kitchen": 0.6, "dining_room": 0.3},
    "cup": {"kitchen": 0.5, "dining_room": 0.4, "office": 0.2},
    "dining_table": {"dining_room": 0.85, "kitchen": 0.4},
    "chair": {"dining_room": 0.7, "office": 0.6, "kitchen": 0.3, "living_room": 0.3, "bedroom": 0.2},
    "vase": {"living_room": 0.5, "dining_room": 0.4, "hallway": 0.2},
    "desk": {"office": 0.9, "bedroom": 0.3},
    "laptop": {"office": 0.7, "bedroom": 0.3, "living_room": 0.2},
    "keyboard": {"office": 0.9},
    "printer": {"office": 0.9},
    "bookshelf": {"office": 0.6, "living_room": 0.5},
    "book": {"office": 0.5, "living_room": 0.4, "bedroom": 0.4},
    "backpack": {"bedroom": 0.5, "hallway": 0.4, "office": 0.3},
    "umbrella": {"hallway": 0.8},
    "basket": {"bathroom": 0.3, "hallway": 0.3, "living_room": 0.3},
    "plant": {"living_room": 0.6, "hallway": 0.3, "office": 0.3, "dining_room": 0.3},
    "lamp": {"living_room": 0.6, "bedroom": 0.4},
    "table_lamp": {"bedroom": 0.6, "living_room": 0.3, "office": 0.3},
    "guitar": {"living_room": 0.4, "bedroom": 0.4},
    "trash_can": {"kitchen": 0.6, "office": 0.4, "bathroom": 0.3},
    "cabinet": {"kitchen": 0.4, "dining_room": 0.3, "hallway": 0.3, "office": 0.3},
    "clock": {"living_room": 0.4, "kitchen": 0.3, "hallway": 0.2},
    "painting": {"living_room": 0.5, "hallway": 0.3, "dining_room": 0.3, "bedroom": 0.3},
    "fan": {"living_room": 0.4, "bedroom": 0.4},
}
PRIOR_UNKNOWN_ROOM = 0.15  # any room type not listed, and unknown categories
PRIOR_DOOR_BONUS = 1.25  # a doorway into an unexplored room beats floor of a room of the same type
