"""SQLAlchemy tables: missions, events, artifacts.

Times are UTC epoch seconds (floats): SQLite has no time zone type and the
API renders them as ISO 8601. Schema changes go through Alembic
(``missions/migrations``); this module and the newest migration must agree
(``tests/test_store_basics.py`` checks it).
"""

from __future__ import annotations

from typing import Any

from sqlalchemy import JSON, Float, ForeignKey, Index, Integer, String, Text
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

TERMINAL_STATUSES = ("succeeded", "failed", "canceled", "interrupted")
ACTIVE_STATUSES = ("queued", "running", "paused", "canceling")
STATUSES = ACTIVE_STATUSES + TERMINAL_STATUSES


class Base(DeclarativeBase):
    pass


class MissionRow(Base):
    __tablename__ = "missions"

    # Integer key: keyset pagination walks it (newest first); the public id is a string.
    pk: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    id: Mapped[str] = mapped_column(String(40), unique=True, index=True)
    status: Mapped[str] = mapped_column(String(16), index=True)
    message: Mapped[str] = mapped_column(Text, default="")
    goal_kind: Mapped[str] = mapped_column(String(16), index=True)
    goal: Mapped[dict[str, Any]] = mapped_column(JSON)
    scene: Mapped[dict[str, Any]] = mapped_column(JSON)
    robot: Mapped[str] = mapped_column(String(64))
    planner: Mapped[str] = mapped_column(String(16))
    vlm: Mapped[str] = mapped_column(String(64))
    max_steps: Mapped[int] = mapped_column(Integer)
    labels: Mapped[list[str]] = mapped_column(JSON, default=list)
    source: Mapped[str] = mapped_column(String(16), default="sim")
    created_at: Mapped[float] = mapped_column(Float, index=True)
    started_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    ended_at: Mapped[float | None] = mapped_column(Float, nullable=True)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    last_seq: Mapped[int] = mapped_column(Integer, default=0)


class EventRow(Base):
    __tablename__ = "events"
    __table_args__ = (Index("ix_events_mission_seq", "mission_id", "seq", unique=True),)

    pk: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    mission_id: Mapped[str] = mapped_column(String(40), ForeignKey("missions.id", ondelete="CASCADE"))
    seq: Mapped[int] = mapped_column(Integer)
    t: Mapped[float] = mapped_column(Float)  # seconds since the mission started
    wall_time: Mapped[float] = mapped_column(Float)  # UTC epoch when stored
    type: Mapped[str] = mapped_column(String(32), index=True)
    payload: Mapped[dict[str, Any]] = mapped_column(JSON)


class ArtifactRow(Base):
    """A blob on disk (``DIR/blobs/<sha[:2]>/<sha>``) and what it is for."""

    __tablename__ = "artifacts"
    __table_args__ = (Index("ix_artifacts_mission_sha", "mission_id", "sha256"),)

    pk: Mapped[int] = mapped_column(Integer, primary_key=True, autoincrement=True)
    sha256: Mapped[str] = mapped_column(String(64), index=True)
    media_type: Mapped[str] = mapped_column(String(64))
    kind: Mapped[str] = mapped_column(String(32))  # goal_image | frame | crop | map | blob
    size: Mapped[int] = mapped_column(Integer)
    width: Mapped[int | None] = mapped_column(Integer, nullable=True)
    height: Mapped[int | None] = mapped_column(Integer, nullable=True)
    mission_id: Mapped[str | None] = mapped_column(String(40), nullable=True)
    created_at: Mapped[float] = mapped_column(Float)
    meta: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)  # revision 0002
