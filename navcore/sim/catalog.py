"""Furniture catalog: categories, their primitive builders, sizes and attributes.

Every builder returns box ``Part``s in the object's local frame: the object's
front faces local +x, local y is its width, z goes up from the surface it
stands on (0 = floor or the top of its support). Sizes are ``(depth x, width y,
height z)`` in metres; nominal values are typical retail dimensions (IKEA /
manufacturer catalogues, rounded), scaled per instance by +-20 %.

Placement kinds say where the generator puts an instance:
``wall`` (back against a wall), ``center`` (free-standing in the room),
``corner`` (floor, near a wall, any orientation), ``on`` (on a support
surface), ``mounted`` (on a wall, above 1.2 m; does not block the floor),
``seat`` (a chair drawn up to a table or desk), ``flat`` (rugs: visible, not
an obstacle).
"""

from __future__ import annotations

from dataclasses import dataclass

from navcore.sim.builders import (
    RGB,
    Builder,
    build_appliance,
    build_bathtub,
    build_bed,
    build_block,
    build_bookshelf,
    build_cabinet,
    build_chair,
    build_desk,
    build_flat,
    build_lamp,
    build_laptop,
    build_piano,
    build_plant,
    build_pole,
    build_rug,
    build_sink,
    build_sofa,
    build_table,
    build_toilet,
    build_tv,
)

# Named colours a goal can use, with the RGB we paint them in.
COLORS: dict[str, RGB] = {
    "red": (178, 40, 38),
    "blue": (40, 72, 168),
    "green": (52, 128, 62),
    "yellow": (222, 190, 52),
    "white": (236, 236, 230),
    "black": (34, 34, 38),
    "gray": (128, 128, 130),
    "brown": (118, 78, 44),
    "orange": (222, 120, 40),
    "purple": (118, 60, 150),
    "pink": (226, 140, 170),
    "beige": (214, 194, 158),
}

# The six HM3D ObjectNav goal categories (the paper's ObjectNav protocol).
OBJECTNAV_CATEGORIES = ("chair", "bed", "plant", "toilet", "tv_monitor", "sofa")

# --------------------------------------------------------------------------- categories


@dataclass(frozen=True)
class CategorySpec:
    """One furniture category: nominal size, how to build it, where it goes, what it may look like."""

    name: str
    size: tuple[float, float, float]  # nominal (depth, width, height), m
    builder: Builder
    placement: str  # wall | center | corner | on | mounted | seat | flat
    colors: tuple[str, ...]
    materials: tuple[str, ...]
    surface: bool = False  # small objects may stand on it
    mount_height: tuple[float, float] = (1.3, 1.7)  # for "mounted": bottom edge height range, m


_WOODS = ("brown", "beige", "white", "black")
_FABRICS = ("red", "blue", "green", "gray", "beige", "yellow", "purple", "pink", "orange", "black", "white", "brown")
_POTS = ("white", "red", "blue", "gray", "black", "brown", "yellow", "green", "orange")
_APPL = ("white", "gray", "black")

