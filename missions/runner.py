"""Runs missions one at a time per robot, in order, off the request path.

One worker thread per robot takes mission ids from a FIFO queue, builds the
mission (the embedded simulator's ``SimMission`` or the scripted source),
wires its :class:`EventBus` to the store and to any observers (the live 3-D
scene), and settles the final status. The API only ever calls the
non-blocking verbs here (submit, cancel, pause, resume, stop_robot).
"""

from __future__ import annotations

import io
import queue
import sys
import threading
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from missions.control import Control, is_canceled, is_stopped, make_control
from missions.scripted import ScriptedConfig, ScriptedMission
from missions.store import MissionRecord, Store
from navcore.events import Event, EventBus, MissionResultData, MissionStatusData


class MissionNotFound(LookupError):
    pass


class MissionConflict(RuntimeError):
    """The request does not fit the mission's current status (the message says why)."""


class MissionObserver(Protocol):
    """Something that watches missions as they run (the live 3-D scene)."""

    def mission_started(self, record: MissionRecord, scene: Any | None) -> None: ...

    def on_event(self, mission_id: str, event: Event, blobs: Mapping[str, bytes]) -> None: ...

    def mission_ended(self, record: MissionRecord) -> None: ...


@dataclass
class RunnerConfig:
    source: str = "sim"  # "sim" | "scripted"
    realtime: bool = True
    scripted_step_s: float = 0.05
    vlm: str = "sim"
    vlm_preset: str = "default"
    vlm_model: str | None = None
    vlm_url: str | None = None
    vlm_api_key: str | None = None
    robot_name: str = "robot-1"


def navigator_available() -> bool:
    try:
        import navcore.simrun  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class _Current:
    mission_id: str
    control: Any
    last_step: dict[str, Any] | None = None
    started: float = 0.0


