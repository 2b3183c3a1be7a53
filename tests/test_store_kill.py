"""Kill the server mid-mission (SIGKILL), restart it: the mission is `interrupted` with its events."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
from conftest import free_port, wait_for

ROOT = Path(__file__).resolve().parents[1]


def start_server(data: Path, port: int) -> subprocess.Popen:
    env = dict(os.environ, FSUNAV_LIVE="false", FSUNAV_SOURCE="scripted", FSUNAV_SCRIPTED_STEP_S="0.1",
               PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--data", str(data)],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
    )

    def up() -> bool:
        if proc.poll() is not None:
            raise AssertionError(f"server exited: {proc.stdout.read().decode() if proc.stdout else ''}")
        try:
            return httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=1).status_code == 200
        except httpx.HTTPError:
            return False

    wait_for(up, 40, every=0.2, what="the server to answer")
    return proc


@pytest.mark.slow
def test_sigkill_mid_mission_then_restart_marks_it_interrupted(tmp_path):
    data, port = tmp_path / "data", free_port()
    proc = start_server(data, port)
    try:
        base = f"http://127.0.0.1:{port}/api/v1"
        mid = httpx.post(f"{base}/missions", json={"goal": {"kind": "category", "category": "chair"}}).json()["id"]
        queued = httpx.post(f"{base}/missions", json={"goal": {"kind": "text", "text": "the bed"}}).json()["id"]
        wait_for(lambda: httpx.get(f"{base}/missions/{mid}").json()["last_seq"] >= 10, 20, what="some events")
        seen = httpx.get(f"{base}/missions/{mid}/events", params={"limit": 5000}).json()["items"]
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    assert proc.returncode == -signal.SIGKILL
    proc = start_server(data, port)
    try:
        m = httpx.get(f"{base}/missions/{mid}").json()
        assert m["status"] == "interrupted" and "server stopped" in m["message"]
        kept = httpx.get(f"{base}/missions/{mid}/events", params={"limit": 5000}).json()["items"]
        assert len(kept) >= len(seen) and kept[: len(seen)] == seen, "every event seen before the kill survived"
        assert [e["seq"] for e in kept] == list(range(1, len(kept) + 1))
        step = next(e for e in kept if e["type"] == "step" and e["data"]["frame_ref"])
        assert httpx.get(f"{base}/missions/{mid}/frames/{step['seq']}.jpg").status_code == 200, "blobs survived too"
        # the mission that was waiting in the queue runs after the restart
        q = wait_for(lambda: (r := httpx.get(f"{base}/missions/{queued}").json())["status"] in ("succeeded", "failed") and r,
                     30, what="the queued mission to run after the restart")
        assert q["status"] == "succeeded"
    finally:
        proc.terminate()
        proc.wait(15)
