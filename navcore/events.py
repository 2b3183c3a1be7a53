"""The navigator's typed events: one model for the store, the live scene, SSE and replay.

Every event has a ``type``, a per-mission sequence number ``seq`` (assigned by
the :class:`EventBus`), ``t`` (seconds since the mission started, simulated
time in benchmarks) and a typed ``data`` payload. Binary content (BEV rasters,
camera frames, crops) never sits in an event: the event names it by SHA-256
in ``data`` (``*_ref`` fields), and the bytes travel beside it to subscribers
as ``blobs`` (sha256 -> bytes), so the store can write them once as files.
"""

from __future__ import annotations

import hashlib
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any, Literal

from pydantic import BaseModel, Field

# ------------------------------------------------------------------ payloads


class MissionStatusData(BaseModel):
    status: str
    message: str = ""


class StepData(BaseModel):
    step: int
    x: float
    y: float
    yaw: float
    command: str  # "move_forward" | "turn_left" | "turn_right" | "stop" | "velocity"
    v: float = 0.0
    w: float = 0.0
    collided: bool = False
    path_length: float = 0.0
    frame_ref: str | None = None  # JPEG of the camera at this step, when stored


class MapUpdateData(BaseModel):
    """BEV raster as a PNG (0 unknown, 1 free, 2 occupied -> grey, white, black)."""

    map_ref: str
    origin_x: float  # world x of cell (0, 0)'s corner
    origin_y: float
    resolution: float  # m per cell
    width: int  # cells along x
    height: int  # cells along y
    explored_m2: float = 0.0


class FrontierItem(BaseModel):
    x: float
    y: float
    utility: float
    size: int  # cells
    distance: float | None = None  # geodesic, m
    coverage: bool = False  # mapped floor the detector never looked at, not unknown space


class FrontiersData(BaseModel):
    frontiers: list[FrontierItem]
    chosen: int | None = None


class WaypointData(BaseModel):
    x: float | None = None
    y: float | None = None
    u: float | None = None  # pixel
    v: float | None = None
    accepted: bool
    reason: str = ""
    frame_ref: str | None = None


class DetectionItem(BaseModel):
    box: tuple[float, float, float, float]
    label: str
    score: float
    node_id: str | None = None


class DetectionsData(BaseModel):
    frame_ref: str | None = None
    width: int
    height: int
    detections: list[DetectionItem]


class VerificationData(BaseModel):
    stage: Literal[1, 2]
    node_id: str | None = None
    label: str = ""
    verdict: Literal["yes", "no", "unknown"]
    reason: str = ""
    answer_text: str = ""
    latency_s: float = 0.0
    frame_ref: str | None = None
    crop_ref: str | None = None


class CooldownData(BaseModel):
    kind: Literal["long", "short", "none", "view"]  # "view": the frame shows nothing the detector has not seen
    steps: int
    until_step: int
    reason: str = ""


class GraphNode(BaseModel):
    id: str
    label: str
    x: float
    y: float
    z: float = 0.0
    state: str = "candidate"
    room: str | None = None


class GraphEdge(BaseModel):
    subject: str
    relation: str
    object: str


class SceneGraphData(BaseModel):
    nodes: list[GraphNode]
    edges: list[GraphEdge]


class TargetData(BaseModel):
    x: float | None = None
    y: float | None = None
    source: Literal["goal", "waypoint", "frontier", "none"]
    reason: str = ""
    node_id: str | None = None


class VLMCallData(BaseModel):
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


class MissionResultData(BaseModel):
    success: bool
    spl: float = 0.0
    path_length: float = 0.0
    geodesic_distance: float | None = None
    distance_to_goal: float | None = None
    collisions: int = 0
    steps: int = 0
    vlm_calls: int = 0
    vlm_latency_s: float = 0.0
    elapsed_s: float = 0.0
    failure_cause: str = ""


PAYLOADS: dict[str, type[BaseModel]] = {
    "mission.status": MissionStatusData,
    "step": StepData,
    "map.update": MapUpdateData,
    "frontiers": FrontiersData,
    "waypoint": WaypointData,
    "detections": DetectionsData,
    "verification": VerificationData,
    "cooldown": CooldownData,
    "scene_graph": SceneGraphData,
    "target": TargetData,
    "vlm.call": VLMCallData,
    "mission.result": MissionResultData,
}

EVENT_TYPES = tuple(PAYLOADS)


class Event(BaseModel):
    type: str
    seq: int = 0
    t: float = 0.0
    data: dict[str, Any] = Field(default_factory=dict)

    def payload(self) -> BaseModel:
        """The typed payload of this event."""
        return PAYLOADS[self.type].model_validate(self.data)


def make_event(payload: BaseModel, t: float = 0.0) -> Event:
    for name, cls in PAYLOADS.items():
        if type(payload) is cls:
            return Event(type=name, t=t, data=payload.model_dump(mode="json"))
    raise TypeError(f"not an event payload: {type(payload).__name__}")


def sha256_hex(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


Subscriber = Callable[[Event, Mapping[str, bytes]], None]


class EventBus:
    """Numbers events per mission and fans them out to subscribers.

    A subscriber that raises is reported once on stderr and dropped for that
    event; it never stops the mission.
    """

    def __init__(self, start_seq: int = 0, clock: Callable[[], float] | None = None) -> None:
        self._subs: list[Subscriber] = []
        self._seq = start_seq
        self._lock = threading.Lock()
        self._t0 = time.monotonic()
        self._clock = clock
        self.errors: list[str] = []

    def subscribe(self, fn: Subscriber) -> None:
        self._subs.append(fn)

    def unsubscribe(self, fn: Subscriber) -> None:
        if fn in self._subs:
            self._subs.remove(fn)

    @property
    def last_seq(self) -> int:
        return self._seq

    def now(self) -> float:
        return self._clock() if self._clock else time.monotonic() - self._t0

    def publish(self, payload: BaseModel, blobs: Mapping[str, bytes] | None = None, t: float | None = None) -> Event:
        ev = make_event(payload, t=self.now() if t is None else t)
        with self._lock:
            self._seq += 1
            ev.seq = self._seq
        blobs = blobs or {}
        for fn in list(self._subs):
            try:
                fn(ev, blobs)
            except Exception as exc:  # a broken subscriber must not kill a mission
                msg = f"event subscriber {getattr(fn, '__name__', fn)!r} failed on {ev.type}: {exc!r}"
                if msg not in self.errors:
                    self.errors.append(msg)
                    import sys

                    print(msg, file=sys.stderr)
        return ev
