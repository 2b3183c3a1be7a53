"""Data that crosses module boundaries in the navigation core.

Units are metres, radians and seconds. World frame: z up, floor at z = 0, yaw
counter-clockwise from +x. Robot frame: x forward, y left. Images are numpy
arrays: RGB ``uint8 (H, W, 3)``, depth ``float32 (H, W)`` in metres along the
optical axis, 0 where there is no return.

Nothing here carries ground truth: an :class:`Observation` is what a real
robot could also produce.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Literal, Protocol, runtime_checkable

import numpy as np

# --------------------------------------------------------------------------- poses


@dataclass(frozen=True)
class Pose2D:
    """Planar pose in the world (or odometry) frame: metres and radians."""

    x: float
    y: float
    yaw: float

    def to_robot_frame(self, px: float | np.ndarray, py: float | np.ndarray):
        """World point(s) -> robot frame (x forward, y left)."""
        dx, dy = px - self.x, py - self.y
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return c * dx + s * dy, -s * dx + c * dy

    def to_world_frame(self, rx: float | np.ndarray, ry: float | np.ndarray):
        """Robot-frame point(s) -> world frame."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return self.x + c * rx - s * ry, self.y + s * rx + c * ry

    def distance_to(self, x: float, y: float) -> float:
        return math.hypot(x - self.x, y - self.y)


def wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


# --------------------------------------------------------------------------- camera


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics in pixels. Pixel (u, v): u to the right, v down."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_deg: float) -> CameraIntrinsics:
        """Square pixels, principal point at the image centre (Habitat's convention)."""
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, fx, fx, width / 2.0, height / 2.0)

    @property
    def hfov(self) -> float:
        return 2.0 * math.atan(self.width / (2.0 * self.fx))

    @property
    def vfov(self) -> float:
        return 2.0 * math.atan(self.height / (2.0 * self.fy))


@dataclass(frozen=True)
class CameraSpec:
    """A camera mounted on the robot: intrinsics, height of the optical centre
    above the floor (m), pitch (rad, negative looks down) and forward offset of
    the optical centre from the drive centre (m)."""

    intrinsics: CameraIntrinsics
    height: float = 0.88
    pitch: float = 0.0
    forward_offset: float = 0.0


# --------------------------------------------------------------------------- observation


@dataclass
class Observation:
    """One sensor snapshot. No ground truth.

    ``points``: optional (N, 2) obstacle points in the robot frame (x forward,
    y left), from a 2-D lidar or from depth in a height band.
    ``velocity``: the robot's current (v, w) from odometry.
    ``frame_id``: a counter the robot assigns to each observation.
    """

    rgb: np.ndarray
    depth: np.ndarray
    pose: Pose2D
    camera: CameraSpec
    time: float
    points: np.ndarray | None = None
    velocity: tuple[float, float] = (0.0, 0.0)
    frame_id: int = 0


# --------------------------------------------------------------------------- goals

GoalKind = Literal["category", "text", "image"]


class GoalError(ValueError):
    """A goal that cannot be navigated to (empty, not an image, too small...)."""


@dataclass
class Goal:
    """What the operator asked for: one of a category, a free text, an image."""

    kind: GoalKind
    category: str | None = None
    text: str | None = None
    image: np.ndarray | None = None

    MIN_IMAGE_SIDE = 32

    def validate(self) -> Goal:
        """Raise :class:`GoalError` with a human sentence when the goal is unusable."""
        if self.kind == "category":
            if not self.category or not self.category.strip():
                raise GoalError("a category goal needs a non-empty category")
        elif self.kind == "text":
            if not self.text or not self.text.strip():
                raise GoalError("a text goal needs a non-empty description")
        elif self.kind == "image":
            img = self.image
            if not isinstance(img, np.ndarray) or img.ndim != 3 or img.shape[2] != 3:
                raise GoalError("an image goal needs an RGB image (H, W, 3)")
            if min(img.shape[:2]) < self.MIN_IMAGE_SIDE:
                raise GoalError(
                    f"the goal image is {img.shape[1]}x{img.shape[0]} px; "
                    f"at least {self.MIN_IMAGE_SIDE} px a side is needed"
                )
        else:
            raise GoalError(f"unknown goal kind {self.kind!r}")
        return self

    def describe(self) -> str:
        if self.kind == "category":
            return f"category: {self.category}"
        if self.kind == "text":
            return f"text: {self.text}"
        shape = None if self.image is None else self.image.shape
        return f"image: {shape}"


