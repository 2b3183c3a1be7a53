"""Where the simulated VLM points when asked for a waypoint.

Common sense, not truth about the target: visible floor is scored by how
often the target category is found in the room it lies in (``ROOM_PRIOR``),
doorways into rooms not yet visited get that room's score with a bonus, and
farther floor is preferred (more progress per query). Then the error model:
no waypoint at ``waypoint_none``; at ``waypoint_misdirect`` a floor point the
prior does not favour. Only floor that is safe for a robot is considered:
back-projected to z ~ 0, background in the instance image, and clear of
furniture footprints and walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from navcore.geometry import body_to_world, camera_to_body, pixel_rays
from navcore.sim.truth import FrameTruth, GroundTruth
from navcore.sim.vlm_perception import canon
from navcore.sim.vlm_presets import PRIOR_DOOR_BONUS, PRIOR_UNKNOWN_ROOM, ROOM_PRIOR, SimVLMConfig

FLOOR_Z_TOL = 0.05  # m: back-projected points this close to z = 0 are floor
# "Safe" floor keeps this far from furniture footprints and walls: the Habitat
# body's 0.18 m radius plus a margin. The model does not know the body either.
FLOOR_CLEARANCE_M = 0.35
ROOM_DEPTH_M = 4.0  # floor this far away counts as full progress: about a room's depth


@dataclass
class FloorSample:
    us: np.ndarray
    vs: np.ndarray
    xy: np.ndarray  # (N, 2) world
    distance: np.ndarray  # (N,) m from the camera
    room_ids: list[str | None]


def floor_samples(ft: FrameTruth, truth: GroundTruth, stride: int = 12) -> FloorSample | None:
    """Visible floor pixels on a grid, away from obstacles and the image border, with their rooms."""
    if ft.pose is None or ft.camera is None or ft.depth is None or ft.offset != (0, 0):
        return None
    ids, depth = ft.instance_ids, ft.depth
    h, w = ids.shape
    vs, us = np.mgrid[stride // 2:h:stride, stride // 2:w:stride]
    d = depth[vs, us]
    ok = (ids[vs, us] == 0) & (d > 0)
    # "safe": the grid neighbours are floor-coloured background too (a cheap erosion)
    pad = np.pad(ok, 1, constant_values=False)
    ok = ok & pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    if not ok.any():
        return None
    us, vs, d = us[ok], vs[ok], d[ok]
    pts = pixel_rays(ft.camera.intrinsics, us.astype(np.float64), vs.astype(np.float64)) * d[:, None]
    world = body_to_world(camera_to_body(pts, ft.camera), ft.pose)
    floor = np.abs(world[:, 2]) < FLOOR_Z_TOL
    if not floor.any():
        return None
    safe = floor.copy()
    safe[floor] = clearance(truth, world[floor, :2]) > FLOOR_CLEARANCE_M
    if not safe.any():
        return None
    xy = world[safe, :2]
    dist = np.hypot(xy[:, 0] - ft.pose.x, xy[:, 1] - ft.pose.y)
    return FloorSample(us[safe].astype(np.float64), vs[safe].astype(np.float64), xy, dist, rooms_at(truth, xy))


def clearance(truth: GroundTruth, xy: np.ndarray) -> np.ndarray:
    """Distance (m) from each point to the nearest floor-standing object footprint or wall."""
    best = np.full(len(xy), np.inf)
    x, y = xy[:, 0], xy[:, 1]
    lo, hi = xy.min(axis=0) - 3.0, xy.max(axis=0) + 3.0  # objects far from every sample cannot matter
    for o in truth.objects:
        if o.position[2] - o.size[2] / 2 > 1.0 or o.size[2] < 0.05:
            continue  # wall-mounted things and rugs do not block the floor
        if not (lo[0] <= o.position[0] <= hi[0] and lo[1] <= o.position[1] <= hi[1]):
            continue
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        dx, dy = x - o.position[0], y - o.position[1]
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        d = np.hypot(np.maximum(np.abs(lx) - o.size[0] / 2, 0.0), np.maximum(np.abs(ly) - o.size[1] / 2, 0.0))
        np.minimum(best, d, out=best)
    for wall in truth.scene.walls:
        ax, ay = wall.a
        bx, by = wall.b
        if max(ax, bx) < lo[0] or min(ax, bx) > hi[0] or max(ay, by) < lo[1] or min(ay, by) > hi[1]:
            continue
        vx, vy = bx - ax, by - ay
        L2 = vx * vx + vy * vy
        t = np.clip(((x - ax) * vx + (y - ay) * vy) / L2, 0.0, 1.0) if L2 > 0 else np.zeros_like(x)
        d = np.hypot(x - (ax + t * vx), y - (ay + t * vy)) - wall.thickness / 2
        np.minimum(best, d, out=best)
    return best


def rooms_at(truth: GroundTruth, xy: np.ndarray) -> list[str | None]:
    """Room id at each point (vectorised even-odd test per room polygon)."""
    out: list[str | None] = [None] * len(xy)
    x, y = xy[:, 0], xy[:, 1]
    unassigned = np.ones(len(xy), bool)
    for room in truth.scene.rooms:
        pts = np.asarray(room.polygon, dtype=np.float64)
        inside = np.zeros(len(xy), bool)
        x1, y1 = pts[:, 0], pts[:, 1]
        x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
        for i in range(len(pts)):
            crosses = (y1[i] > y) != (y2[i] > y)
            with np.errstate(divide="ignore", invalid="ignore"):
                xi = x1[i] + (y - y1[i]) * (x2[i] - x1[i]) / (y2[i] - y1[i])
            inside ^= crosses & (x < xi)
        hit = inside & unassigned
        for k in np.nonzero(hit)[0]:
            out[k] = room.room_id
        unassigned &= ~hit
    return out


def room_scores(truth: GroundTruth, category: str, room_ids: list[str | None]) -> np.ndarray:
    """Prior score of each floor sample's room (from ``ROOM_PRIOR``)."""
    prior = ROOM_PRIOR.get(canon(category), {})
    by_room = {r: prior.get(truth.room_type(r) or "", PRIOR_UNKNOWN_ROOM) for r in set(room_ids)}
    return np.array([by_room[r] for r in room_ids], dtype=np.float64)


