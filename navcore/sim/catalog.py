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

from collections.abc import Callable
from dataclasses import dataclass

from navcore.sim.scene import Part

RGB = tuple[int, int, int]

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

# Fixed colours of secondary parts (legs, screens, mattresses, leaves).
_DARK: RGB = (52, 46, 40)
_STEEL: RGB = (170, 172, 176)
_SCREEN: RGB = (18, 20, 26)
_LINEN: RGB = (238, 236, 228)
_LEAF: RGB = (58, 122, 48)
_LEAF2: RGB = (84, 150, 60)


def _box(cx: float, cy: float, cz: float, sx: float, sy: float, sz: float, color: RGB, material: str, yaw: float = 0.0) -> Part:
    """A box by its centre and full size (local frame, z up from the base)."""
    return Part((cx, cy, cz), (sx, sy, sz), yaw, color, material)


def _on_floor(cx: float, cy: float, sx: float, sy: float, z0: float, z1: float, color: RGB, material: str) -> Part:
    """A box spanning heights z0..z1."""
    return _box(cx, cy, (z0 + z1) / 2, sx, sy, z1 - z0, color, material)


def _legs(d: float, w: float, h: float, t: float, color: RGB, material: str) -> list[Part]:
    ox, oy = d / 2 - t / 2, w / 2 - t / 2
    return [_on_floor(sx * ox, sy * oy, t, t, 0.0, h, color, material) for sx in (-1, 1) for sy in (-1, 1)]


# --------------------------------------------------------------------------- builders
Builder = Callable[[float, float, float, RGB, str], list[Part]]


