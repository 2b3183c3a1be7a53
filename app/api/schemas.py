"""Request and response bodies of the REST API (pydantic; they are the OpenAPI schema)."""

from __future__ import annotations

import re
from datetime import UTC, datetime
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from missions.models import STATUSES
from navcore.events import MissionResultData

MissionStatus = Literal["queued", "running", "paused", "canceling", "succeeded", "failed", "canceled", "interrupted"]
assert set(MissionStatus.__args__) == set(STATUSES)  # type: ignore[attr-defined]

# Scenes come from seeds or registered ids; anything that looks like a file
# path or URL in a field that names a resource is refused outright.
_PATHLIKE = re.compile(r"[/\\]|^~|\.\.|^[A-Za-z]:|^file:|\.(json|gz|glb|gltf|ply|obj|yaml|yml|pgm|db)$", re.I)
PATH_REFUSAL = "file paths are not accepted here: scenes come from seeds or registered scene ids"


def refuses_path(value: str) -> bool:
    return bool(_PATHLIKE.search(value))


def refuse_path(value: str, what: str) -> str:
    if refuses_path(value):
        raise ValueError(f"{what} {value!r} looks like a file path; {PATH_REFUSAL}")
    return value


def iso(ts: float | None) -> str | None:
    return None if ts is None else datetime.fromtimestamp(ts, UTC).isoformat().replace("+00:00", "Z")


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class GoalIn(Strict):
    kind: Literal["category", "text", "image"]
    category: str | None = Field(None, max_length=100, description="any noun phrase (open vocabulary)")
    text: str | None = Field(None, max_length=1000)
    image_id: str | None = Field(None, max_length=64, description="from POST /goal-images")

    @model_validator(mode="after")
    def _needs_its_field(self) -> GoalIn:
        if self.kind == "category" and not (self.category or "").strip():
            raise ValueError("a category goal needs a non-empty category")
        if self.kind == "text" and not (self.text or "").strip():
            raise ValueError("a text goal needs a non-empty description")
        if self.kind == "image":
            if not (self.image_id or "").strip():
                raise ValueError("an image goal needs an image_id from POST /api/v1/goal-images")
            refuse_path(self.image_id or "", "image_id")
            if not re.fullmatch(r"[0-9a-f]{64}", self.image_id or ""):
                raise ValueError("image_id must be the id returned by POST /api/v1/goal-images")
        return self


class SceneIn(Strict):
    seed: int | None = Field(None, ge=0, le=2**31 - 1)
    scene_id: str | None = Field(None, max_length=64)

    @model_validator(mode="after")
    def _one_of(self) -> SceneIn:
        if (self.seed is None) == (self.scene_id is None):
            raise ValueError('give exactly one of {"seed": int} or {"scene_id": str}')
        if self.scene_id is not None:
            refuse_path(self.scene_id, "scene_id")
        return self


class MissionCreate(Strict):
    goal: GoalIn
    scene: SceneIn | None = None
    robot: str | None = Field(None, max_length=160, description=(
        "a preset (habitat, go2, g1, wheeled) or LxW in metres, either optionally with :field=value,... limits "
        "(e.g. 0.9x0.6:v_max=0.5,v_min=0)"))
    planner: Literal["fmm", "drl"] | None = None
    max_steps: int | None = Field(None, ge=1, le=5000)
    vlm_preset: Literal["perfect", "default", "hard"] | None = Field(
        None, description="simulated VLM preset for this mission (only when the server runs the simulated VLM)")
    labels: list[str] = Field(default_factory=list, max_length=20)

    @field_validator("robot")
    @classmethod
    def _robot(cls, v: str | None) -> str | None:
        return None if v is None else refuse_path(v, "robot")

    @field_validator("labels")
    @classmethod
    def _labels(cls, v: list[str]) -> list[str]:
        for label in v:
            if not label.strip() or len(label) > 40:
                raise ValueError("labels must be non-empty and at most 40 characters")
            refuse_path(label, "label")
        return v


class GoalOut(BaseModel):
    kind: str
    category: str | None = None
    text: str | None = None
    image_id: str | None = None


class MissionResult(MissionResultData):
    """A mission's outcome: the navigator's ``mission.result`` payload, as the API shows it."""


class MissionLinks(BaseModel):
    self: str
    events: str
    stream: str
    export: str
    review: str


class MissionOut(BaseModel):
    id: str
    status: MissionStatus
    message: str
    goal: GoalOut
    scene: dict[str, Any]
    robot: str
    planner: str
    vlm: str
    max_steps: int
    labels: list[str]
    source: str = Field(description="sim = the embedded simulator; scripted = the scripted demo source")
    created_at: str
    started_at: str | None
    ended_at: str | None
    duration_s: float | None
    queue_position: int | None = Field(None, description="1 = next to run; null when not waiting")
    last_seq: int
    result: MissionResult | None
    links: MissionLinks


class MissionPage(BaseModel):
    items: list[MissionOut]
    next: str | None = Field(None, description="cursor for the next (older) page; null on the last page")


class EventOut(BaseModel):
    seq: int
    t: float
    type: str
    data: dict[str, Any]


class EventPage(BaseModel):
    items: list[EventOut]
    next_after_seq: int | None = Field(None, description="pass as after_seq for more; null when this page was the last")


class GoalImageOut(BaseModel):
    image_id: str
    sha256: str
    width: int
    height: int
    media_type: str
    scene_seed: int | None = Field(None, description="for pictures taken in a simulated house: its seed")
    category: str | None = Field(None, description="for pictures taken in a simulated house: what they show")


class GoalShotIn(Strict):
    seed: int = Field(..., ge=0, le=2**31 - 1, description="the house to take the picture in")
    category: str | None = Field(None, max_length=100, description="what to photograph; any object when omitted")
    pick: int = Field(0, ge=0, le=1000, description="another picture: a different instance / viewpoint")


class SceneOut(BaseModel):
    scene_id: str
    kind: Literal["procedural", "registered"]
    seed: int | None = None
    description: str = ""


class ScenesOut(BaseModel):
    items: list[SceneOut]
    note: str = "any seed works as {\"seed\": N}; registered scenes are DIR/scenes/<id>.json"


class VocabularyOut(BaseModel):
    categories: list[str]
    open_vocabulary: bool = True
    note: str = "goals are open-vocabulary: any noun phrase is accepted"


class Pose(BaseModel):
    x: float
    y: float
    yaw: float


class RobotState(BaseModel):
    robot: str
    body: str
    mission_id: str | None
    status: str
    pose: Pose | None = None
    step: int | None = None
    path_length: float | None = None
    command: str | None = None


class StopOut(BaseModel):
    stopped: bool
    mission_id: str | None
    message: str


class Health(BaseModel):
    status: Literal["ok"]
    source: str
    navigator_available: bool
    robot: str
    planner: str
    vlm: str
    max_steps: int
    viser_port: int | None
    replay_viser_port: int | None
    auth_required: bool
    queue_length: int
    running: str | None
    missions: dict[str, int]


class ReplayIn(Strict):
    seq: int = Field(..., ge=0, le=2**62)


class ReplayOut(BaseModel):
    mission_id: str
    seq: int
    last_seq: int
    t: float
