"""Furniture placement by room priors, and the support / next-to relations.

Objects stand against walls, free in the room, on support surfaces or on
walls (see ``navcore.sim.catalog`` for the placement kinds). Floor objects are
axis-aligned (yaw a multiple of 90 deg) and keep clear of door approaches; a
room whose free floor would split apart loses its last-placed object, so the
navigable floor stays connected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from navcore.sim.catalog import (
    CATALOG,
    COLORS,
    OBJECTNAV_CATEGORIES,
    ROOM_PRIORS,
    SUPPORTS,
    CategorySpec,
)
from navcore.sim.scene import Door, Part, Room, Scene, SceneObject

_SIZE_SCALES = {"small": 0.82, "medium": 1.0, "large": 1.18}
DOOR_CLEARANCE = 0.9  # m kept free in front of every door, both sides (a body needs to turn in)
FLOOR_GAP = 0.08  # m between neighbouring floor objects
NEAR_GAP = 0.5  # m: footprints closer than this are "next to" each other
ROBOT_CLEARANCE = 0.25  # m: radius a body needs to move between furniture (Habitat agent 0.18 + margin)


@dataclass
class _Box2:
    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, o: _Box2, gap: float = 0.0) -> bool:
        return not (self.x1 + gap <= o.x0 or o.x1 + gap <= self.x0 or self.y1 + gap <= o.y0 or o.y1 + gap <= self.y0)

    def gap_to(self, o: _Box2) -> float:
        dx = max(0.0, max(o.x0 - self.x1, self.x0 - o.x1))
        dy = max(0.0, max(o.y0 - self.y1, self.y0 - o.y1))
        return math.hypot(dx, dy)


def _aabb(x: float, y: float, d: float, w: float, yaw: float) -> _Box2:
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    hx, hy = (c * d + s * w) / 2, (s * d + c * w) / 2
    return _Box2(x - hx, y - hy, x + hx, y + hy)


def parts_to_world(parts: list[Part], x: float, y: float, z0: float, yaw: float) -> list[Part]:
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for p in parts:
        px, py, pz = p.center
        out.append(Part((round(x + c * px - s * py, 4), round(y + s * px + c * py, 4), round(z0 + pz, 4)),
                        tuple(round(v, 4) for v in p.size), round(yaw + p.yaw, 4), p.color, p.material))
    return out


class _RoomFurnisher:
    def __init__(self, rng: np.random.Generator, room: Room, doors: list[Door], wall_t: float, used: dict[str, set]):
        self.rng = rng
        self.room = room
        xs = [p[0] for p in room.polygon]
        ys = [p[1] for p in room.polygon]
        self.x0, self.x1 = min(xs) + wall_t / 2, max(xs) - wall_t / 2
        self.y0, self.y1 = min(ys) + wall_t / 2, max(ys) - wall_t / 2
        self.keepout = []
        for d in doors:
            if room.room_id not in d.rooms:
                continue
            cx, cy = d.center
            half = d.width / 2 + 0.1
            if abs(d.yaw - math.pi / 2) < 1e-6:  # door in a vertical wall
                self.keepout.append(_Box2(cx - DOOR_CLEARANCE, cy - half, cx + DOOR_CLEARANCE, cy + half))
            else:
                self.keepout.append(_Box2(cx - half, cy - DOOR_CLEARANCE, cx + half, cy + DOOR_CLEARANCE))
        self.floor: list[tuple[SceneObject, _Box2]] = []  # objects that block the floor
        self.mounted: list[_Box2] = []
        self.flat: list[_Box2] = []
        self.on_top: dict[int, list[_Box2]] = {}
        self.objects: list[SceneObject] = []
        self.used = used  # house-wide (category -> used colour/material pairs): distractors differ

    # ---------------------------------------------------------------- attributes
    def _attributes(self, spec: CategorySpec) -> tuple[str, str, str, float]:
        combos = [(c, m) for c in spec.colors for m in spec.materials]
        fresh = [cm for cm in combos if cm not in self.used.setdefault(spec.name, set())]
        pool = fresh or combos
        color, material = pool[int(self.rng.integers(len(pool)))]
        self.used[spec.name].add((color, material))
        size_class = ("small", "medium", "large")[int(self.rng.integers(3))]
        scale = _SIZE_SCALES[size_class] * float(self.rng.uniform(0.96, 1.04))
        return color, material, size_class, scale

    def _make(self, iid: int, spec: CategorySpec, x: float, y: float, z0: float, yaw: float, scale: float,
              color: str, material: str, size_class: str, support: int | None = None,
              dims: tuple[float, float, float] | None = None) -> SceneObject:
        d, w, h = dims or tuple(v * scale for v in spec.size)
        parts = parts_to_world(spec.builder(d, w, h, COLORS[color], material), x, y, z0, yaw)
        return SceneObject(
            instance_id=iid, category=spec.name, color=color, material=material, size_class=size_class,
            room_id=self.room.room_id, position=(round(x, 4), round(y, 4), round(z0 + h / 2, 4)),
            size=(round(d, 4), round(w, 4), round(h, 4)), yaw=round(yaw, 4), parts=parts, support=support,
        )

    # ---------------------------------------------------------------- placement tests
    def _floor_free(self, box: _Box2, ignore: SceneObject | None = None) -> bool:
        if box.x0 < self.x0 - 1e-6 or box.x1 > self.x1 + 1e-6 or box.y0 < self.y0 - 1e-6 or box.y1 > self.y1 + 1e-6:
            return False
        if any(box.overlaps(k) for k in self.keepout):
            return False
        return not any(o is not ignore and box.overlaps(b, FLOOR_GAP) for o, b in self.floor)

    def _wall_pose(self, d: float, w: float, inset: float = 0.02) -> tuple[float, float, float]:
        side = int(self.rng.integers(4))
        if side in (0, 1):  # west / east wall, object faces into the room along +-x
            lo, hi = self.y0 + w / 2, self.y1 - w / 2
            y = float(self.rng.uniform(lo, hi)) if hi > lo else (self.y0 + self.y1) / 2
            x = self.x0 + inset + d / 2 if side == 0 else self.x1 - inset - d / 2
            return x, y, 0.0 if side == 0 else math.pi
        lo, hi = self.x0 + w / 2, self.x1 - w / 2
        x = float(self.rng.uniform(lo, hi)) if hi > lo else (self.x0 + self.x1) / 2
        y = self.y0 + inset + d / 2 if side == 2 else self.y1 - inset - d / 2
        return x, y, math.pi / 2 if side == 2 else -math.pi / 2

    def _keep_if_connected(self, obj: SceneObject, box) -> bool:
        """Keep a floor object only if the room's free floor stays connected with it."""
        self.floor.append((obj, box))
        if self._connected():
            return True
        self.floor.pop()
        return False

    def _connected(self) -> bool:
        """Is the free floor (for a body of ROBOT_CLEARANCE) one piece that reaches every door?"""
        res = 0.05
        nx, ny = int(math.ceil((self.x1 - self.x0) / res)), int(math.ceil((self.y1 - self.y0) / res))
        blocked = np.zeros((ny, nx), np.uint8)
        for _, b in self.floor:
            c0, c1 = int((b.x0 - self.x0) / res), int(math.ceil((b.x1 - self.x0) / res))
            r0, r1 = int((b.y0 - self.y0) / res), int(math.ceil((b.y1 - self.y0) / res))
            blocked[max(0, r0):max(0, r1), max(0, c0):max(0, c1)] = 1
        free = (1 - blocked).astype(np.uint8)
        free[0, :] = free[-1, :] = 0
        free[:, 0] = free[:, -1] = 0
        dist = cv2.distanceTransform(free, cv2.DIST_L2, 3) * res
        ok = (dist >= ROBOT_CLEARANCE).astype(np.uint8)
        n, labels = cv2.connectedComponents(ok, connectivity=8)
        if n <= 1:
            return False
        sizes = np.bincount(labels.ravel())[1:]
        main = 1 + int(np.argmax(sizes))
        if sizes.max() < 0.6 * ok.sum():
            return False
        for k in self.keepout:  # every door approach must touch the main free area
            cc = int(((min(max((k.x0 + k.x1) / 2, self.x0), self.x1)) - self.x0) / res)
            rr = int(((min(max((k.y0 + k.y1) / 2, self.y0), self.y1)) - self.y0) / res)
            win = labels[max(0, rr - 8):rr + 9, max(0, cc - 8):cc + 9]
            if not (win == main).any():
                return False
        return True

    # ---------------------------------------------------------------- placers
    def place(self, iid: int, spec: CategorySpec) -> SceneObject | None:
        color, material, size_class, scale = self._attributes(spec)
        d, w, h = (v * scale for v in spec.size)
        kind = spec.placement
        if kind == "seat":
            return self._place_seat(iid, spec, color, material, size_class, scale)
        if kind == "on":
            return self._place_on(iid, spec, color, material, size_class, scale)
        for _ in range(40):
            if kind in ("wall", "corner"):
                x, y, yaw = self._wall_pose(d, w, 0.02 if kind == "wall" else 0.08)
            elif kind in ("center", "flat"):
                # long side (local y when w >= d) along the room's long axis
                yaw = math.pi / 2 if (self.x1 - self.x0 >= self.y1 - self.y0) == (w >= d) else 0.0
                box = _aabb(0, 0, d, w, yaw)
                jx = max(0.0, (self.x1 - self.x0) - (box.x1 - box.x0)) * 0.25
                jy = max(0.0, (self.y1 - self.y0) - (box.y1 - box.y0)) * 0.25
                x = (self.x0 + self.x1) / 2 + float(self.rng.uniform(-jx, jx))
                y = (self.y0 + self.y1) / 2 + float(self.rng.uniform(-jy, jy))
            elif kind == "mounted":
                x, y, yaw = self._wall_pose(d, w, 0.0)
                box = _aabb(x, y, d, w, yaw)
                if any(box.overlaps(b, 0.1) for b in self.mounted) or any(box.overlaps(k) for k in self.keepout):
                    continue
                lo, hi = spec.mount_height
                obj = self._make(iid, spec, x, y, float(self.rng.uniform(lo, hi)), yaw, scale, color, material, size_class)
                self.mounted.append(box)
                return obj
            else:
                return None
            box = _aabb(x, y, d, w, yaw)
            if kind == "flat":
                if any(box.overlaps(b) for b in self.flat) or box.x0 < self.x0 or box.x1 > self.x1 or box.y0 < self.y0 or box.y1 > self.y1:
                    d, w = d * 0.85, w * 0.85
                    continue
                self.flat.append(box)
                return self._make(iid, spec, x, y, 0.0, yaw, scale, color, material, size_class, dims=(d, w, h))
            if not self._floor_free(box):
                continue
            obj = self._make(iid, spec, x, y, 0.0, yaw, scale, color, material, size_class)
            if self._keep_if_connected(obj, box):
                return obj
        return None

    def _place_seat(self, iid, spec, color, material, size_class, scale) -> SceneObject | None:
        d, w, _ = (v * scale for v in spec.size)
        anchors = [o for o, _ in self.floor if o.category in ("dining_table", "desk")]
        for _ in range(12):
            if anchors:
                t = anchors[int(self.rng.integers(len(anchors)))]
                td, tw = t.size[0], t.size[1]
                if t.category == "desk":
                    lx, ly, face = td / 2 + d / 2 - 0.1, float(self.rng.uniform(-tw / 4, tw / 4)), math.pi
                else:
                    side = int(self.rng.integers(4))
                    if side < 2:
                        lx = (td / 2 + d / 2 - 0.12) * (1 if side == 0 else -1)
                        ly = float(self.rng.uniform(-tw / 2 + w / 2, tw / 2 - w / 2)) if tw > w else 0.0
                        face = math.pi if side == 0 else 0.0
                    else:
                        ly = (tw / 2 + d / 2 - 0.12) * (1 if side == 2 else -1)
                        lx, face = 0.0, -math.pi / 2 if side == 2 else math.pi / 2
                c, s = math.cos(t.yaw), math.sin(t.yaw)
                x, y, yaw = t.position[0] + c * lx - s * ly, t.position[1] + s * lx + c * ly, t.yaw + face
                box = _aabb(x, y, d, w, yaw)
                if not self._floor_free(box, ignore=t) or any(box.overlaps(b, 0.02) for o, b in self.floor if o is not t and o.category == "chair"):
                    continue
            else:
                x, y, yaw = self._wall_pose(d, w, 0.05)
                box = _aabb(x, y, d, w, yaw)
                if not self._floor_free(box):
                    continue
            obj = self._make(iid, spec, x, y, 0.0, yaw, scale, color, material, size_class)
            if self._keep_if_connected(obj, box):
                return obj
        return None

    def _place_on(self, iid, spec, color, material, size_class, scale) -> SceneObject | None:
        hosts = [o for o in self.objects if spec.name in SUPPORTS.get(o.category, ())]
        d, w, h = (v * scale for v in spec.size)
        if spec.name == "plant":  # a small potted plant on a surface
            d, w, h, size_class = d * 0.45, w * 0.45, h * 0.4, "small"
        for _ in range(15):
            if not hosts:
                break
            host = hosts[int(self.rng.integers(len(hosts)))]
            hd, hw = host.size[0], host.size[1]
            top = max(p.center[2] + p.size[2] / 2 for p in host.parts) if host.category != "bed" else host.position[2] - host.size[2] / 2 + 0.5
            if hd < d + 0.04 or hw < w + 0.04:
                continue
            if spec.name == "tv_monitor":
                lx = -hd / 2 + d / 2 + 0.02
            else:
                lx = float(self.rng.uniform(-hd / 2 + d / 2 + 0.02, hd / 2 - d / 2 - 0.02))
            ly = float(self.rng.uniform(-hw / 2 + w / 2 + 0.02, hw / 2 - w / 2 - 0.02))
            c, s = math.cos(host.yaw), math.sin(host.yaw)
            x, y = host.position[0] + c * lx - s * ly, host.position[1] + s * lx + c * ly
            box = _aabb(x, y, d, w, host.yaw)
            taken = self.on_top.setdefault(host.instance_id, [])
            if any(box.overlaps(b, 0.03) for b in taken):
                continue
            taken.append(box)
            return self._make(iid, spec, x, y, top, host.yaw, scale, color, material, size_class, support=host.instance_id, dims=(d, w, h))
        if spec.name == "tv_monitor":  # no stand: hang it on the wall
            for _ in range(20):
                x, y, yaw = self._wall_pose(0.08, w, 0.0)
                box = _aabb(x, y, 0.08, w, yaw)
                if any(box.overlaps(b, 0.1) for b in self.mounted) or any(box.overlaps(k) for k in self.keepout):
                    continue
                self.mounted.append(box)
                return self._make(iid, spec, x, y, float(self.rng.uniform(1.05, 1.25)), yaw, scale, color, material, size_class, dims=(0.08, w, h))
        return None


