"""The system of record: SQLite (WAL) plus blobs as files named by SHA-256.

This is the only module that talks to the database. Every event is committed
when it is appended, so a server killed mid-mission loses at most the event
being written; :meth:`Store.recover_after_crash` marks such missions
``interrupted`` at the next start with their events intact.

Layout of ``DIR``: ``fsunav.db`` (+ ``-wal``/``-shm``) and
``blobs/<sha[:2]>/<sha>`` (PNG/JPEG bytes; the artifacts table holds the media
type).
"""

from __future__ import annotations

import os
import tempfile
import threading
import time
import uuid
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from alembic import command
from alembic.config import Config
from sqlalchemy import create_engine, event, exists, func, select, update
from sqlalchemy.engine import Engine
from sqlalchemy.orm import Session, sessionmaker

from missions.models import ACTIVE_STATUSES, TERMINAL_STATUSES, ArtifactRow, EventRow, MissionRow
from navcore.events import Event, sha256_hex


@dataclass
class MissionRecord:
    id: str
    status: str
    goal: dict[str, Any]
    scene: dict[str, Any]
    robot: str
    planner: str
    vlm: str
    max_steps: int
    labels: list[str]
    source: str
    created_at: float
    started_at: float | None = None
    ended_at: float | None = None
    result: dict[str, Any] | None = None
    message: str = ""
    last_seq: int = 0
    pk: int = 0

    @property
    def terminal(self) -> bool:
        return self.status in TERMINAL_STATUSES


@dataclass
class ArtifactRecord:
    sha256: str
    media_type: str
    kind: str
    size: int
    width: int | None
    height: int | None
    mission_id: str | None
    meta: dict[str, Any] | None = None


@dataclass
class MissionQuery:
    statuses: Sequence[str] = ()
    goal_kind: str | None = None
    since: float | None = None
    until: float | None = None
    before_pk: int | None = None  # keyset cursor: missions older than this key
    limit: int = 50
    label: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def media_type_of(data: bytes) -> str:
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "image/png"
    if data.startswith(b"\xff\xd8"):
        return "image/jpeg"
    return "application/octet-stream"


# Which artifact kind a *_ref field of an event payload names.
_REF_KINDS = {"map_ref": "map", "frame_ref": "frame", "crop_ref": "crop"}


def _record(row: MissionRow) -> MissionRecord:
    return MissionRecord(
        id=row.id, status=row.status, goal=row.goal, scene=row.scene, robot=row.robot,
        planner=row.planner, vlm=row.vlm, max_steps=row.max_steps, labels=list(row.labels or []),
        source=row.source, created_at=row.created_at, started_at=row.started_at,
        ended_at=row.ended_at, result=row.result, message=row.message or "", last_seq=row.last_seq,
        pk=row.pk,
    )


def _artifact(row: ArtifactRow) -> ArtifactRecord:
    return ArtifactRecord(row.sha256, row.media_type, row.kind, row.size, row.width, row.height, row.mission_id, row.meta)


def _event(row: EventRow) -> Event:
    return Event(type=row.type, seq=row.seq, t=row.t, data=row.payload)


def migrations_config(engine: Engine) -> Config:
    """Alembic configuration for our migrations, with no ini file (works from an installed package)."""
    cfg = Config()
    cfg.set_main_option("script_location", str(resources.files("missions") / "migrations"))
    cfg.set_main_option("sqlalchemy.url", str(engine.url))
    return cfg


def migrate(engine: Engine) -> None:
    """Bring the schema to the newest Alembic revision (idempotent)."""
    cfg = migrations_config(engine)
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "head")