@dataclass(frozen=True)
class ContextRelation:
    """A relation of the target to something else: ("next to", "bed"), ("in", "kitchen")."""

    relation: str
    object: str


@dataclass
class TargetProfile:
    """P = <c_core, A_attr, R_ctx>: the semantic layer's output, the rule layer's reference.

    ``attributes``: keys such as ``color``, ``material``, ``size``.
    ``room``: the room type when the goal names one ("in the kitchen").
    """

    core: str
    attributes: dict[str, str] = field(default_factory=dict)
    context: list[ContextRelation] = field(default_factory=list)
    room: str | None = None
    description: str = ""

    def summary(self) -> str:
        parts = [v for k, v in sorted(self.attributes.items())] + [self.core]
        text = " ".join(parts)
        for rel in self.context:
            text += f" {rel.relation} the {rel.object}"
        if self.room:
            text += f" in the {self.room}"
        return text


# --------------------------------------------------------------------------- perception

Box = tuple[float, float, float, float]  # x1, y1, x2, y2 in pixels, x1 < x2, y1 < y2


@dataclass
class Detection:
    """An open-vocabulary detection: a pixel box, label, score, optional mask."""

    box: Box
    label: str
    score: float = 1.0
    mask: np.ndarray | None = None

    @property
    def area(self) -> float:
        x1, y1, x2, y2 = self.box
        return max(0.0, x2 - x1) * max(0.0, y2 - y1)


VerdictAnswer = Literal["yes", "no", "unknown"]


@dataclass
class Verdict:
    """A verification answer. ``unknown`` when the call failed or was unreadable."""

    answer: VerdictAnswer
    confidence: float = 1.0
    reason: str = ""

    @property
    def is_yes(self) -> bool:
        return self.answer == "yes"

    @property
    def is_no(self) -> bool:
        return self.answer == "no"


@dataclass(frozen=True)
class Relation:
    """A scene-graph edge: subject <relation> object, e.g. ("lamp", "on", "table").

    Subjects and objects are node ids when known, else labels.
    """

    subject: str
    relation: str
    object: str


RELATIONS = ("on", "under", "next to", "in")


@dataclass
class VLMCall:
    """The record of one VLM call, real or simulated."""

    backend: str
    model: str
    prompt_id: str
    prompt_version: str = ""
    latency_s: float = 0.0
    simulated_latency: bool = False
    tokens_in: int | None = None
    tokens_out: int | None = None
    raw_text: str = ""
    error: str | None = None
    started_at: float = 0.0

    @property
    def ok(self) -> bool:
        return self.error is None


# --------------------------------------------------------------------------- semantic nodes

NodeState = Literal["candidate", "scene_verified", "verified", "rejected", "blacklisted"]


@dataclass
class NodeView:
    """One sighting of a semantic node: which frame, where in it, from where."""

    frame_id: int
    box: Box
    score: float
    label: str
    pose: Pose2D
    distance: float
    stage1: VerdictAnswer | None = None
    stage2: VerdictAnswer | None = None


@dataclass
class SemanticNode:
    """A detection lifted to 3-D and merged across views (world frame, metres)."""

    node_id: str
    label: str
    position: tuple[float, float, float]
    extent: tuple[float, float, float] = (0.0, 0.0, 0.0)
    views: list[NodeView] = field(default_factory=list)
    state: NodeState = "candidate"
    room: str | None = None


# --------------------------------------------------------------------------- commands


class DiscreteAction(enum.Enum):
    """Habitat's discrete actions (the paper's simulation protocol)."""

    STOP = "stop"
    MOVE_FORWARD = "move_forward"
    TURN_LEFT = "turn_left"
    TURN_RIGHT = "turn_right"


@dataclass(frozen=True)
class VelocityCommand:
    """Body velocity: v forward (m/s), w counter-clockwise (rad/s), held for dt seconds."""

    v: float
    w: float
    stop: bool = False


Command = DiscreteAction | VelocityCommand


@dataclass
class ActResult:
    """What the robot reports after a command: whether it was blocked."""

    collided: bool = False
    moved: float = 0.0


@runtime_checkable
class Robot(Protocol):
    """A body the navigator drives. The simulator is one implementation."""

    @property
    def embodiment(self):  # -> navcore.embodiment.Embodiment
        ...

    def observe(self) -> Observation: ...

    def act(self, command: Command) -> ActResult: ...