_SPECS = [
    # ---- the six ObjectNav categories
    CategorySpec("chair", (0.5, 0.46, 0.9), build_chair, "seat", _FABRICS, ("wood", "fabric", "plastic", "metal", "leather")),
    CategorySpec("sofa", (0.9, 2.0, 0.85), build_sofa, "wall", _FABRICS, ("fabric", "leather")),
    CategorySpec("bed", (2.05, 1.5, 1.0), build_bed, "wall", _FABRICS, ("wood", "fabric", "metal")),
    CategorySpec("toilet", (0.68, 0.4, 0.78), build_toilet, "wall", ("white", "beige", "black"), ("ceramic",)),
    CategorySpec("tv_monitor", (0.22, 1.0, 0.62), build_tv, "on", ("black", "gray", "white"), ("plastic", "metal")),
    CategorySpec("plant", (0.5, 0.5, 1.0), build_plant, "corner", _POTS, ("ceramic", "plastic", "stone")),
    # ---- furniture with surfaces
    CategorySpec("dining_table", (0.9, 1.6, 0.75), build_table, "center", _WOODS + ("gray",), ("wood", "glass", "metal", "stone"), surface=True),
    CategorySpec("coffee_table", (0.6, 1.1, 0.45), build_table, "center", _WOODS, ("wood", "glass", "metal"), surface=True),
    CategorySpec("desk", (0.7, 1.3, 0.75), build_desk, "wall", _WOODS + ("gray",), ("wood", "metal", "plastic"), surface=True),
    CategorySpec("nightstand", (0.4, 0.45, 0.55), build_cabinet, "wall", _WOODS, ("wood", "plastic"), surface=True),
    CategorySpec("dresser", (0.5, 1.2, 0.85), build_cabinet, "wall", _WOODS + ("blue",), ("wood", "plastic"), surface=True),
    CategorySpec("cabinet", (0.45, 0.9, 0.9), build_cabinet, "wall", _WOODS + ("gray", "blue", "green"), ("wood", "metal", "plastic"), surface=True),
    CategorySpec("counter", (0.62, 1.6, 0.9), build_cabinet, "wall", ("white", "gray", "beige", "black"), ("stone", "wood"), surface=True),
    CategorySpec("tv_stand", (0.42, 1.5, 0.5), build_cabinet, "wall", _WOODS, ("wood", "glass"), surface=True),
    # ---- large furniture and fixtures
    CategorySpec("wardrobe", (0.6, 1.2, 2.0), build_cabinet, "wall", _WOODS, ("wood",)),
    CategorySpec("bookshelf", (0.32, 0.9, 1.8), build_bookshelf, "wall", _WOODS, ("wood", "metal")),
    CategorySpec("refrigerator", (0.7, 0.7, 1.8), build_appliance, "wall", ("white", "gray", "black", "red"), ("metal", "plastic")),
    CategorySpec("oven", (0.6, 0.6, 0.9), build_appliance, "wall", _APPL, ("metal",)),
    CategorySpec("washing_machine", (0.6, 0.6, 0.85), build_appliance, "wall", _APPL, ("metal", "plastic")),
    CategorySpec("sink", (0.5, 0.6, 1.1), build_sink, "wall", ("white", "gray", "black"), ("ceramic", "metal", "stone")),
    CategorySpec("bathtub", (0.75, 1.7, 0.58), build_bathtub, "wall", ("white", "beige"), ("ceramic",)),
    CategorySpec("piano", (0.6, 1.5, 1.2), build_piano, "wall", ("black", "brown", "white"), ("wood",)),
    CategorySpec("trash_can", (0.3, 0.3, 0.5), build_block, "corner", ("gray", "black", "white", "blue", "green"), ("metal", "plastic")),
    CategorySpec("speaker", (0.3, 0.25, 0.9), build_block, "corner", ("black", "brown", "gray", "white"), ("wood", "plastic")),
    CategorySpec("basket", (0.4, 0.5, 0.35), build_block, "corner", ("beige", "brown", "white"), ("fabric", "wood")),
    CategorySpec("backpack", (0.22, 0.32, 0.45), build_block, "corner", _FABRICS, ("fabric", "leather")),
    CategorySpec("umbrella", (0.14, 0.14, 0.9), build_pole, "corner", ("black", "red", "blue", "yellow", "green", "purple"), ("fabric",)),
    CategorySpec("guitar", (0.12, 0.38, 1.0), build_pole, "corner", ("brown", "black", "red", "white", "beige"), ("wood",)),
    CategorySpec("fan", (0.35, 0.4, 1.2), build_pole, "corner", ("white", "black", "gray"), ("plastic", "metal")),
    CategorySpec("lamp", (0.4, 0.4, 1.5), build_lamp, "corner", ("white", "beige", "black", "yellow", "red", "blue"), ("fabric", "metal", "glass")),
    # ---- small things on surfaces
    CategorySpec("table_lamp", (0.25, 0.25, 0.45), build_lamp, "on", ("white", "beige", "black", "yellow", "red", "blue"), ("fabric", "metal", "glass")),
    CategorySpec("microwave", (0.36, 0.5, 0.3), build_appliance, "on", _APPL, ("metal", "plastic")),
    CategorySpec("laptop", (0.24, 0.33, 0.22), build_laptop, "on", ("gray", "black", "white"), ("metal", "plastic")),
    CategorySpec("keyboard", (0.15, 0.45, 0.03), build_block, "on", ("black", "white", "gray"), ("plastic",)),
    CategorySpec("printer", (0.4, 0.45, 0.25), build_appliance, "on", ("white", "black", "gray"), ("plastic",)),
    CategorySpec("vase", (0.14, 0.14, 0.3), build_block, "on", ("white", "blue", "red", "green", "yellow", "black"), ("ceramic", "glass")),
    CategorySpec("cup", (0.09, 0.09, 0.11), build_block, "on", ("white", "red", "blue", "yellow", "black", "green"), ("ceramic", "plastic", "glass")),
    CategorySpec("bottle", (0.08, 0.08, 0.28), build_block, "on", ("green", "blue", "white", "brown"), ("glass", "plastic")),
    CategorySpec("book", (0.16, 0.24, 0.04), build_block, "on", ("red", "blue", "green", "yellow", "black", "white"), ("fabric",)),
    CategorySpec("kettle", (0.18, 0.22, 0.25), build_block, "on", ("white", "black", "gray", "red"), ("metal", "plastic")),
    CategorySpec("toaster", (0.18, 0.28, 0.2), build_block, "on", ("white", "black", "gray", "red"), ("metal",)),
    CategorySpec("teddy_bear", (0.2, 0.3, 0.35), build_block, "on", ("brown", "beige", "white", "pink"), ("fabric",)),
    CategorySpec("clock", (0.05, 0.35, 0.35), build_flat, "mounted", ("white", "black", "brown", "red"), ("wood", "plastic", "metal"), mount_height=(1.6, 1.9)),
    # ---- on walls
    CategorySpec("mirror", (0.03, 0.6, 0.9), build_flat, "mounted", ("gray", "white", "black", "brown"), ("glass",), mount_height=(1.0, 1.2)),
    CategorySpec("painting", (0.03, 0.9, 0.65), build_flat, "mounted", ("blue", "red", "green", "yellow", "orange", "purple"), ("fabric",), mount_height=(1.3, 1.6)),
    CategorySpec("towel", (0.03, 0.5, 0.6), build_flat, "mounted", ("white", "blue", "pink", "yellow", "green"), ("fabric",), mount_height=(0.9, 1.1)),
    CategorySpec("rug", (1.6, 2.2, 0.012), build_rug, "flat", ("red", "blue", "beige", "gray", "green", "brown"), ("fabric",)),
]

