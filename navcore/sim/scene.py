"""The simulator's scene model: rooms, walls, doors, objects built from boxes.

World frame: z up, floor at z = 0, metres. A scene is plain data; it saves to
and loads from a versioned JSON (``SCENE_FORMAT_VERSION``) exactly.

Objects are built from box primitives (``Part``): a chair has a seat, a back
and four legs. Each object carries the attributes goals refer to (colour,
material, size class), its room, and its relations: what it stands on
(``support``) and what it is next to (``near``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

SCENE_FORMAT_VERSION = 1

ROOM_TYPES = ("bedroom", "bathroom", "kitchen", "living_room", "dining_room", "office", "hallway")
MATERIALS = ("wood", "fabric", "metal", "plastic", "ceramic", "leather", "glass", "stone")
SIZE_CLASSES = ("small", "medium", "large")


class SceneError(ValueError):
    """A scene file or structure that is malformed; the message names what is wrong."""


@dataclass
class Part:
    """An oriented box primitive: centre (m), full size (m), yaw about z (rad)."""

    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0
    color: tuple[int, int, int] = (200, 200, 200)  # RGB 0-255
    material: str = "plastic"


@dataclass
class SceneObject:
    instance_id: int  # >= 1; 0 is "no object" in instance images
    category: str
    color: str  # colour name as a goal would say it ("red")
    material: str
    size_class: str  # small | medium | large
    room_id: str | None
    position: tuple[float, float, float]  # centre of the bounding box
    size: tuple[float, float, float]  # bounding box extent along the object's own axes
    yaw: float = 0.0
    parts: list[Part] = field(default_factory=list)
    support: int | None = None  # instance id of what it stands on
    near: list[int] = field(default_factory=list)  # instance ids it is next to

    def footprint_corners(self) -> list[tuple[float, float]]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        x0, y0 = self.position[0], self.position[1]
        return [(x0 + c * dx - s * dy, y0 + s * dx + c * dy) for dx, dy in ((-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy))]


@dataclass
class Room:
    room_id: str
    room_type: str
    polygon: list[tuple[float, float]]  # floor outline, counter-clockwise, metres

    def contains(self, x: float, y: float) -> bool:
        inside = False
        pts = self.polygon
        n = len(pts)
        for i in range(n):
            x1, y1 = pts[i]
            x2, y2 = pts[(i + 1) % n]
            if (y1 > y) != (y2 > y):
                xi = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
                if x < xi:
                    inside = not inside
        return inside

    def area(self) -> float:
        pts = self.polygon
        return abs(sum(pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1] for i in range(len(pts)))) / 2


@dataclass
class Wall:
    """A straight wall segment from a to b, with thickness and height (m)."""

    a: tuple[float, float]
    b: tuple[float, float]
    thickness: float = 0.1
    height: float = 2.5
    color: tuple[int, int, int] = (225, 220, 210)


@dataclass
class Door:
    """A door opening (no leaf) centred at ``center`` in a wall, ``width`` m wide,
    between two rooms (room ids; None for outside)."""

    center: tuple[float, float]
    width: float
    rooms: tuple[str | None, str | None] = (None, None)
    yaw: float = 0.0  # direction along the wall


@dataclass
class OccupancyLayer:
    """An occupancy-only scene (e.g. a ROS map): rows of '0'/'1' strings (1 = blocked)
    with the world position of cell (0, 0)'s corner and the cell size."""

    resolution: float
    origin: tuple[float, float]
    rows: list[str]

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.rows), len(self.rows[0]) if self.rows else 0


