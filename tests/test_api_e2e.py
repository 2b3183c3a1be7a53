"""End to end against a real uvicorn on a free loopback port: submit, read the SSE stream, resume it."""

from __future__ import annotations

import json
import time

import httpx
import pytest
from conftest import running_server, scripted_settings

from missions.runner import navigator_available


def read_sse(client: httpx.Client, url: str, headers: dict | None = None, deadline_s: float = 60.0) -> tuple[list[dict], dict | None]:
    """All messages of one SSE response until `event: end` (or the deadline): (events, end payload)."""
    events, end = [], None
    t0 = time.monotonic()
    with client.stream("GET", url, headers=headers or {}, timeout=httpx.Timeout(10.0, read=15.0)) as r:
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/event-stream")
        fields: dict[str, str] = {}
        for line in r.iter_lines():
            assert time.monotonic() - t0 < deadline_s, "stream did not end in time"
            if line == "":
                if "data" in fields:
                    if fields.get("event") == "end":
                        end = json.loads(fields["data"])
                        break
                    ev = json.loads(fields["data"])
                    assert int(fields["id"]) == ev["seq"], "the SSE id is the event's sequence number"
                    events.append(ev)
                fields = {}
                continue
            if line.startswith(":"):
                continue
            key, _, value = line.partition(":")
            fields[key] = value.removeprefix(" ")
    return events, end


@pytest.mark.slow
def test_sse_stream_follows_a_mission_and_resumes_with_last_event_id(tmp_path):
    real = navigator_available()
    settings = scripted_settings(tmp_path / "data", scripted_step_s=0.03)
    if real:  # a real mission on a small scene with the perfect simulated VLM
        settings.source, settings.vlm_preset, settings.realtime = "sim", "perfect", False
    with running_server(settings) as base, httpx.Client(base_url=base) as client:
        r = client.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "chair"},
                                                  "scene": {"seed": 1}, "max_steps": 150})
        assert r.status_code == 202
        mid = r.json()["id"]
        events, end = read_sse(client, f"/api/v1/missions/{mid}/events/stream")
        assert end is not None and end["status"] in ("succeeded", "failed")
        seqs = [e["seq"] for e in events]
        assert seqs == list(range(1, len(seqs) + 1)), "no event lost or repeated"
        assert end["last_seq"] == seqs[-1]
        types = {e["type"] for e in events}
        assert {"mission.status", "step", "map.update", "mission.result"} <= types
        stored = client.get(f"/api/v1/missions/{mid}/events", params={"limit": 5000}).json()["items"]
        assert [e["seq"] for e in stored] == seqs
        # reconnect as a browser does after a drop: Last-Event-ID resumes after that event
        k = len(seqs) // 2
        rest, end2 = read_sse(client, f"/api/v1/missions/{mid}/events/stream", headers={"Last-Event-ID": str(k)})
        assert [e["seq"] for e in rest] == seqs[k:] and end2 is not None
        m = client.get(f"/api/v1/missions/{mid}").json()
        assert m["status"] == end["status"] and m["source"] == ("sim" if real else "scripted")
