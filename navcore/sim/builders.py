"""Box-primitive builders for furniture, one function per kind of object.

Each builder takes the object's full size ``(d, w, h)`` (depth along local x,
the side it faces; width along y; height), its RGB colour and material, and
returns ``Part``s in the object's local frame (z up from the surface it stands
on). Every part stays inside the ``d x w x h`` box (tested for every category).
"""

from __future__ import annotations

from collections.abc import Callable

from navcore.sim.scene import Part

RGB = tuple[int, int, int]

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
