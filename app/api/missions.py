"""/api/v1/missions: submit, list, inspect, control, events, frames, export."""

from __future__ import annotations

import base64
import binascii
from datetime import UTC, datetime
from typing import Annotated

from fastapi import APIRouter, Path, Query, Request, Response
from fastapi.responses import StreamingResponse

from app.api.convert import API, mission_out
from app.api.deps import Auth, RunnerDep, SettingsDep, StoreDep
from app.api.errors import ApiProblem
from app.api.schemas import (
    EventOut,
    EventPage,
    MissionCreate,
    MissionOut,
    MissionPage,
    MissionStatus,
)
from missions.export import export_lines
from missions.scenes import resolve_scene_id
from missions.store import MissionQuery
from navcore.embodiment import EmbodimentError, parse_body
from navcore.events import EVENT_TYPES

router = APIRouter(prefix="/missions", tags=["missions"])

MissionId = Annotated[str, Path(max_length=64, description="mission id, e.g. m-0123456789abcdef")]
MAX_SEQ = 2**62  # SQLite integers are 64-bit; larger values would overflow


def _cursor_encode(pk: int) -> str:
    return base64.urlsafe_b64encode(f"pk:{pk}".encode()).decode().rstrip("=")


def _cursor_decode(cursor: str) -> int:
    try:
        raw = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4)).decode()
        tag, _, num = raw.partition(":")
        pk = int(num)
        if tag != "pk" or not 0 < pk < MAX_SEQ:
            raise ValueError
        return pk
    except (ValueError, UnicodeDecodeError, binascii.Error):
        raise ApiProblem(422, "the 'next' cursor is not one this server gave out; start again without it") from None


def _ts(d: datetime | None) -> float | None:
    if d is None:
        return None
    return (d if d.tzinfo else d.replace(tzinfo=UTC)).timestamp()


@router.post("", status_code=202, response_model=MissionOut, dependencies=[Auth],
             summary="Submit a mission (it queues behind the running one)")
def submit(body: MissionCreate, request: Request, response: Response, store: StoreDep, runner: RunnerDep,
           settings: SettingsDep) -> MissionOut:
    goal = body.goal.model_dump(exclude_none=True)
    if body.goal.kind == "image":
        if store.artifact(body.goal.image_id or "", kind="goal_image") is None:
            raise ApiProblem(422, f"no goal image {body.goal.image_id}; upload it first with POST {API}/goal-images")
        goal.pop("category", None)
        goal.pop("text", None)
    for key in ("category", "text"):
        if key in goal:
            goal[key] = goal[key].strip()
    if body.scene is None:
        scene = {"seed": 0}
    elif body.scene.seed is not None:
        scene = {"seed": body.scene.seed}
    else:
        try:
            scene = resolve_scene_id(body.scene.scene_id or "", settings.data_dir)
        except KeyError:
            raise ApiProblem(422, f"unknown scene id {body.scene.scene_id!r}; see GET {API}/scenes") from None
    robot = body.robot or settings.robot
    try:
        parse_body(robot)
    except EmbodimentError as exc:
        raise ApiProblem(422, str(exc)) from None
    if settings.vlm != "sim" and body.vlm_preset:
        raise ApiProblem(422, f"this server runs the {settings.vlm} VLM; vlm_preset applies to the simulated VLM only")
    vlm = settings.vlm if settings.vlm != "sim" else f"sim:{body.vlm_preset or settings.vlm_preset}"
    rec = store.create_mission(
        goal=goal, scene=scene, robot=robot, planner=body.planner or settings.planner, vlm=vlm,
        max_steps=body.max_steps or settings.max_steps, labels=body.labels, source=request.app.state.source,
    )
    runner.submit(rec)
    response.headers["Location"] = f"{API}/missions/{rec.id}"
    return mission_out(rec, runner)


@router.get("", response_model=MissionPage, summary="List missions, newest first (keyset pagination)")
def list_missions(
    store: StoreDep, runner: RunnerDep,
    status: Annotated[list[MissionStatus] | None, Query(description="repeat or comma-free: ?status=failed&status=canceled")] = None,
    goal_kind: Annotated[str | None, Query(pattern="^(category|text|image)$")] = None,
    since: Annotated[datetime | None, Query(description="created at or after (ISO 8601; UTC if no zone)")] = None,
    until: Annotated[datetime | None, Query(description="created before (ISO 8601)")] = None,
    label: Annotated[str | None, Query(max_length=40)] = None,
    limit: Annotated[int, Query(ge=1, le=200)] = 50,
    next: Annotated[str | None, Query(max_length=200, description="the cursor from the previous page")] = None,
) -> MissionPage:
    try:
        q = MissionQuery(statuses=status or (), goal_kind=goal_kind, since=_ts(since), until=_ts(until),
                         before_pk=_cursor_decode(next) if next else None, limit=limit, label=label)
    except (OverflowError, OSError, ValueError):
        raise ApiProblem(422, "since/until must be dates between year 1970 and 9999") from None
    rows, more = store.list_missions(q)
    return MissionPage(items=[mission_out(r, runner) for r in rows], next=_cursor_encode(more) if more else None)


