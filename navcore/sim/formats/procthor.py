"""ProcTHOR house JSON -> Scene.

Reads the public ProcTHOR schema (procthor-10k houses): ``rooms[]`` with
``id``, ``roomType`` and ``floorPolygon``; ``walls[]`` with ``id`` and a
``polygon`` of 3-D corners; ``doors[]`` with ``wall0``/``wall1``, ``room0``/
``room1`` and a ``holePolygon`` in wall coordinates; ``objects[]`` with
``id``, ``assetId``, ``position``, ``rotation`` and nested ``children``.

Frames: AI2-THOR is Unity's left-handed y-up frame. Ours (right-handed,
z up) is ``(x, y, z) = (ux, uz, uy)``: the floor plan as ProcTHOR draws it
from above. A Unity yaw ``r`` (degrees about +y, clockwise seen from above,
0 = facing +z) is our yaw ``pi/2 - radians(r)``.

A house file names assets, not sizes, colours or materials: the category
comes from the asset id's prefix (``Sofa_208_1`` -> ``sofa``) through
``ASSET_CATEGORIES``; sizes come from our catalog's nominal sizes (and
``DEFAULT_SIZE`` for categories we do not model); colour and material are
chosen deterministically from the object id among the catalog's options.
ProcTHOR's walls are zero-thickness planes; we give them ``WALL_THICKNESS``.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any

from navcore.sim.catalog import CATALOG, COLORS
from navcore.sim.furnish import parts_to_world, relate_objects
from navcore.sim.scene import Door, Part, Room, Scene, SceneError, SceneObject, Wall

WALL_THICKNESS = 0.1  # m
DEFAULT_SIZE = (0.4, 0.4, 0.4)  # m, for categories our catalog does not model
DEFAULT_WALL_HEIGHT = 2.5  # m

# asset-id prefix -> our category (AI2-THOR object types)
ASSET_CATEGORIES: dict[str, str] = {
    "Sofa": "sofa", "Chair": "chair", "ArmChair": "chair", "Stool": "chair", "Bed": "bed", "Toilet": "toilet",
    "Television": "tv_monitor", "Monitor": "tv_monitor", "HousePlant": "plant", "DiningTable": "dining_table",
    "CoffeeTable": "coffee_table", "SideTable": "nightstand", "Desk": "desk", "Dresser": "dresser",
    "Fridge": "refrigerator", "Microwave": "microwave", "Toaster": "toaster", "Sink": "sink", "SinkBasin": "sink",
    "Bathtub": "bathtub", "BathtubBasin": "bathtub", "Laptop": "laptop", "Book": "book", "Mug": "cup", "Cup": "cup",
    "Bottle": "bottle", "WineBottle": "bottle", "Vase": "vase", "FloorLamp": "lamp", "DeskLamp": "table_lamp",
    "Painting": "painting", "Mirror": "mirror", "ShelvingUnit": "bookshelf", "Shelf": "bookshelf",
    "GarbageCan": "trash_can", "TeddyBear": "teddy_bear", "TVStand": "tv_stand", "CounterTop": "counter",
    "Kettle": "kettle", "AlarmClock": "clock", "WashingMachine": "washing_machine", "Stove": "oven",
    "StoveBurner": "oven", "LaundryHamper": "basket", "Towel": "towel", "HandTowel": "towel", "Cabinet": "cabinet",
}
ROOM_TYPES_MAP = {"Kitchen": "kitchen", "LivingRoom": "living_room", "Bedroom": "bedroom", "Bathroom": "bathroom"}


def _snake(name: str) -> str:
    return re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()


def category_of(asset_id: str) -> str:
    """'Sofa_208_1' -> 'sofa', 'Dining_Table_9_1' -> 'dining_table', 'Houseplant_12' -> 'plant'."""
    words = []
    for token in asset_id.split("_"):
        if not token or token[0].isdigit():
            break
        words.append(token)
    key = "".join(w[:1].upper() + w[1:] for w in words) or asset_id
    for prefix, category in ASSET_CATEGORIES.items():
        if prefix.lower() == key.lower():
            return category
    return _snake(key)


def _pick(options: tuple[str, ...], key: str) -> str:
    h = int(hashlib.blake2b(key.encode(), digest_size=4).hexdigest(), 16)
    return options[h % len(options)]


def _xyz(d: Any, where: str) -> tuple[float, float, float]:
    try:
        return float(d["x"]), float(d["y"]), float(d["z"])
    except (KeyError, TypeError, ValueError):
        raise SceneError(f"{where}: expected a point {{x, y, z}}, got {d!r}") from None


def load_procthor(path: str | Path) -> Scene:
    p = Path(path)
    try:
        house = json.loads(p.read_text())
    except FileNotFoundError:
        raise SceneError(f"{p}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise SceneError(f"{p}: not valid JSON ({exc})") from None
    return procthor_to_scene(house, where=str(p), scene_id=p.stem)


def procthor_to_scene(house: Any, where: str = "house", scene_id: str = "procthor") -> Scene:
    if not isinstance(house, dict) or not isinstance(house.get("rooms"), list) or not house["rooms"]:
        raise SceneError(f"{where}: not a ProcTHOR house (expected a non-empty \"rooms\" list)")
    rooms = []
    for k, r in enumerate(house["rooms"]):
        poly = r.get("floorPolygon") if isinstance(r, dict) else None
        if not isinstance(poly, list) or len(poly) < 3:
            raise SceneError(f"{where}: rooms[{k}] needs a floorPolygon of at least 3 points")
        pts = [_xyz(q, f"{where}: rooms[{k}].floorPolygon") for q in poly]
        polygon = [(x, z) for x, _, z in pts]
        area = sum(polygon[i][0] * polygon[(i + 1) % len(polygon)][1] - polygon[(i + 1) % len(polygon)][0] * polygon[i][1] for i in range(len(polygon)))
        if area < 0:
            polygon = polygon[::-1]  # counter-clockwise, as our scene format says
        rtype = str(r.get("roomType", "room"))
        rooms.append(Room(str(r.get("id", f"room_{k}")), ROOM_TYPES_MAP.get(rtype, _snake(rtype)), polygon))

    # walls: one per distinct segment (ProcTHOR lists each side of a wall separately)
    own: dict[str, tuple[tuple[float, float], tuple[float, float], float]] = {}  # wall id -> its own a, b, height
    canon: dict[tuple, tuple[tuple[float, float], tuple[float, float], float]] = {}  # sorted ends -> first seen
    for k, w in enumerate(house.get("walls", []) or []):
        poly = w.get("polygon") if isinstance(w, dict) else None
        if not isinstance(poly, list) or len(poly) < 2:
            raise SceneError(f"{where}: walls[{k}] needs a polygon")
        pts = [_xyz(q, f"{where}: walls[{k}].polygon") for q in poly]
        y0 = min(y for _, y, _ in pts)
        base = [(round(x, 4), round(z, 4)) for x, y, z in pts if abs(y - y0) < 1e-6]
        a = base[0]
        b = max(base, key=lambda q: math.hypot(q[0] - a[0], q[1] - a[1]))
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-6:
            raise SceneError(f"{where}: walls[{k}] has no horizontal extent")
        height = (max(y for _, y, _ in pts) - y0) or DEFAULT_WALL_HEIGHT
        own[str(w.get("id", f"wall_{k}"))] = (a, b, height)
        canon.setdefault(tuple(sorted((a, b))), (a, b, height))

    doors: list[Door] = []
    holes: dict[tuple, list[tuple[float, float]]] = {}
    for k, d in enumerate(house.get("doors", []) or []):
        if not isinstance(d, dict):
            raise SceneError(f"{where}: doors[{k}] is not an object")
        wall_id = d.get("wall0") or d.get("wall1")
        if wall_id not in own:
            raise SceneError(f"{where}: doors[{k}] refers to unknown wall {wall_id!r}")
        hp = d.get("holePolygon")
        if not isinstance(hp, list) or len(hp) < 2:
            raise SceneError(f"{where}: doors[{k}] needs a holePolygon")
        h0, h1 = _xyz(hp[0], f"{where}: doors[{k}].holePolygon"), _xyz(hp[1], f"{where}: doors[{k}].holePolygon")
        (ax, ay), (bx, by), _ = own[wall_id]
        length = math.hypot(bx - ax, by - ay)
        # the hole is measured along the wall from the wall polygon's first corner
        s0, s1 = sorted((h0[0], h1[0]))
        ux, uy = (bx - ax) / length, (by - ay) / length
        mid = (s0 + s1) / 2
        cx, cy = ax + ux * mid, ay + uy * mid
        doors.append(Door((round(cx, 4), round(cy, 4)), round(s1 - s0, 4), (d.get("room0"), d.get("room1")), math.atan2(uy, ux)))
        key = tuple(sorted(((ax, ay), (bx, by))))
        (cax, cay), (cbx, cby), _ = canon[key]
        cl = math.hypot(cbx - cax, cby - cay)
        sm = ((cx - cax) * (cbx - cax) + (cy - cay) * (cby - cay)) / cl
        holes.setdefault(key, []).append((sm - (s1 - s0) / 2, sm + (s1 - s0) / 2))

    walls: list[Wall] = []
    for key, (a, b, height) in canon.items():
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        start = -WALL_THICKNESS / 2
        end = length + WALL_THICKNESS / 2
        for s0, s1 in sorted(holes.get(key, [])) + [(end, end)]:
            if s0 - start > 1e-3:
                walls.append(Wall((round(a[0] + ux * start, 4), round(a[1] + uy * start, 4)),
                                  (round(a[0] + ux * s0, 4), round(a[1] + uy * s0, 4)), WALL_THICKNESS, height))
            start = s1

    objects: list[SceneObject] = []

    def add(o: Any, parent: SceneObject | None, trail: str) -> None:
        if not isinstance(o, dict) or "assetId" not in o or "position" not in o:
            raise SceneError(f"{trail}: an object needs assetId and position")
        cat = category_of(str(o["assetId"]))
        spec = CATALOG.get(cat)
        ux, uy, uz = _xyz(o["position"], f"{trail}.position")
        rot = o.get("rotation") or {"x": 0, "y": 0, "z": 0}
        _, ry, _ = _xyz(rot, f"{trail}.rotation")
        yaw = math.pi / 2 - math.radians(ry)
        yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
        d, w, h = spec.size if spec else DEFAULT_SIZE
        oid = str(o.get("id", trail))
        color = _pick(spec.colors if spec else tuple(COLORS), oid + "/color")
        material = _pick(spec.materials if spec else ("plastic",), oid + "/material")
        x, y = ux, uz
        z0 = max(0.0, uy - h / 2)
        parts = parts_to_world(spec.builder(d, w, h, COLORS[color], material), x, y, z0, yaw) if spec else []
        obj = SceneObject(
            instance_id=len(objects) + 1, category=cat, color=color, material=material, size_class="medium",
            room_id=None, position=(round(x, 4), round(y, 4), round(z0 + h / 2, 4)), size=(d, w, h), yaw=round(yaw, 4),
            parts=parts, support=parent.instance_id if parent else None,
        )
        if not parts:
            obj.parts = [Part(obj.position, obj.size, obj.yaw, COLORS[color], material)]
        objects.append(obj)
        for j, c in enumerate(o.get("children", []) or []):
            add(c, obj, f"{trail}.children[{j}]")

    for k, o in enumerate(house.get("objects", []) or []):
        add(o, None, f"{where}: objects[{k}]")

    scene = Scene(scene_id=scene_id, rooms=rooms, walls=walls, doors=doors, objects=objects, source="procthor",
                  meta={"procthor_version": (house.get("metadata") or {}).get("schema") if isinstance(house.get("metadata"), dict) else None})
    xs = [x for r in rooms for x, _ in r.polygon]
    ys = [y for r in rooms for _, y in r.polygon]
    scene.bounds = (min(xs) - 0.5, min(ys) - 0.5, max(xs) + 0.5, max(ys) + 0.5)
    for o in objects:
        room = scene.room_at(o.position[0], o.position[1])
        o.room_id = room.room_id if room else None
    relate_objects(objects)
    return scene
