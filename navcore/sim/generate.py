"""Procedural multi-room houses from an integer seed (deterministic).

Layout: the house rectangle is cut recursively (binary space partition) into
3-8 rectangular rooms; every cut line is a wall. Doors are opened on a
spanning tree of the room adjacency graph (plus a few extra loops), so the
floor is connected. Rooms get types by size (the largest is the living room,
the smallest the bathroom), then furniture is placed by room priors
(``navcore.sim.furnish``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navcore.sim.furnish import furnish_house
from navcore.sim.scene import Door, Room, Scene, Wall

GENERATOR_VERSION = 1


@dataclass(frozen=True)
class HouseConfig:
    """Numbers that shape a house. Defaults: typical apartment dimensions."""

    min_rooms: int = 3
    max_rooms: int = 8
    room_area: tuple[float, float] = (11.0, 17.0)  # m^2 per room; HM3D homes average ~15 m^2 rooms
    aspect: tuple[float, float] = (1.0, 1.6)  # house width / depth
    min_room_side: float = 2.4  # m; below this a room is a closet, not navigable for a Go2
    door_width: tuple[float, float] = (0.85, 1.0)  # m; standard interior doors are 0.8-0.9 m + frame
    door_end_margin: float = 0.3  # m of wall kept between a door and a corner
    wall_thickness: float = 0.1  # m
    wall_height: float = 2.5  # m
    extra_door_prob: float = 0.3  # chance of an extra door (a loop) per remaining adjacency
    bounds_margin: float = 0.5  # m of outside kept around the house in the scene bounds


@dataclass
class _Rect:
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def w(self) -> float:
        return self.x1 - self.x0

    @property
    def h(self) -> float:
        return self.y1 - self.y0

    @property
    def area(self) -> float:
        return self.w * self.h


def _q(v: float) -> float:
    """Snap to 5 cm so walls, doors and cells line up and JSON stays short."""
    return round(round(v / 0.05) * 0.05, 2)


def _partition(rng: np.random.Generator, outer: _Rect, n_rooms: int, cfg: HouseConfig) -> tuple[list[_Rect], list[tuple[tuple[float, float], tuple[float, float]]]]:
    leaves = [outer]
    cuts: list[tuple[tuple[float, float], tuple[float, float]]] = []
    m = cfg.min_room_side
    while len(leaves) < n_rooms:
        order = sorted(range(len(leaves)), key=lambda i: -leaves[i].area)
        for i in order:
            r = leaves[i]
            can_v, can_h = r.w >= 2 * m, r.h >= 2 * m
            if not (can_v or can_h):
                continue
            if can_v and can_h:
                vertical = (r.w >= r.h) if rng.random() < 0.8 else (r.w < r.h)
            else:
                vertical = can_v
            if vertical:
                x = _q(r.x0 + rng.uniform(m, r.w - m))
                leaves[i:i + 1] = [_Rect(r.x0, r.y0, x, r.y1), _Rect(x, r.y0, r.x1, r.y1)]
                cuts.append(((x, r.y0), (x, r.y1)))
            else:
                y = _q(r.y0 + rng.uniform(m, r.h - m))
                leaves[i:i + 1] = [_Rect(r.x0, r.y0, r.x1, y), _Rect(r.x0, y, r.x1, r.y1)]
                cuts.append(((r.x0, y), (r.x1, y)))
            break
        else:
            break  # nothing left to split; fewer rooms than asked
    return leaves, cuts


def _adjacency(leaves: list[_Rect], min_overlap: float) -> list[tuple[int, int, str, float, float, float]]:
    """(i, j, 'v'|'h', line coordinate, lo, hi) for rooms sharing a wall long enough for a door."""
    out = []
    eps = 1e-6
    for i in range(len(leaves)):
        for j in range(i + 1, len(leaves)):
            a, b = leaves[i], leaves[j]
            for x in (a.x1, a.x0):
                if abs(x - b.x0) < eps or abs(x - b.x1) < eps:
                    lo, hi = max(a.y0, b.y0), min(a.y1, b.y1)
                    if hi - lo >= min_overlap and (abs(a.x1 - b.x0) < eps or abs(a.x0 - b.x1) < eps):
                        out.append((i, j, "v", x, lo, hi))
                        break
            for y in (a.y1, a.y0):
                if abs(y - b.y0) < eps or abs(y - b.y1) < eps:
                    lo, hi = max(a.x0, b.x0), min(a.x1, b.x1)
                    if hi - lo >= min_overlap and (abs(a.y1 - b.y0) < eps or abs(a.y0 - b.y1) < eps):
                        out.append((i, j, "h", y, lo, hi))
                        break
    return out


def _assign_types(rng: np.random.Generator, leaves: list[_Rect]) -> list[str]:
    n = len(leaves)
    by_area = sorted(range(n), key=lambda i: -leaves[i].area)
    types = [""] * n
    types[by_area[0]] = "living_room"
    types[by_area[-1]] = "bathroom"
    rest = by_area[1:-1]
    wanted = ["bedroom", "kitchen"] if n >= 4 else ["bedroom"]
    extras = ["bedroom", "office", "dining_room", "bathroom", "bedroom", "office", "dining_room"]
    rng.shuffle(rest)
    for k, i in enumerate(rest):
        r = leaves[i]
        thin = min(r.w, r.h) < 2.9 and max(r.w, r.h) / min(r.w, r.h) > 2.0
        if k < len(wanted):
            types[i] = wanted[k]
        elif thin:
            types[i] = "hallway"
        else:
            types[i] = extras[int(rng.integers(len(extras)))]
    return types


def _split_walls(segments, doors: list[Door], cfg: HouseConfig) -> list[Wall]:
    """Wall boxes along each segment, with openings where doors are; corners closed."""
    t = cfg.wall_thickness
    walls: list[Wall] = []
    for (ax, ay), (bx, by) in segments:
        vertical = abs(ax - bx) < 1e-9
        lo, hi = (ay, by) if vertical else (ax, bx)
        fixed = ax if vertical else ay
        cuts = []
        for d in doors:
            dc = d.center[1] if vertical else d.center[0]
            df = d.center[0] if vertical else d.center[1]
            if abs(df - fixed) < 1e-6 and lo < dc < hi and (abs(d.yaw - math.pi / 2) < 1e-6) == vertical:
                cuts.append((dc - d.width / 2, dc + d.width / 2))
        cuts.sort()
        pieces = []
        start = lo - t / 2
        for c0, c1 in cuts:
            pieces.append((start, c0))
            start = c1
        pieces.append((start, hi + t / 2))
        for p0, p1 in pieces:
            if p1 - p0 < 1e-3:
                continue
            if vertical:
                walls.append(Wall((fixed, _r(p0)), (fixed, _r(p1)), t, cfg.wall_height))
            else:
                walls.append(Wall((_r(p0), fixed), (_r(p1), fixed), t, cfg.wall_height))
    return walls


def _r(v: float) -> float:
    return round(v, 4)


def generate_house(seed: int, config: HouseConfig | None = None) -> Scene:
    """A furnished multi-room house; the same seed always gives the same scene."""
    cfg = config or HouseConfig()
    if seed < 0:
        raise ValueError(f"seed must be >= 0 (got {seed})")
    rng = np.random.default_rng([GENERATOR_VERSION, int(seed)])
    n_rooms = int(rng.integers(cfg.min_rooms, cfg.max_rooms + 1))
    area = n_rooms * rng.uniform(*cfg.room_area)
    aspect = rng.uniform(*cfg.aspect)
    width = _q(max(2 * cfg.min_room_side, math.sqrt(area * aspect)))
    depth = _q(max(cfg.min_room_side, area / width))
    leaves, cuts = _partition(rng, _Rect(0.0, 0.0, width, depth), n_rooms, cfg)
    types = _assign_types(rng, leaves)
    rooms = [
        Room(f"room_{k}", types[k], [(r.x0, r.y0), (r.x1, r.y0), (r.x1, r.y1), (r.x0, r.y1)])
        for k, r in enumerate(leaves)
    ]

    # Doors on a random spanning tree of the adjacency graph, plus some loops.
    min_overlap = cfg.door_width[1] + 2 * cfg.door_end_margin
    adj = _adjacency(leaves, min_overlap)
    order = rng.permutation(len(adj))
    parent = list(range(len(leaves)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    doors: list[Door] = []
    for k in order:
        i, j, kind, line, lo, hi = adj[int(k)]
        ri, rj = find(i), find(j)
        if ri == rj and rng.random() > cfg.extra_door_prob:
            continue
        parent[ri] = rj
        dw = _q(rng.uniform(*cfg.door_width))
        c = _q(rng.uniform(lo + cfg.door_end_margin + dw / 2, hi - cfg.door_end_margin - dw / 2))
        if kind == "v":
            doors.append(Door((line, c), dw, (rooms[i].room_id, rooms[j].room_id), math.pi / 2))
        else:
            doors.append(Door((c, line), dw, (rooms[i].room_id, rooms[j].room_id), 0.0))

    exterior = [((0.0, 0.0), (width, 0.0)), ((width, 0.0), (width, depth)), ((0.0, depth), (width, depth)), ((0.0, 0.0), (0.0, depth))]
    segments = [(a, b) if (a[0] <= b[0] and a[1] <= b[1]) else (b, a) for a, b in exterior + cuts]
    walls = _split_walls(segments, doors, cfg)
    mg = cfg.bounds_margin
    scene = Scene(
        scene_id=f"procedural-{seed:05d}",
        rooms=rooms,
        walls=walls,
        doors=doors,
        bounds=(-mg, -mg, _r(width + mg), _r(depth + mg)),
        seed=int(seed),
        source="procedural",
        meta={"generator_version": GENERATOR_VERSION, "n_rooms": len(rooms)},
    )
    scene.objects = furnish_house(rng, scene, cfg.wall_thickness)
    return scene