_PLACEMENT_ORDER = {"wall": 0, "center": 1, "flat": 2, "seat": 3, "corner": 4, "on": 5, "mounted": 6}


def furnish_house(rng: np.random.Generator, scene: Scene, wall_t: float) -> list[SceneObject]:
    """Place furniture in every room of ``scene``; returns objects with ids 1..N and relations."""
    used: dict[str, set] = {}
    objects: list[SceneObject] = []
    next_id = 1
    for room in scene.rooms:
        f = _RoomFurnisher(rng, room, scene.doors, wall_t, used)
        wanted: list[str] = []
        for cat, prob, (lo, hi) in ROOM_PRIORS.get(room.room_type, []):
            if rng.random() < prob:
                wanted += [cat] * int(rng.integers(lo, hi + 1))
        # bigger things first so they find wall space; stable by prior order otherwise
        wanted.sort(key=lambda c: (_PLACEMENT_ORDER[CATALOG[c].placement], -CATALOG[c].size[1] * CATALOG[c].size[0]))
        for cat in wanted:
            obj = f.place(next_id, CATALOG[cat])
            if obj is not None:
                f.objects.append(obj)
                next_id += 1
        objects += f.objects
    relate_objects(objects)
    return objects


def relate_objects(objects: list[SceneObject]) -> None:
    """Fill ``near``: objects in the same room whose footprints are within NEAR_GAP."""
    boxes = {o.instance_id: _aabb(o.position[0], o.position[1], o.size[0], o.size[1], o.yaw) for o in objects}
    for o in objects:
        cands = []
        for p in objects:
            if p is o or p.room_id != o.room_id or p.support == o.instance_id or o.support == p.instance_id:
                continue
            if p.category == o.category:
                continue  # "the chair next to the chair" singles nothing out
            g = boxes[o.instance_id].gap_to(boxes[p.instance_id])
            if g < NEAR_GAP:
                cands.append((g, p.instance_id))
        o.near = [i for _, i in sorted(cands)[:5]]


def objectnav_categories_present(scene: Scene) -> list[str]:
    present = set(scene.categories())
    return [c for c in OBJECTNAV_CATEGORIES if c in present]
