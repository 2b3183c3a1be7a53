"""Fixtures for the console tests: an app on a temp data dir, a real uvicorn on a free port.

Imports of the app happen inside the helpers, so other test modules collect
without loading the web stack."""

from __future__ import annotations

import io
import socket
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

TERMINAL = {"succeeded", "failed", "canceled", "interrupted"}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def png_bytes(w: int = 64, h: int = 48, color: tuple[int, int, int] = (40, 60, 200)) -> bytes:
    img = np.zeros((h, w, 3), np.uint8)
    img[:] = color
    img[h // 4: h // 2, w // 4: w // 2] = (250, 250, 250)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def wait_for(fn: Callable[[], object], timeout: float = 20.0, every: float = 0.05, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = fn()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def wait_status(client, mission_id: str, statuses=TERMINAL, timeout: float = 20.0) -> dict:
    def check():
        m = client.get(f"/api/v1/missions/{mission_id}").json()
        return m if m["status"] in statuses else None

    return wait_for(check, timeout, what=f"mission {mission_id} to reach {sorted(statuses)}")


def scripted_settings(data_dir: Path, **kw):
    from app.settings import Settings

    base = dict(data_dir=data_dir, live=False, source="scripted", scripted_step_s=0.01, realtime=True)
    base.update(kw)
    return Settings(**base)


@pytest.fixture
def make_client(tmp_path: Path):
    """make_client(**settings) -> a TestClient (lifespan running) over a fresh data dir."""
    from fastapi.testclient import TestClient

    from app.main import create_app

    opened = []

    def make(**kw):
        client = TestClient(create_app(scripted_settings(kw.pop("data_dir", tmp_path / "data"), **kw)))
        client.__enter__()
        opened.append(client)
        return client

    yield make
    for c in opened:
        c.__exit__(None, None, None)


@pytest.fixture
def client(make_client):
    return make_client()


@contextmanager
def running_server(settings) -> Iterator[str]:
    """A real uvicorn serving the app on a free loopback port, in a thread; yields its base URL."""
    import uvicorn

    from app.main import create_app

    settings.port = free_port()
    server = uvicorn.Server(uvicorn.Config(create_app(settings), host="127.0.0.1", port=settings.port,
                                           log_level="warning", lifespan="on"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    try:
        wait_for(lambda: server.started, 30, what="uvicorn to start")
        yield f"http://127.0.0.1:{settings.port}"
    finally:
        server.should_exit = True
        thread.join(20)