class MissionRunner:
    def __init__(self, store: Store, config: RunnerConfig | None = None,
                 observers: list[MissionObserver] | None = None) -> None:
        self.store = store
        self.config = config or RunnerConfig()
        self.observers = list(observers or [])
        self._queue: queue.Queue[str | None] = queue.Queue()
        self._lock = threading.RLock()
        self._current: _Current | None = None
        self._thread: threading.Thread | None = None
        self._stopping = threading.Event()
        self.last_error: str | None = None

    # ------------------------------------------------------------ lifecycle
    def start(self) -> None:
        for rec in self.store.queued_missions():  # waiting when the server last stopped
            self._queue.put(rec.id)
        self._thread = threading.Thread(target=self._work, name=f"mission-runner-{self.config.robot_name}", daemon=True)
        self._thread.start()

    def shutdown(self, timeout: float = 10.0) -> None:
        """Stop the running mission (it ends ``interrupted``), leave queued ones queued for the next start."""
        self._stopping.set()
        with self._lock:
            if self._current is not None:
                self._current.control.cancel()
        self._queue.put(None)
        if self._thread is not None:
            self._thread.join(timeout)

    # ------------------------------------------------------------ verbs
    def submit(self, record: MissionRecord) -> None:
        self._queue.put(record.id)

    def queue_position(self, mission_id: str) -> int | None:
        """1 = next to run; None when not waiting."""
        with self._queue.mutex:
            ids = [m for m in self._queue.queue if m]
        waiting = [m for m in ids if (r := self.store.get_mission(m)) is not None and r.status == "queued"]
        return waiting.index(mission_id) + 1 if mission_id in waiting else None

    def _get(self, mission_id: str) -> MissionRecord:
        rec = self.store.get_mission(mission_id)
        if rec is None:
            raise MissionNotFound(f"no mission with id {mission_id!r}")
        return rec

    def _control_for(self, mission_id: str) -> Any | None:
        with self._lock:
            if self._current is not None and self._current.mission_id == mission_id:
                return self._current.control
        return None

    def cancel(self, mission_id: str) -> MissionRecord:
        with self._lock:
            rec = self._get(mission_id)
            if rec.terminal:
                raise MissionConflict(f"mission {mission_id} already ended ({rec.status}); there is nothing to cancel")
            if rec.status == "queued":
                self.store.set_status(mission_id, "canceled", only_from=["queued"], ended_at=time.time(),
                                      message="canceled before it started")
            elif rec.status in ("running", "paused"):
                self.store.set_status(mission_id, "canceling", only_from=["running", "paused"],
                                      message="cancel requested by the operator")
                control = self._control_for(mission_id)
                if control is not None:
                    control.cancel()
            return self._get(mission_id)

    def pause(self, mission_id: str) -> MissionRecord:
        with self._lock:
            rec = self._get(mission_id)
            if rec.terminal:
                raise MissionConflict(f"mission {mission_id} already ended ({rec.status}); it cannot be paused")
            if rec.status in ("queued", "canceling"):
                raise MissionConflict(f"mission {mission_id} is {rec.status}; only a running mission can be paused")
            if rec.status == "running":
                control = self._control_for(mission_id)
                if control is not None:
                    control.pause()
                self.store.set_status(mission_id, "paused", only_from=["running"], message="paused by the operator")
                self._publish_status(mission_id, "paused", "paused by the operator")
            return self._get(mission_id)

    def resume(self, mission_id: str) -> MissionRecord:
        with self._lock:
            rec = self._get(mission_id)
            if rec.terminal:
                raise MissionConflict(f"mission {mission_id} already ended ({rec.status}); it cannot be resumed")
            if rec.status in ("queued", "canceling"):
                raise MissionConflict(f"mission {mission_id} is {rec.status}; only a paused mission can be resumed")
            if rec.status == "paused":
                self.store.set_status(mission_id, "running", only_from=["paused"], message="")
                self._publish_status(mission_id, "running", "resumed by the operator")
                control = self._control_for(mission_id)
                if control is not None:
                    control.resume()
            return self._get(mission_id)

    def stop_robot(self) -> str | None:
        """Immediate stop of the running mission's robot; returns that mission's id."""
        with self._lock:
            if self._current is None:
                return None
            self._current.control.stop_now()
            mid = self._current.mission_id
        self.store.set_status(mid, "canceling", only_from=["running", "paused"], message="emergency stop by the operator")
        return mid

    def robot_state(self) -> dict[str, Any]:
        with self._lock:
            cur = self._current
            state: dict[str, Any] = {"robot": self.config.robot_name, "mission_id": None, "status": "idle",
                                     "pose": None, "step": None, "path_length": None}
            if cur is None:
                return state
            rec = self.store.get_mission(cur.mission_id)
            state.update(mission_id=cur.mission_id, status=rec.status if rec else "unknown")
            if cur.last_step:
                s = cur.last_step
                state.update(pose={"x": s["x"], "y": s["y"], "yaw": s["yaw"]}, step=s["step"],
                             path_length=s.get("path_length"), command=s.get("command"))
            return state

    @property
    def current_mission_id(self) -> str | None:
        with self._lock:
            return self._current.mission_id if self._current else None

    # ------------------------------------------------------------ worker
    def _publish_status(self, mission_id: str, status: str, message: str) -> None:
        with self._lock:
            bus = getattr(self, "_bus", None)
            if bus is not None and self._current is not None and self._current.mission_id == mission_id:
                bus.publish(MissionStatusData(status=status, message=message))

    def _work(self) -> None:
        while not self._stopping.is_set():
            mission_id = self._queue.get()
            if mission_id is None:
                break
            rec = self.store.get_mission(mission_id)
            if rec is None or rec.status != "queued":
                continue  # canceled while waiting
            try:
                self._run_one(rec)
            except Exception:  # the worker must survive any mission's bug
                self.last_error = traceback.format_exc()
                print(f"mission runner: {mission_id} crashed:\n{self.last_error}", file=sys.stderr)
                self.store.set_status(mission_id, "failed", only_from=["running", "paused", "canceling"],
                                      ended_at=time.time(), message="internal error in the mission runner")

    def _build(self, rec: MissionRecord) -> Any:
        goal = rec.goal
        if rec.source == "scripted":
            label = goal.get("category") or goal.get("text") or "chair"
            return ScriptedMission(label, ScriptedConfig(step_s=self.config.scripted_step_s), max_steps=rec.max_steps)
        return self._build_sim(rec)

    def _build_sim(self, rec: MissionRecord) -> Any:
        from missions.simsource import build_sim_mission

        return build_sim_mission(rec, self.store, self.config)

    def _run_one(self, rec: MissionRecord) -> None:
        mid = rec.id
        if not self.store.set_status(mid, "running", only_from=["queued"], started_at=time.time(), message=""):
            return
        bus = EventBus(start_seq=rec.last_seq)
        control: Any = Control() if rec.source == "scripted" else make_control()
        try:
            mission = self._build(rec)
        except Exception as exc:  # a bad spec found late (unknown scene, model missing): fail, say why
            bus.subscribe(self._store_writer(mid, rec.last_seq))
            msg = f"could not start the mission: {exc}"
            bus.publish(MissionStatusData(status="failed", message=msg))
            self.store.set_status(mid, "failed", ended_at=time.time(), message=msg,
                                  result=MissionResultData(success=False, failure_cause="start_failed").model_dump())
            return
        cur = _Current(mid, control, started=time.time())

        last_status: list[str] = [""]

        def track(ev: Event, _blobs: Mapping[str, bytes]) -> None:
            if ev.type == "step":
                cur.last_step = ev.data
            elif ev.type == "mission.status":
                last_status[0] = ev.data.get("status", "")

        bus.subscribe(self._store_writer(mid, rec.last_seq))
        bus.subscribe(track)
        scene = getattr(mission, "scene", None)
        rec = self.store.get_mission(mid) or rec
        for obs in self.observers:
            try:
                obs.mission_started(rec, scene)
            except Exception as exc:  # a broken viewer must not stop the robot
                print(f"observer {obs!r} failed at start: {exc!r}", file=sys.stderr)
            bus.subscribe(lambda ev, blobs, _o=obs: _o.on_event(mid, ev, blobs))
        with self._lock:
            self._current = cur
            self._bus = bus
        bus.publish(MissionStatusData(status="running", message=f"started on {rec.robot} with {rec.vlm}"))
        result: MissionResultData | None = None
        error: str | None = None
        try:
            result = mission.run(bus, control=control, realtime=self.config.realtime)
        except Exception as exc:
            error = f"{type(exc).__name__}: {exc}"
            self.last_error = traceback.format_exc()
            print(f"mission {mid} raised:\n{self.last_error}", file=sys.stderr)
        with self._lock:
            if self._stopping.is_set() and is_canceled(control):
                status, message = "interrupted", "the server shut down while this mission ran; its events up to then are kept"
            elif is_stopped(control):
                status, message = "canceled", "emergency stop by the operator"
            elif is_canceled(control):
                status, message = "canceled", "canceled by the operator"
            elif error is not None:
                status, message = "failed", f"the mission stopped on an error: {error}"
            elif result is not None and result.success:
                status, message = "succeeded", "reached the goal"
            else:
                cause = result.failure_cause if result is not None else "unknown"
                status, message = "failed", f"failed: {cause or 'unknown cause'}"
            if last_status[0] != status:  # the navigator may have said it already
                bus.publish(MissionStatusData(status=status, message=message))
            self.store.set_status(mid, status, ended_at=time.time(), message=message,
                                  result=result.model_dump() if result is not None else None)
            self._current = None
            self._bus = None
        final = self.store.get_mission(mid)
        for obs in self.observers:
            try:
                if final is not None:
                    obs.mission_ended(final)
            except Exception as exc:
                print(f"observer {obs!r} failed at end: {exc!r}", file=sys.stderr)

    def _store_writer(self, mission_id: str, start_seq: int = 0):
        return OrderedStoreWriter(self.store, mission_id, start_seq)


