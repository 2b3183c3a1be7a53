"""Small stand-ins for tests and demos of the cerebrum without the simulator.

- :class:`BoxWorld`: a floor with axis-aligned boxes, ray-cast analytically
  (depth and per-pixel box ids), and a discrete-action robot over it
  (:class:`BoxRobot`, a :class:`navcore.types.Robot`).
- :class:`ScriptedVLM`: a VLM whose answers are given in advance, call by
  call, to drive the rule layer through exact sequences.
- :class:`BoxVLM`: a VLM that reads the BoxWorld's box ids (perfect answers),
  for short closed-loop tests.

Nothing here is used by the navigation core itself.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from navcore.embodiment import PRESETS, Embodiment
from navcore.geometry import pixel_rays, view_offset
from navcore.types import (
    ActResult,
    CameraIntrinsics,
    CameraSpec,
    Detection,
    DiscreteAction,
    Goal,
    GoalError,
    Observation,
    Pose2D,
    Relation,
    SemanticNode,
    TargetProfile,
    VelocityCommand,
    Verdict,
    VLMCall,
)


@dataclass
class Box:
    x0: float
    y0: float
    x1: float
    y1: float
    height: float
    box_id: int
    label: str = "wall"
    color: tuple[int, int, int] = (200, 200, 200)
    z0: float = 0.0


@dataclass
class BoxWorld:
    boxes: list[Box]
    width: int = 160
    height: int = 120
    hfov_deg: float = 79.0
    camera_height: float = 0.88

    def camera(self) -> CameraSpec:
        return CameraSpec(CameraIntrinsics.from_hfov(self.width, self.height, self.hfov_deg), height=self.camera_height)

    def render(self, pose: Pose2D) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rgb, depth, box ids) seen from ``pose`` by a level camera."""
        cam = self.camera()
        vs, us = np.mgrid[0:self.height, 0:self.width]
        rays = pixel_rays(cam.intrinsics, us.ravel() + 0.5, vs.ravel() + 0.5)
        fwd, left, up = rays[:, 2], -rays[:, 0], -rays[:, 1]
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        dx, dy, dz = c * fwd - s * left, s * fwd + c * left, up
        ox, oy, oz = pose.x, pose.y, cam.height
        best = np.full(dx.shape, np.inf)
        ids = np.zeros(dx.shape, np.int32)
        with np.errstate(divide="ignore", invalid="ignore"):
            t_floor = np.where(dz < 0, -oz / dz, np.inf)
        best = np.minimum(best, t_floor)
        for b in self.boxes:
            with np.errstate(divide="ignore", invalid="ignore"):
                tx1, tx2 = (b.x0 - ox) / dx, (b.x1 - ox) / dx
                ty1, ty2 = (b.y0 - oy) / dy, (b.y1 - oy) / dy
                tz1, tz2 = (b.z0 - oz) / dz, (b.height - oz) / dz
            tmin = np.maximum.reduce([np.minimum(tx1, tx2), np.minimum(ty1, ty2), np.minimum(tz1, tz2)])
            tmax = np.minimum.reduce([np.maximum(tx1, tx2), np.maximum(ty1, ty2), np.maximum(tz1, tz2)])
            hit = (tmax >= np.maximum(tmin, 0)) & (tmin > 0) & (tmin < best)
            best = np.where(hit, tmin, best)
            ids = np.where(hit, b.box_id, ids)
        depth = np.where(np.isfinite(best), best, 0.0).astype(np.float32).reshape(self.height, self.width)
        ids = ids.reshape(self.height, self.width)
        palette = {b.box_id: b.color for b in self.boxes}
        rgb = np.full((self.height, self.width, 3), 140, np.uint8)
        for bid, col in palette.items():
            rgb[ids == bid] = col
        return rgb, depth, ids

    def blocked(self, x: float, y: float, radius: float) -> bool:
        for b in self.boxes:
            if b.z0 > 0.5:
                continue
            cx, cy = min(max(x, b.x0), b.x1), min(max(y, b.y0), b.y1)
            if math.hypot(x - cx, y - cy) < radius:
                return True
        return False


def room_world(size: float = 6.0, objects: list[Box] | None = None, thickness: float = 0.1) -> BoxWorld:
    """A square room [0, size]^2 with four walls and the given objects."""
    t = thickness
    walls = [
        Box(-t, -t, size + t, 0, 2.5, 1), Box(-t, size, size + t, size + t, 2.5, 2),
        Box(-t, 0, 0, size, 2.5, 3), Box(size, 0, size + t, size, 2.5, 4),
    ]
    return BoxWorld(walls + list(objects or []))


class BoxRobot:
    """Habitat-style discrete robot in a BoxWorld (collision = blocked move)."""

    def __init__(self, world: BoxWorld, start: Pose2D, embodiment: Embodiment | None = None) -> None:
        self.world = world
        self.pose = start
        self._body = embodiment or PRESETS["habitat"]
        self.frame_id = 0
        self.last_ids: np.ndarray | None = None
        self.last_rgb: np.ndarray | None = None
        self.stopped = False
        self.collisions = 0

    @property
    def embodiment(self) -> Embodiment:
        return self._body

    def observe(self) -> Observation:
        rgb, depth, ids = self.world.render(self.pose)
        self.last_ids, self.last_rgb = ids, rgb
        self.frame_id += 1
        return Observation(rgb, depth, self.pose, self.world.camera(), time=float(self.frame_id), frame_id=self.frame_id)

    def act(self, command) -> ActResult:
        p = self.pose
        if command is DiscreteAction.STOP or (isinstance(command, VelocityCommand) and command.stop):
            self.stopped = True
            return ActResult()
        if command is DiscreteAction.TURN_LEFT:
            self.pose = Pose2D(p.x, p.y, p.yaw + math.radians(30))
        elif command is DiscreteAction.TURN_RIGHT:
            self.pose = Pose2D(p.x, p.y, p.yaw - math.radians(30))
        elif command is DiscreteAction.MOVE_FORWARD:
            nx, ny = p.x + 0.25 * math.cos(p.yaw), p.y + 0.25 * math.sin(p.yaw)
            if self.world.blocked(nx, ny, self._body.inscribed_radius):
                self.collisions += 1
                return ActResult(collided=True, moved=0.0)
            self.pose = Pose2D(nx, ny, p.yaw)
            return ActResult(moved=0.25)
        return ActResult()