CATALOG: dict[str, CategorySpec] = {s.name: s for s in _SPECS}

# Heights above which a mounted object no longer blocks a robot: its bottom edge
# is above the tallest body we drive (G1 head camera at 1.2 m is not a collider;
# we use the floor-level footprint only for parts starting below this height).
BLOCKING_MAX_BOTTOM = 1.0  # m; parts whose bottom is higher are overhead, not obstacles
BLOCKING_MIN_TOP = 0.05  # m; rugs and flat things below this are driven over

# What small objects may stand on (support category -> allowed small categories).
SUPPORTS: dict[str, tuple[str, ...]] = {
    "dining_table": ("vase", "cup", "bottle", "book", "laptop", "plant", "table_lamp"),
    "coffee_table": ("vase", "cup", "book", "laptop", "plant", "bottle"),
    "desk": ("tv_monitor", "laptop", "keyboard", "printer", "table_lamp", "cup", "book", "plant"),
    "nightstand": ("table_lamp", "book", "cup", "plant"),
    "dresser": ("tv_monitor", "table_lamp", "vase", "plant", "book", "teddy_bear"),
    "cabinet": ("vase", "plant", "table_lamp", "book", "printer", "tv_monitor"),
    "counter": ("microwave", "kettle", "toaster", "cup", "bottle", "plant", "vase"),
    "tv_stand": ("tv_monitor", "vase", "plant", "book"),
    "bed": ("teddy_bear", "book", "laptop", "backpack"),
}

