"""Server-Sent Events of a mission's event log.

Each message is ``id: <seq>`` and ``data: <event JSON>``; a client that
reconnects with ``Last-Event-ID`` (browsers do it for you) continues after
that sequence number. When the mission has ended and everything is sent the
stream says ``event: end`` and closes. The stream reads the store, so it
works the same for a live mission, a finished one and after a restart.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Header, Query, Request
from fastapi.responses import StreamingResponse

from app.api.deps import StoreDep
from app.api.errors import ApiProblem
from app.api.missions import MAX_SEQ, MissionId
from missions.models import TERMINAL_STATUSES
from missions.store import Store

router = APIRouter(prefix="/missions", tags=["missions"])

POLL_S = 0.1  # new events reach the browser within ~0.1 s of being committed
HEARTBEAT_S = 10.0  # a comment line keeps proxies from closing an idle stream
BATCH = 500


async def _events(request: Request, store: Store, mission_id: str, after: int) -> AsyncIterator[str]:
    last = after
    idle = 0.0
    yield "retry: 1000\n\n"
    while True:
        evs = await asyncio.to_thread(store.events, mission_id, after_seq=last, limit=BATCH)
        for ev in evs:
            payload = json.dumps({"seq": ev.seq, "t": ev.t, "type": ev.type, "data": ev.data}, separators=(",", ":"))
            yield f"id: {ev.seq}\ndata: {payload}\n\n"
            last = ev.seq
        if evs:
            idle = 0.0
            if len(evs) == BATCH:
                continue
        rec = await asyncio.to_thread(store.get_mission, mission_id)
        if rec is None or (rec.status in TERMINAL_STATUSES and rec.last_seq <= last):
            status = rec.status if rec else "gone"
            yield f"event: end\ndata: {json.dumps({'status': status, 'last_seq': last})}\n\n"
            return
        if await request.is_disconnected():
            return
        await asyncio.sleep(POLL_S)
        idle += POLL_S
        if idle >= HEARTBEAT_S:
            idle = 0.0
            yield ": keep-alive\n\n"


@router.get("/{mission_id}/events/stream", response_class=StreamingResponse,
            summary="Live events as Server-Sent Events (id = seq; resumes with Last-Event-ID)",
            responses={200: {"content": {"text/event-stream": {}}}})
async def stream(
    mission_id: MissionId, request: Request, store: StoreDep,
    after_seq: Annotated[int, Query(ge=0, le=MAX_SEQ)] = 0,
    last_event_id: Annotated[str | None, Header(max_length=20)] = None,
) -> StreamingResponse:
    if await asyncio.to_thread(store.get_mission, mission_id) is None:
        raise ApiProblem(404, f"no mission with id {mission_id!r}")
    after = after_seq
    if last_event_id:
        try:
            after = max(after, min(int(last_event_id), MAX_SEQ))
        except ValueError:
            raise ApiProblem(422, "Last-Event-ID must be the sequence number of an event") from None
    return StreamingResponse(
        _events(request, store, mission_id, max(0, after)), media_type="text/event-stream",
        headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"},
    )