@dataclass
class Scene:
    scene_id: str
    rooms: list[Room] = field(default_factory=list)
    walls: list[Wall] = field(default_factory=list)
    doors: list[Door] = field(default_factory=list)
    objects: list[SceneObject] = field(default_factory=list)
    bounds: tuple[float, float, float, float] = (0.0, 0.0, 10.0, 10.0)  # xmin, ymin, xmax, ymax
    seed: int | None = None
    source: str = "procedural"  # procedural | procthor | rosmap | mesh | json
    occupancy: OccupancyLayer | None = None
    mesh_path: str | None = None  # for mesh scenes: the mesh file the scene was built from
    floor_color: tuple[int, int, int] = (170, 150, 120)
    meta: dict[str, Any] = field(default_factory=dict)

    # ---------------------------------------------------------------- queries
    def object(self, instance_id: int) -> SceneObject:
        for o in self.objects:
            if o.instance_id == instance_id:
                return o
        raise KeyError(instance_id)

    def room(self, room_id: str | None) -> Room | None:
        for r in self.rooms:
            if r.room_id == room_id:
                return r
        return None

    def room_at(self, x: float, y: float) -> Room | None:
        for r in self.rooms:
            if r.contains(x, y):
                return r
        return None

    def categories(self) -> list[str]:
        return sorted({o.category for o in self.objects})

    # ---------------------------------------------------------------- JSON
    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["format"] = "fsunav-scene"
        d["version"] = SCENE_FORMAT_VERSION
        return d

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def from_dict(cls, d: dict[str, Any], where: str = "scene") -> Scene:
        if not isinstance(d, dict):
            raise SceneError(f"{where}: expected a JSON object")
        if d.get("format") != "fsunav-scene":
            raise SceneError(f"{where}: not an FSUNav scene file (missing \"format\": \"fsunav-scene\")")
        if d.get("version") != SCENE_FORMAT_VERSION:
            raise SceneError(f"{where}: unsupported scene version {d.get('version')!r} (this build reads {SCENE_FORMAT_VERSION})")
        try:
            def tup(v):
                return tuple(v) if v is not None else None

            rooms = [Room(r["room_id"], r["room_type"], [tuple(p) for p in r["polygon"]]) for r in d.get("rooms", [])]
            walls = [Wall(tup(w["a"]), tup(w["b"]), w.get("thickness", 0.1), w.get("height", 2.5), tup(w.get("color", (225, 220, 210)))) for w in d.get("walls", [])]
            doors = [Door(tup(x["center"]), x["width"], tup(x.get("rooms", (None, None))), x.get("yaw", 0.0)) for x in d.get("doors", [])]
            objects = []
            for o in d.get("objects", []):
                parts = [Part(tup(p["center"]), tup(p["size"]), p.get("yaw", 0.0), tup(p.get("color", (200, 200, 200))), p.get("material", "plastic")) for p in o.get("parts", [])]
                objects.append(
                    SceneObject(
                        instance_id=int(o["instance_id"]), category=o["category"], color=o["color"],
                        material=o["material"], size_class=o["size_class"], room_id=o.get("room_id"),
                        position=tup(o["position"]), size=tup(o["size"]), yaw=o.get("yaw", 0.0), parts=parts,
                        support=o.get("support"), near=list(o.get("near", [])),
                    )
                )
            occ = d.get("occupancy")
            occupancy = OccupancyLayer(occ["resolution"], tup(occ["origin"]), list(occ["rows"])) if occ else None
            return cls(
                scene_id=d["scene_id"], rooms=rooms, walls=walls, doors=doors, objects=objects,
                bounds=tup(d.get("bounds", (0.0, 0.0, 10.0, 10.0))), seed=d.get("seed"),
                source=d.get("source", "json"), occupancy=occupancy, mesh_path=d.get("mesh_path"),
                floor_color=tup(d.get("floor_color", (170, 150, 120))), meta=dict(d.get("meta", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise SceneError(f"{where}: malformed scene ({type(exc).__name__}: {exc})") from None

    @classmethod
    def load(cls, path: str | Path) -> Scene:
        p = Path(path)
        try:
            d = json.loads(p.read_text())
        except FileNotFoundError:
            raise SceneError(f"{p}: no such file") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise SceneError(f"{p}: not valid JSON ({exc})") from None
        return cls.from_dict(d, where=str(p))