# Room priors: (category, probability the room has it, (min, max) count).
# Loosely after the object-room co-occurrence of HM3D/ProcTHOR houses.
ROOM_PRIORS: dict[str, list[tuple[str, float, tuple[int, int]]]] = {
    "bedroom": [
        ("bed", 1.0, (1, 1)), ("nightstand", 0.85, (1, 2)), ("wardrobe", 0.5, (1, 1)), ("dresser", 0.6, (1, 1)),
        ("desk", 0.3, (1, 1)), ("chair", 0.5, (1, 2)), ("plant", 0.45, (1, 2)), ("lamp", 0.3, (1, 1)),
        ("rug", 0.3, (1, 1)), ("backpack", 0.3, (1, 1)), ("guitar", 0.15, (1, 1)), ("trash_can", 0.2, (1, 1)),
        ("mirror", 0.4, (1, 1)), ("painting", 0.4, (1, 1)), ("clock", 0.25, (1, 1)),
        ("table_lamp", 0.6, (1, 2)), ("tv_monitor", 0.3, (1, 1)), ("teddy_bear", 0.25, (1, 1)), ("book", 0.4, (1, 2)),
    ],
    "living_room": [
        ("sofa", 1.0, (1, 2)), ("tv_stand", 0.85, (1, 1)), ("coffee_table", 0.8, (1, 1)), ("bookshelf", 0.5, (1, 2)),
        ("chair", 0.55, (1, 2)), ("plant", 0.85, (1, 3)), ("lamp", 0.6, (1, 2)), ("rug", 0.5, (1, 1)),
        ("speaker", 0.3, (1, 2)), ("piano", 0.12, (1, 1)), ("guitar", 0.15, (1, 1)), ("fan", 0.2, (1, 1)),
        ("basket", 0.2, (1, 1)), ("umbrella", 0.1, (1, 1)), ("painting", 0.6, (1, 2)), ("clock", 0.3, (1, 1)),
        ("tv_monitor", 0.95, (1, 1)), ("vase", 0.45, (1, 2)), ("book", 0.4, (1, 2)), ("cup", 0.3, (1, 2)), ("table_lamp", 0.3, (1, 1)),
    ],
    "kitchen": [
        ("counter", 1.0, (1, 2)), ("refrigerator", 0.95, (1, 1)), ("sink", 0.9, (1, 1)), ("oven", 0.8, (1, 1)),
        ("washing_machine", 0.15, (1, 1)), ("trash_can", 0.6, (1, 1)), ("dining_table", 0.3, (1, 1)),
        ("chair", 0.3, (1, 2)), ("plant", 0.3, (1, 1)), ("clock", 0.3, (1, 1)),
        ("microwave", 0.75, (1, 1)), ("kettle", 0.5, (1, 1)), ("toaster", 0.4, (1, 1)), ("cup", 0.5, (1, 3)), ("bottle", 0.5, (1, 3)),
    ],
    "bathroom": [
        ("toilet", 1.0, (1, 1)), ("sink", 0.95, (1, 1)), ("bathtub", 0.5, (1, 1)), ("washing_machine", 0.2, (1, 1)),
        ("trash_can", 0.4, (1, 1)), ("plant", 0.2, (1, 1)), ("basket", 0.25, (1, 1)),
        ("mirror", 0.85, (1, 1)), ("towel", 0.6, (1, 2)),
    ],
    "dining_room": [
        ("dining_table", 1.0, (1, 1)), ("chair", 1.0, (3, 6)), ("cabinet", 0.5, (1, 1)), ("plant", 0.6, (1, 2)),
        ("lamp", 0.3, (1, 1)), ("painting", 0.5, (1, 2)), ("clock", 0.3, (1, 1)),
        ("vase", 0.6, (1, 1)), ("bottle", 0.3, (1, 2)), ("cup", 0.4, (1, 3)),
    ],
    "office": [
        ("desk", 1.0, (1, 2)), ("chair", 1.0, (1, 2)), ("bookshelf", 0.7, (1, 2)), ("cabinet", 0.4, (1, 1)),
        ("plant", 0.5, (1, 2)), ("lamp", 0.3, (1, 1)), ("trash_can", 0.5, (1, 1)), ("backpack", 0.3, (1, 1)),
        ("sofa", 0.15, (1, 1)), ("painting", 0.3, (1, 1)), ("clock", 0.3, (1, 1)),
        ("tv_monitor", 0.9, (1, 2)), ("laptop", 0.6, (1, 1)), ("keyboard", 0.6, (1, 1)), ("printer", 0.3, (1, 1)),
        ("book", 0.5, (1, 2)), ("cup", 0.4, (1, 1)), ("table_lamp", 0.3, (1, 1)),
    ],
    "hallway": [
        ("plant", 0.45, (1, 2)), ("umbrella", 0.4, (1, 2)), ("cabinet", 0.35, (1, 1)), ("basket", 0.2, (1, 1)),
        ("backpack", 0.3, (1, 1)), ("lamp", 0.2, (1, 1)), ("mirror", 0.4, (1, 1)), ("painting", 0.5, (1, 2)),
        ("clock", 0.3, (1, 1)), ("vase", 0.3, (1, 1)),
    ],
}


def category_label(category: str) -> str:
    """The words a person would use: 'tv_monitor' -> 'tv monitor'."""
    return category.replace("_", " ")