class Store:
    """Missions, their events and their blobs under one data directory."""

    def __init__(self, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        self.blob_dir = self.data_dir / "blobs"
        self.blob_dir.mkdir(parents=True, exist_ok=True)
        self.db_path = self.data_dir / "fsunav.db"
        self.engine = create_engine(
            f"sqlite:///{self.db_path}", connect_args={"check_same_thread": False, "timeout": 10}
        )
        event.listen(self.engine, "connect", self._on_connect)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        # SQLite has one writer at a time; serialising writers here avoids
        # "database is locked" retries while WAL keeps readers concurrent.
        self._write_lock = threading.Lock()
        migrate(self.engine)

    @staticmethod
    def _on_connect(dbapi_conn: Any, _record: Any) -> None:
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        # NORMAL in WAL mode survives a process kill (only an OS crash can lose
        # the last transactions), at a fraction of FULL's fsync cost.
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA busy_timeout=10000")
        cur.close()

    def close(self) -> None:
        self.engine.dispose()

    def _session(self) -> Session:
        return self._sessions()

    # ------------------------------------------------------------ missions
    def create_mission(
        self, *, goal: dict[str, Any], scene: dict[str, Any], robot: str, planner: str, vlm: str,
        max_steps: int, labels: Iterable[str] = (), source: str = "sim",
    ) -> MissionRecord:
        row = MissionRow(
            id="m-" + uuid.uuid4().hex[:16], status="queued", message="", goal_kind=goal["kind"],
            goal=goal, scene=scene, robot=robot, planner=planner, vlm=vlm, max_steps=max_steps,
            labels=list(labels), source=source, created_at=time.time(), last_seq=0,
        )
        with self._write_lock, self._session() as s, s.begin():
            s.add(row)
        return _record(row)

    def get_mission(self, mission_id: str) -> MissionRecord | None:
        with self._session() as s:
            row = s.scalar(select(MissionRow).where(MissionRow.id == mission_id))
            return _record(row) if row else None

    def list_missions(self, q: MissionQuery) -> tuple[list[MissionRecord], int | None]:
        """Newest first. Returns the page and the key to pass as ``before_pk`` for the next one."""
        stmt = select(MissionRow)
        if q.statuses:
            stmt = stmt.where(MissionRow.status.in_(list(q.statuses)))
        if q.goal_kind:
            stmt = stmt.where(MissionRow.goal_kind == q.goal_kind)
        if q.since is not None:
            stmt = stmt.where(MissionRow.created_at >= q.since)
        if q.until is not None:
            stmt = stmt.where(MissionRow.created_at < q.until)
        if q.before_pk is not None:
            stmt = stmt.where(MissionRow.pk < q.before_pk)
        if q.label:  # in SQL, so pages stay full: labels is a JSON array
            each = func.json_each(MissionRow.labels).table_valued("value")
            stmt = stmt.where(exists(select(1).select_from(each).where(each.c.value == q.label)))
        stmt = stmt.order_by(MissionRow.pk.desc()).limit(q.limit + 1)
        with self._session() as s:
            rows = list(s.scalars(stmt))
        more = len(rows) > q.limit
        rows = rows[: q.limit]
        return [_record(r) for r in rows], (rows[-1].pk if more and rows else None)

    def queued_missions(self) -> list[MissionRecord]:
        """Missions still waiting, oldest first (re-queued after a restart)."""
        with self._session() as s:
            rows = s.scalars(select(MissionRow).where(MissionRow.status == "queued").order_by(MissionRow.pk))
            return [_record(r) for r in rows]

    def set_status(
        self, mission_id: str, status: str, *, message: str | None = None,
        only_from: Sequence[str] | None = None, started_at: float | None = None,
        ended_at: float | None = None, result: dict[str, Any] | None = None,
    ) -> bool:
        """Change a mission's status; with ``only_from``, only when it is currently one of those.

        Returns whether a row changed (the compare-and-set settles races
        between the API thread and the runner).
        """
        values: dict[str, Any] = {"status": status}
        if message is not None:
            values["message"] = message
        if started_at is not None:
            values["started_at"] = started_at
        if ended_at is not None:
            values["ended_at"] = ended_at
        if result is not None:
            values["result"] = result
        stmt = update(MissionRow).where(MissionRow.id == mission_id).values(**values)
        if only_from is not None:
            stmt = stmt.where(MissionRow.status.in_(list(only_from)))
        with self._write_lock, self._session() as s, s.begin():
            return s.execute(stmt).rowcount > 0

    def recover_after_crash(self) -> list[str]:
        """Mark missions that were running when the server died as ``interrupted``."""
        now = time.time()
        live = [st for st in ACTIVE_STATUSES if st != "queued"]
        with self._write_lock, self._session() as s, s.begin():
            ids = list(s.scalars(select(MissionRow.id).where(MissionRow.status.in_(live))))
            if ids:
                s.execute(
                    update(MissionRow).where(MissionRow.id.in_(ids)).values(
                        status="interrupted", ended_at=now,
                        message="the server stopped while this mission ran; its events up to then are kept",
                    )
                )
        return ids

    def status_counts(self) -> dict[str, int]:
        with self._session() as s:
            rows = s.execute(select(MissionRow.status, func.count()).group_by(MissionRow.status))
            return {st: n for st, n in rows}

    # ------------------------------------------------------------ events
    def append_events(self, mission_id: str, events: Sequence[Event], blobs: Mapping[str, bytes] | None = None) -> None:
        """Commit events (and the blobs they reference) in one transaction."""
        if not events:
            return
        blobs = blobs or {}
        now = time.time()
        kinds: dict[str, str] = {}
        for ev in events:
            for key, kind in _REF_KINDS.items():
                ref = ev.data.get(key)
                if isinstance(ref, str):
                    kinds[ref] = kind
        for sha in blobs:
            self._write_blob_file(sha, blobs[sha])
        with self._write_lock, self._session() as s, s.begin():
            for sha, data in blobs.items():
                exists = s.scalar(
                    select(ArtifactRow.pk).where(ArtifactRow.mission_id == mission_id, ArtifactRow.sha256 == sha)
                )
                if exists is None:
                    s.add(ArtifactRow(
                        sha256=sha, media_type=media_type_of(data), kind=kinds.get(sha, "blob"),
                        size=len(data), mission_id=mission_id, created_at=now,
                    ))
            for ev in events:
                s.add(EventRow(mission_id=mission_id, seq=ev.seq, t=ev.t, wall_time=now, type=ev.type, payload=ev.data))
            s.execute(
                update(MissionRow).where(MissionRow.id == mission_id).values(last_seq=max(ev.seq for ev in events))
            )

    def events(
        self, mission_id: str, *, after_seq: int = 0, types: Sequence[str] = (), limit: int = 1000,
        upto_seq: int | None = None,
    ) -> list[Event]:
        stmt = select(EventRow).where(EventRow.mission_id == mission_id, EventRow.seq > after_seq)
        if types:
            stmt = stmt.where(EventRow.type.in_(list(types)))
        if upto_seq is not None:
            stmt = stmt.where(EventRow.seq <= upto_seq)
        stmt = stmt.order_by(EventRow.seq).limit(limit)
        with self._session() as s:
            return [_event(r) for r in s.scalars(stmt)]

    def event_at(self, mission_id: str, seq: int) -> Event | None:
        with self._session() as s:
            row = s.scalar(select(EventRow).where(EventRow.mission_id == mission_id, EventRow.seq == seq))
            return _event(row) if row else None

    # ------------------------------------------------------------ blobs
    def blob_path(self, sha: str) -> Path:
        return self.blob_dir / sha[:2] / sha

    def _write_blob_file(self, sha: str, data: bytes) -> None:
        path = self.blob_path(sha)
        if path.exists():
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        # write-then-rename: a kill mid-write never leaves a truncated blob under its hash
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)

    def put_blob(
        self, data: bytes, *, kind: str, mission_id: str | None = None, width: int | None = None,
        height: int | None = None, media_type: str | None = None, meta: dict[str, Any] | None = None,
    ) -> ArtifactRecord:
        sha = sha256_hex(data)
        self._write_blob_file(sha, data)
        rec = ArtifactRecord(sha, media_type or media_type_of(data), kind, len(data), width, height, mission_id, meta)
        with self._write_lock, self._session() as s, s.begin():
            exists = s.scalar(
                select(ArtifactRow.pk).where(ArtifactRow.sha256 == sha, ArtifactRow.kind == kind,
                                             ArtifactRow.mission_id.is_(mission_id) if mission_id is None
                                             else ArtifactRow.mission_id == mission_id)
            )
            if exists is None:
                s.add(ArtifactRow(sha256=sha, media_type=rec.media_type, kind=kind, size=len(data), width=width,
                                  height=height, mission_id=mission_id, created_at=time.time(), meta=meta))
            elif meta is not None:
                s.execute(update(ArtifactRow).where(ArtifactRow.pk == exists).values(meta=meta))
        return rec

    def artifact(self, sha: str, *, mission_id: str | None = None, kind: str | None = None) -> ArtifactRecord | None:
        stmt = select(ArtifactRow).where(ArtifactRow.sha256 == sha)
        if mission_id is not None:
            stmt = stmt.where(ArtifactRow.mission_id == mission_id)
        if kind is not None:
            stmt = stmt.where(ArtifactRow.kind == kind)
        with self._session() as s:
            row = s.scalars(stmt.limit(1)).first()
            return _artifact(row) if row else None

    def read_blob(self, sha: str) -> bytes | None:
        try:
            return self.blob_path(sha).read_bytes()
        except (FileNotFoundError, ValueError):
            return None
