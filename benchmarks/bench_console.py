"""Console speed figures, printed as JSON.

- store_append_ms_*: committing one event (with and without a 20 KB JPEG blob) to SQLite in WAL mode
- sse_delivery_ms_*: from an event's commit to its arrival over SSE at a client of a real uvicorn
- api_*_ms_p50: GET /missions/{id} and GET /missions?limit=50 with 1000 stored missions (TestClient)
- live_event_ms_*: drawing one event into the viser scene (scripted mission: maps, frames, graph)

Run: .venv/bin/python benchmarks/bench_console.py
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from conftest import free_port, running_server, scripted_settings  # noqa: E402

from missions.scripted import ScriptedMission, _frame, _jpeg  # noqa: E402
from missions.store import Store  # noqa: E402
from navcore.events import Event, EventBus, sha256_hex  # noqa: E402


def pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q))


def bench_store(tmp: Path) -> dict:
    store = Store(tmp / "store")
    m = store.create_mission(goal={"kind": "category", "category": "chair"}, scene={"seed": 0}, robot="habitat",
                             planner="fmm", vlm="sim:default", max_steps=500)
    plain, blob = [], []
    for i in range(1, 401):
        ev = Event(type="step", seq=i, t=i * 0.1, data={"step": i, "x": 1.0, "y": 2.0, "yaw": 0.0, "command": "move_forward"})
        t0 = time.perf_counter()
        if i % 2:
            store.append_events(m.id, [ev])
            plain.append((time.perf_counter() - t0) * 1e3)
        else:
            jpg = _jpeg(_frame(320, 240, i, [((200, 40, 40), (20.0, 50.0, 60.0, 100.0))]))
            ref = sha256_hex(jpg)
            ev.data["frame_ref"] = ref
            t0 = time.perf_counter()
            store.append_events(m.id, [ev], {ref: jpg})
            blob.append((time.perf_counter() - t0) * 1e3)
    return {"store_append_ms_p50": pct(plain, 50), "store_append_ms_p99": pct(plain, 99),
            "store_append_with_jpeg_ms_p50": pct(blob, 50), "store_append_with_jpeg_ms_p99": pct(blob, 99)}


def bench_sse(tmp: Path) -> dict:
    settings = scripted_settings(tmp / "sse")
    with running_server(settings) as base:
        store = Store(tmp / "sse")  # a second connection to the same database, as the runner has
        m = httpx.post(f"{base}/api/v1/missions", json={"goal": {"kind": "category", "category": "x"}, "max_steps": 1})
        mid = m.json()["id"]
        time.sleep(1.0)  # the 1-step scripted mission ends; re-open it for our own events
        store.set_status(mid, "running")
        last = store.get_mission(mid).last_seq
        sent: dict[int, float] = {}
        got: dict[int, float] = {}

        def reader() -> None:
            with httpx.stream("GET", f"{base}/api/v1/missions/{mid}/events/stream",
                              headers={"Last-Event-ID": str(last)}, timeout=30) as r:
                for line in r.iter_lines():
                    if line.startswith("id: "):
                        got[int(line[4:])] = time.perf_counter()
                    if line.startswith("event: end"):
                        return

        th = threading.Thread(target=reader, daemon=True)
        th.start()
        time.sleep(0.5)
        for k in range(1, 61):
            seq = last + k
            sent[seq] = time.perf_counter()
            store.append_events(mid, [Event(type="step", seq=seq, t=k * 0.1, data={"step": k})])
            time.sleep(0.05)
        time.sleep(0.5)
        store.set_status(mid, "succeeded")
        th.join(10)
    lat = [(got[s] - sent[s]) * 1e3 for s in sent if s in got]
    return {"sse_delivery_ms_p50": pct(lat, 50), "sse_delivery_ms_p99": pct(lat, 99), "sse_events_received": len(lat)}


def bench_api(tmp: Path) -> dict:
    from fastapi.testclient import TestClient

    from app.main import create_app

    data = tmp / "api"
    store = Store(data)
    ids = [store.create_mission(goal={"kind": "category", "category": "chair"}, scene={"seed": 0}, robot="habitat",
                                planner="fmm", vlm="sim:default", max_steps=500).id for _ in range(1000)]
    for i in ids:
        store.set_status(i, "succeeded", result={"success": True, "spl": 0.5})
    store.close()
    with TestClient(create_app(scripted_settings(data))) as c:
        one, page = [], []
        for k in range(200):
            t0 = time.perf_counter()
            assert c.get(f"/api/v1/missions/{ids[k]}").status_code == 200
            one.append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            assert len(c.get("/api/v1/missions", params={"limit": 50}).json()["items"]) == 50
            page.append((time.perf_counter() - t0) * 1e3)
    return {"api_get_mission_ms_p50": pct(one, 50), "api_list_50_of_1000_ms_p50": pct(page, 50)}


def bench_live(tmp: Path) -> dict:
    from app.live import LiveScenes

    scenes = LiveScenes("127.0.0.1", free_port(), 0, tmp)
    store = Store(tmp / "live")
    rec = store.create_mission(goal={"kind": "category", "category": "chair"}, scene={"seed": 0}, robot="habitat",
                               planner="fmm", vlm="sim:default", max_steps=500, source="scripted")
    mission = ScriptedMission("chair")
    scenes.live.mission_started(rec, mission.scene)
    times: list[float] = []

    def draw(ev, blobs) -> None:
        t0 = time.perf_counter()
        scenes.live.on_event(rec.id, ev, blobs)
        times.append((time.perf_counter() - t0) * 1e3)

    bus = EventBus()
    bus.subscribe(draw)
    for _ in range(5):
        mission.run(bus)
    scenes.stop()
    return {"live_event_ms_p50": pct(times, 50), "live_event_ms_p99": pct(times, 99), "live_events": len(times)}


def main() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        out = {"benchmark": "console"}
        for fn in (bench_store, bench_sse, bench_api, bench_live):
            out.update({k: round(v, 3) if isinstance(v, float) else v for k, v in fn(tmp).items()})
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
