"""Replay: fold a mission's recorded events into the state the 3-D scene draws.

The live scene folds events one by one as they happen; a replay folds the
stored log up to a sequence number. Both use :class:`Snapshot`, so what an
operator sees in review is exactly what they would have seen live.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from missions.store import MissionRecord, Store
from navcore.events import Event

PAGE = 5000


@dataclass
class Snapshot:
    seq: int = 0
    t: float = 0.0
    trajectory: list[tuple[float, float]] = field(default_factory=list)
    pose: tuple[float, float, float] | None = None
    step: int = 0
    path_length: float = 0.0
    frame_ref: str | None = None  # latest stored camera frame
    map: dict[str, Any] | None = None  # latest map.update payload
    frontiers: dict[str, Any] | None = None
    waypoints: list[dict[str, Any]] = field(default_factory=list)
    scene_graph: dict[str, Any] | None = None
    target: dict[str, Any] | None = None
    detections: dict[str, Any] | None = None
    status: str = ""
    vlm_calls: int = 0
    vlm_failures: int = 0

    def fold(self, ev: Event) -> None:
        """Apply one event (in sequence order)."""
        self.seq, self.t = ev.seq, ev.t
        d = ev.data
        if ev.type == "step":
            self.pose = (float(d["x"]), float(d["y"]), float(d["yaw"]))
            self.trajectory.append((float(d["x"]), float(d["y"])))
            self.step = int(d.get("step", self.step))
            self.path_length = float(d.get("path_length", self.path_length))
            if d.get("frame_ref"):
                self.frame_ref = d["frame_ref"]
        elif ev.type == "map.update":
            self.map = d
        elif ev.type == "frontiers":
            self.frontiers = d
        elif ev.type == "waypoint":
            self.waypoints.append(d)
        elif ev.type == "scene_graph":
            self.scene_graph = d
        elif ev.type == "target":
            self.target = d
        elif ev.type == "detections":
            self.detections = d
            if d.get("frame_ref"):
                self.frame_ref = d["frame_ref"]
        elif ev.type == "mission.status":
            self.status = d.get("status", "")
        elif ev.type == "vlm.call":
            self.vlm_calls += 1
            if d.get("error"):
                self.vlm_failures += 1


def replay_snapshot(store: Store, rec: MissionRecord, upto_seq: int) -> Snapshot:
    snap = Snapshot()
    after = 0
    while True:
        evs = store.events(rec.id, after_seq=after, upto_seq=upto_seq, limit=PAGE)
        for ev in evs:
            snap.fold(ev)
        if len(evs) < PAGE:
            return snap
        after = evs[-1].seq


def mission_scene(rec: MissionRecord, data_dir: Any) -> Any | None:
    """The house a simulated mission ran in (for drawing it), or None."""
    if rec.source == "scripted":
        from missions.scripted import scripted_house

        return scripted_house()
    try:
        if rec.scene.get("scene_id"):
            from missions.scenes import load_registered_scene

            return load_registered_scene(rec.scene["scene_id"], data_dir)
        if rec.scene.get("seed") is not None:
            from navcore.sim.generate import generate_house

            return generate_house(int(rec.scene["seed"]))
    except Exception:  # the simulator may be absent; the replay then draws events only
        return None
    return None