def build_chair(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    seat_h = 0.46 * h
    parts = _legs(d, w, seat_h - 0.05, 0.045, _DARK if m != "wood" else c, "wood" if m == "wood" else "metal")
    parts.append(_on_floor(0.0, 0.0, d, w, seat_h - 0.05, seat_h, c, m))
    parts.append(_on_floor(-d / 2 + 0.03, 0.0, 0.06, w, seat_h, h, c, m))
    return parts


def build_sofa(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    arm = min(0.2, w * 0.1)
    return [
        _on_floor(0.0, 0.0, d, w, 0.0, 0.1, _DARK, "wood"),
        _on_floor(0.05, 0.0, d - 0.1, w - 2 * arm, 0.1, 0.44, c, m),
        _on_floor(-d / 2 + 0.11, 0.0, 0.22, w, 0.1, h, c, m),
        _on_floor(0.0, -w / 2 + arm / 2, d, arm, 0.1, 0.62, c, m),
        _on_floor(0.0, w / 2 - arm / 2, d, arm, 0.1, 0.62, c, m),
    ]


def build_bed(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    # d is the length of the bed, headboard at local -x.
    return [
        _on_floor(0.0, 0.0, d, w, 0.0, 0.3, _DARK if m != "wood" else c, m if m == "wood" else "wood"),
        _on_floor(0.04, 0.0, d - 0.08, w - 0.06, 0.3, 0.5, c, "fabric"),
        _on_floor(-d / 2 + 0.05, 0.0, 0.1, w, 0.0, h, c if m == "wood" else _DARK, m if m in ("wood", "leather", "fabric") else "wood"),
        _on_floor(-d / 2 + 0.3, -w / 4, 0.3, w * 0.4, 0.5, 0.62, _LINEN, "fabric"),
        _on_floor(-d / 2 + 0.3, w / 4, 0.3, w * 0.4, 0.5, 0.62, _LINEN, "fabric"),
    ]


def build_table(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    t = 0.04
    return [_on_floor(0.0, 0.0, d, w, h - t, h, c, m)] + _legs(d - 0.06, w - 0.06, h - t, 0.06, c, m)


def build_desk(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    t = 0.035
    return [
        _on_floor(0.0, 0.0, d, w, h - t, h, c, m),
        _on_floor(0.0, -w / 2 + 0.22, d - 0.04, 0.42, 0.05, h - t, c, m),  # drawer block
        _on_floor(0.0, w / 2 - 0.03, d - 0.04, 0.04, 0.0, h - t, c, m),
        _on_floor(-d / 2 + 0.02, 0.0, 0.03, w - 0.1, 0.3, h - t, c, m),  # modesty panel
    ]


def build_cabinet(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """Dressers, nightstands, cabinets, wardrobes, counters: a body, drawer lines, a plinth."""
    parts = [_on_floor(0.0, 0.0, d, w, 0.06, h, c, m), _on_floor(0.0, 0.0, d - 0.04, w - 0.04, 0.0, 0.06, _DARK, "wood")]
    n = max(1, int(h / 0.3))
    for i in range(1, n):
        z = 0.06 + i * (h - 0.06) / n
        parts.append(_on_floor(d / 2 - 0.005, 0.0, 0.01, w - 0.04, z - 0.01, z + 0.01, _DARK, "metal"))
    return parts


def build_bookshelf(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    parts = [
        _on_floor(0.0, -w / 2 + 0.02, d, 0.04, 0.0, h, c, m),
        _on_floor(0.0, w / 2 - 0.02, d, 0.04, 0.0, h, c, m),
        _on_floor(-d / 2 + 0.01, 0.0, 0.02, w, 0.0, h, c, m),
    ]
    n = max(2, int(h / 0.38))
    book_colors = [(150, 40, 40), (40, 80, 140), (200, 170, 60), (60, 110, 60), (90, 60, 110), (220, 220, 210)]
    for i in range(n + 1):
        z = i * (h - 0.02) / n
        parts.append(_on_floor(0.0, 0.0, d, w - 0.08, z, z + 0.02, c, m))
        if i < n:
            # a row of books on each shelf, colours cycle deterministically
            bw = (w - 0.1) / 6
            for k in range(6):
                bh = 0.2 + 0.02 * ((i + k) % 4)
                parts.append(_on_floor(0.0, -w / 2 + 0.05 + bw * (k + 0.5), d * 0.8, bw * 0.9, z + 0.02, z + 0.02 + bh, book_colors[(i * 2 + k) % 6], "fabric"))
    return parts


def build_toilet(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    return [
        _on_floor(0.05, 0.0, d * 0.45, w * 0.55, 0.0, 0.3, c, m),
        _on_floor(0.08, 0.0, d * 0.7, w, 0.3, 0.42, c, m),
        _on_floor(-d / 2 + 0.1, 0.0, 0.2, w, 0.3, h, c, m),
    ]


def build_tv(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """A screen on a foot; the frame carries the colour, the panel is dark."""
    return [
        _on_floor(0.0, 0.0, d, w * 0.3, 0.0, 0.03, c, m),
        _on_floor(-0.02, 0.0, 0.04, 0.06, 0.03, 0.12, c, m),
        _on_floor(0.0, 0.0, 0.05, w, 0.1, h, c, m),
        _on_floor(0.03, 0.0, 0.01, w - 0.04, 0.12, h - 0.02, _SCREEN, "glass"),
    ]


def build_plant(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """A pot (carrying the colour) and crossed slabs of foliage."""
    pot_h = 0.3 * h
    parts = [_on_floor(0.0, 0.0, d * 0.5, w * 0.5, 0.0, pot_h, c, m)]
    parts.append(_on_floor(0.0, 0.0, 0.03, 0.03, pot_h, pot_h + 0.25 * h, (90, 70, 40), "wood"))
    for k, yaw in enumerate((0.0, 0.8, 1.6, 2.4)):
        z0 = pot_h + 0.15 * h + 0.1 * h * (k % 2)
        parts.append(_box(0.0, 0.0, (z0 + h) / 2, d * 0.9, w * 0.25, h - z0, _LEAF if k % 2 else _LEAF2, "fabric", yaw))
    return parts


def build_lamp(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    return [
        _on_floor(0.0, 0.0, d * 0.6, w * 0.6, 0.0, 0.03, _DARK, "metal"),
        _on_floor(0.0, 0.0, 0.03, 0.03, 0.03, h * 0.7, _STEEL, "metal"),
        _on_floor(0.0, 0.0, d, w, h * 0.68, h, c, m),
    ]


def build_block(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """A solid object with a darker accent band (appliances, boxes, books)."""
    return [_on_floor(0.0, 0.0, d, w, 0.0, h, c, m), _on_floor(d / 2 - 0.005, 0.0, 0.01, w * 0.8, h * 0.55, h * 0.6, _DARK, "metal")]


def build_appliance(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """Fridges, ovens, washing machines, microwaves: a body with a dark window or door seam."""
    return [
        _on_floor(0.0, 0.0, d, w, 0.0, h, c, m),
        _on_floor(d / 2 - 0.005, 0.0, 0.01, w * 0.7, h * 0.25, h * 0.6, _SCREEN, "glass"),
        _on_floor(d / 2 - 0.01, w * 0.38, 0.02, 0.03, h * 0.3, h * 0.7, _STEEL, "metal"),
    ]


def build_sink(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """A vanity cabinet, the basin on top (carrying the colour), a faucet at the back."""
    return [
        _on_floor(0.0, 0.0, d * 0.9, w * 0.9, 0.0, h - 0.4, _LINEN if m == "ceramic" else (150, 120, 90), "wood"),
        _on_floor(0.0, 0.0, d, w, h - 0.4, h - 0.25, c, m),
        _on_floor(-d / 2 + 0.05, 0.0, 0.05, 0.05, h - 0.25, h, _STEEL, "metal"),
    ]


def build_bathtub(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    return [
        _on_floor(0.0, 0.0, d, w, 0.0, h - 0.05, c, m),
        _on_floor(0.0, -w / 2 + 0.04, d, 0.08, h - 0.05, h, c, m),
        _on_floor(0.0, w / 2 - 0.04, d, 0.08, h - 0.05, h, c, m),
        _on_floor(-d / 2 + 0.04, 0.0, 0.08, w, h - 0.05, h, c, m),
        _on_floor(d / 2 - 0.04, 0.0, 0.08, w, h - 0.05, h, c, m),
    ]


def build_flat(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """Wall-mounted or flat things: one thin slab and a frame."""
    return [_on_floor(0.0, 0.0, d, w, 0.0, h, c, m), _on_floor(d / 2 - 0.0025, 0.0, 0.005, w * 0.85, h * 0.08, h * 0.92, tuple(min(255, int(v * 1.15) + 10) for v in c), m)]


def build_pole(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """Umbrellas, guitars, floor fans: a tall slim body with a wider part."""
    return [
        _on_floor(0.0, 0.0, 0.04, 0.04, 0.0, h, _DARK, "metal"),
        _on_floor(0.0, 0.0, d, w, h * 0.15, h * 0.75, c, m),
        _on_floor(0.0, 0.0, d * 0.5, w * 0.5, h * 0.75, h * 0.95, c, m),
    ]


def build_laptop(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    return [
        _on_floor(0.0, 0.0, d, w, 0.0, 0.02, c, m),
        _on_floor(-d / 2 + 0.01, 0.0, 0.015, w, 0.02, h, c, m),
        _on_floor(-d / 2 + 0.02, 0.0, 0.003, w - 0.03, 0.04, h - 0.02, _SCREEN, "glass"),
    ]


def build_rug(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    return [_on_floor(0.0, 0.0, d, w, 0.0, h - 0.002, c, m), _on_floor(0.0, 0.0, d * 0.7, w * 0.7, 0.0, h, tuple(int(v * 0.75) for v in c), m)]


def build_piano(d: float, w: float, h: float, c: RGB, m: str) -> list[Part]:
    """An upright piano: the case at the back, the keyboard shelf in front of it."""
    case_d = d * 0.6
    return [
        _on_floor(-d / 2 + case_d / 2, 0.0, case_d, w, 0.0, h, c, m),
        _on_floor(d / 2 - (d - case_d) / 2, 0.0, d - case_d, w * 0.9, 0.7, 0.76, _LINEN, "plastic"),
        _on_floor(d / 2 - (d - case_d) / 2, 0.0, d - case_d, w * 0.9, 0.55, 0.7, c, m),
    ]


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