@router.get("/{mission_id}", response_model=MissionOut, summary="One mission: status, goal, timings, result")
def get_mission(mission_id: MissionId, store: StoreDep, runner: RunnerDep) -> MissionOut:
    rec = store.get_mission(mission_id)
    if rec is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    return mission_out(rec, runner)


@router.post("/{mission_id}/cancel", status_code=202, response_model=MissionOut, dependencies=[Auth],
             summary="Cancel (queued: at once; running: at the next step)")
def cancel(mission_id: MissionId, runner: RunnerDep) -> MissionOut:
    return mission_out(runner.cancel(mission_id), runner)


@router.post("/{mission_id}/pause", status_code=202, response_model=MissionOut, dependencies=[Auth],
             summary="Pause a running mission (the robot holds still)")
def pause(mission_id: MissionId, runner: RunnerDep) -> MissionOut:
    return mission_out(runner.pause(mission_id), runner)


@router.post("/{mission_id}/resume", status_code=202, response_model=MissionOut, dependencies=[Auth],
             summary="Resume a paused mission")
def resume(mission_id: MissionId, runner: RunnerDep) -> MissionOut:
    return mission_out(runner.resume(mission_id), runner)


@router.get("/{mission_id}/events", response_model=EventPage, summary="Recorded events, in order")
def events(
    mission_id: MissionId, store: StoreDep,
    after_seq: Annotated[int, Query(ge=0, le=MAX_SEQ)] = 0,
    type: Annotated[list[str] | None, Query(description=f"event types: {', '.join(EVENT_TYPES)}")] = None,
    limit: Annotated[int, Query(ge=1, le=5000)] = 1000,
) -> EventPage:
    if store.get_mission(mission_id) is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    types = [t for t in (type or []) if t]
    unknown = sorted(set(types) - set(EVENT_TYPES))
    if unknown:
        raise ApiProblem(422, f"unknown event type(s) {', '.join(unknown)}; known: {', '.join(EVENT_TYPES)}")
    evs = store.events(mission_id, after_seq=after_seq, types=types, limit=limit)
    return EventPage(items=[EventOut(seq=e.seq, t=e.t, type=e.type, data=e.data) for e in evs],
                     next_after_seq=evs[-1].seq if len(evs) == limit else None)


@router.get("/{mission_id}/frames/{seq}.jpg", response_class=Response, summary="The camera frame stored with event seq",
            responses={200: {"content": {"image/jpeg": {}}}})
def frame(mission_id: MissionId, seq: Annotated[int, Path(ge=0, le=MAX_SEQ)], store: StoreDep) -> Response:
    if store.get_mission(mission_id) is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    ev = store.event_at(mission_id, seq)
    ref = ev.data.get("frame_ref") if ev is not None else None
    art = store.artifact(ref, mission_id=mission_id) if isinstance(ref, str) else None
    data = store.read_blob(ref) if art is not None and art.media_type == "image/jpeg" else None
    if data is None:
        raise ApiProblem(404, f"event {seq} of mission {mission_id} has no stored camera frame")
    return Response(data, media_type="image/jpeg", headers={"Cache-Control": "public, max-age=86400, immutable"})


@router.get("/{mission_id}/artifacts/{sha256}", response_class=Response,
            summary="A blob an event references (map PNG, frame, crop) by its SHA-256",
            responses={200: {"content": {"image/png": {}, "image/jpeg": {}}}})
def artifact(mission_id: MissionId, sha256: Annotated[str, Path(pattern="^[0-9a-f]{64}$")], store: StoreDep) -> Response:
    rec = store.get_mission(mission_id)
    if rec is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    art = store.artifact(sha256, mission_id=mission_id)
    if art is None and rec.goal.get("image_id") == sha256:
        art = store.artifact(sha256, kind="goal_image")
    data = store.read_blob(sha256) if art is not None else None
    if art is None or data is None:
        raise ApiProblem(404, f"mission {mission_id} has no artifact {sha256[:12]}...")
    return Response(data, media_type=art.media_type, headers={"Cache-Control": "public, max-age=86400, immutable"})


@router.get("/{mission_id}/export.jsonl", response_class=StreamingResponse,
            summary="The mission and all its events as JSON Lines",
            responses={200: {"content": {"application/x-ndjson": {}}}})
def export(mission_id: MissionId, store: StoreDep) -> StreamingResponse:
    rec = store.get_mission(mission_id)
    if rec is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    return StreamingResponse(
        export_lines(store, mission_id), media_type="application/x-ndjson",
        headers={"Content-Disposition": f'attachment; filename="{mission_id}.jsonl"'},
    )