def _call(prompt_id: str, raw: str = "", error: str | None = None) -> VLMCall:
    return VLMCall(backend="fake", model="fake", prompt_id=prompt_id, raw_text=raw, error=error)


@dataclass
class ScriptedVLM:
    """Answers popped from per-call queues; an empty queue gives the default answer.

    ``detections``: queue of detection lists; ``scene`` / ``instance``: queues of
    "yes" / "no" / "unknown"; ``waypoints``: queue of (u, v) or None. Every call
    is logged in ``log`` as (call name, argument shapes).
    """

    profile: TargetProfile = field(default_factory=lambda: TargetProfile("chair"))
    detections: deque = field(default_factory=deque)
    scene: deque = field(default_factory=deque)
    instance: deque = field(default_factory=deque)
    waypoints: deque = field(default_factory=deque)
    log: list = field(default_factory=list)
    name: str = "scripted"
    available: bool = True

    def parse_goal(self, goal: Goal) -> tuple[TargetProfile, VLMCall]:
        goal.validate()
        self.log.append(("parse_goal", goal.kind))
        return self.profile, _call("parse_goal", "{}")

    def detect(self, image, profile):
        self.log.append(("detect", image.shape))
        dets = self.detections.popleft() if self.detections else []
        return list(dets), _call("detect", f"{len(dets)} boxes")

    def verify_scene(self, image, profile):
        a = self.scene.popleft() if self.scene else "no"
        self.log.append(("verify_scene", a))
        return Verdict(a, reason=f"scripted {a}"), _call("verify_scene", a, None if a != "unknown" else "scripted failure")

    def verify_instance(self, crop, profile, goal_image=None):
        a = self.instance.popleft() if self.instance else "no"
        self.log.append(("verify_instance", crop.shape, a))
        return Verdict(a, reason=f"scripted {a}"), _call("verify_instance", a)

    def propose_waypoint(self, image, profile):
        wp = self.waypoints.popleft() if self.waypoints else None
        self.log.append(("propose_waypoint", wp))
        return wp, _call("propose_waypoint", str(wp))

    def relations(self, image, nodes):
        self.log.append(("relations", len(nodes)))
        return [], _call("relations", "[]")

    def count(self, name: str) -> int:
        return sum(1 for e in self.log if e[0] == name)


class BoxVLM:
    """Perfect answers read from a BoxRobot's last frame (box ids), for closed-loop tests."""

    name = "boxes"
    available = True

    def __init__(self, robot: BoxRobot, labels: dict[int, str], targets: set[int], min_pixels: int = 30) -> None:
        self.robot = robot
        self.labels = labels
        self.targets = targets
        self.min_pixels = min_pixels
        self.calls = 0

    def _ids(self, image: np.ndarray) -> np.ndarray:
        base = self.robot.last_rgb
        assert base is not None and self.robot.last_ids is not None
        off = view_offset(image, base)
        if image is base or off == (0, 0) and image.shape == base.shape:
            return self.robot.last_ids
        if off is None:
            return np.zeros(image.shape[:2], np.int32)
        r, c = off
        return self.robot.last_ids[r:r + image.shape[0], c:c + image.shape[1]]

    def parse_goal(self, goal: Goal):
        goal.validate()
        if goal.kind == "category" and goal.category and not any(ch.isalpha() for ch in goal.category):
            raise GoalError(f"{goal.category!r} is not a thing one can navigate to")
        self.calls += 1
        return TargetProfile(goal.category or "chair"), _call("parse_goal")

    def detect(self, image, profile):
        self.calls += 1
        ids = self._ids(image)
        out = []
        for bid, label in self.labels.items():
            m = ids == bid
            if m.sum() >= self.min_pixels:
                vs, us = np.nonzero(m)
                out.append(Detection((float(us.min()), float(vs.min()), float(us.max() + 1), float(vs.max() + 1)), label, 0.9))
        return out, _call("detect")

    def verify_scene(self, image, profile):
        self.calls += 1
        ids = self._ids(image)
        yes = any((ids == t).sum() >= self.min_pixels for t in self.targets)
        return Verdict("yes" if yes else "no"), _call("verify_scene")

    def verify_instance(self, crop, profile, goal_image=None):
        self.calls += 1
        ids = self._ids(crop)
        vals, counts = np.unique(ids[ids > 4], return_counts=True)
        yes = bool(vals.size) and int(vals[np.argmax(counts)]) in self.targets
        return Verdict("yes" if yes else "no"), _call("verify_instance")

    def propose_waypoint(self, image, profile):
        self.calls += 1
        return None, _call("propose_waypoint")

    def relations(self, image, nodes: list[tuple[SemanticNode, tuple]]) -> tuple[list[Relation], VLMCall]:
        self.calls += 1
        return [], _call("relations")