def choose_waypoint(ft: FrameTruth, truth: GroundTruth, category: str, config: SimVLMConfig,
                    rng: np.random.Generator) -> tuple[float, float] | None:
    """A floor pixel (u, v) of this frame toward where ``category`` usually is, or None."""
    if config.waypoint_none > 0 and rng.random() < config.waypoint_none:
        return None
    fs = floor_samples(ft, truth)
    if fs is None:
        return None
    score = room_scores(truth, category, fs.room_ids)
    prior = ROOM_PRIOR.get(canon(category), {})
    here = truth.scene.room_at(ft.pose.x, ft.pose.y) if ft.pose is not None else None
    here_id = here.room_id if here is not None else None
    for door in truth.scene.doors:
        near = np.hypot(fs.xy[:, 0] - door.center[0], fs.xy[:, 1] - door.center[1]) < max(0.5, door.width)
        if not near.any():
            continue
        for rid in door.rooms:
            if rid is not None and rid != here_id and rid not in truth.visited_rooms:
                rtype = truth.room_type(rid)
                score[near] = np.maximum(score[near], PRIOR_DOOR_BONUS * prior.get(rtype, PRIOR_UNKNOWN_ROOM))
    utility = score * (0.5 + 0.5 * np.minimum(1.0, fs.distance / ROOM_DEPTH_M))
    best = score.max()
    if config.waypoint_misdirect > 0 and rng.random() < config.waypoint_misdirect:
        pool = np.nonzero(score < best - 1e-9)[0]
        if pool.size == 0:
            pool = np.arange(len(score))
        k = int(rng.choice(pool))
    else:
        top = np.nonzero(score >= best - 1e-9)[0]
        order = top[np.argsort(-utility[top])]
        k = int(rng.choice(order[: max(1, len(order) // 5)]))
    return (float(fs.us[k]), float(fs.vs[k]))