class OrderedStoreWriter:
    """Commits a mission's events in sequence order, each as it happens.

    The bus numbers events under its lock but calls subscribers outside it, so
    two publishing threads (the control loop and a VLM worker) can deliver
    seq 11 before seq 10. An SSE reader that saw 11 committed first would skip
    10 for good; holding 11 back until 10 is in keeps the log gap-free.
    """

    __name__ = "store_writer"

    def __init__(self, store: Store, mission_id: str, start_seq: int = 0) -> None:
        self.store, self.mission_id = store, mission_id
        self._next = start_seq + 1
        self._pending: dict[int, tuple[Event, Mapping[str, bytes]]] = {}
        self._lock = threading.Lock()

    def __call__(self, ev: Event, blobs: Mapping[str, bytes]) -> None:
        with self._lock:
            self._pending[ev.seq] = (ev, blobs)
            batch: list[Event] = []
            merged: dict[str, bytes] = {}
            while self._next in self._pending:
                e, b = self._pending.pop(self._next)
                batch.append(e)
                merged.update(b)
                self._next += 1
            if batch:
                self.store.append_events(self.mission_id, batch, merged)


def decode_goal_image(data: bytes):
    """PNG/JPEG bytes -> RGB uint8 array (H, W, 3)."""
    import numpy as np
    from PIL import Image

    with Image.open(io.BytesIO(data)) as im:
        return np.asarray(im.convert("RGB"))
