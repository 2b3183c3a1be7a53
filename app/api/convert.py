"""Store records -> API bodies."""

from __future__ import annotations

from app.api.schemas import GoalOut, MissionLinks, MissionOut, MissionResult, iso
from missions.runner import MissionRunner
from missions.store import MissionRecord

API = "/api/v1"


def mission_out(rec: MissionRecord, runner: MissionRunner | None = None) -> MissionOut:
    base = f"{API}/missions/{rec.id}"
    duration = None
    if rec.started_at is not None:
        duration = (rec.ended_at or __import__("time").time()) - rec.started_at
    result = None
    if rec.result:
        result = MissionResult.model_validate({k: v for k, v in rec.result.items() if k in MissionResult.model_fields})
    return MissionOut(
        id=rec.id, status=rec.status, message=rec.message,  # type: ignore[arg-type]
        goal=GoalOut(kind=rec.goal.get("kind", "?"), category=rec.goal.get("category"), text=rec.goal.get("text"),
                     image_id=rec.goal.get("image_id")),
        scene=rec.scene, robot=rec.robot, planner=rec.planner, vlm=rec.vlm, max_steps=rec.max_steps,
        labels=rec.labels, source=rec.source, created_at=iso(rec.created_at) or "", started_at=iso(rec.started_at),
        ended_at=iso(rec.ended_at), duration_s=duration,
        queue_position=runner.queue_position(rec.id) if runner is not None and rec.status == "queued" else None,
        last_seq=rec.last_seq, result=result,
        links=MissionLinks(self=base, events=f"{base}/events", stream=f"{base}/events/stream",
                           export=f"{base}/export.jsonl", review=f"/missions/{rec.id}"),
    )
