"""Fuzz the OpenAPI schema with schemathesis over the non-streaming routes: no 5xx, ever."""

from __future__ import annotations

import tempfile
from pathlib import Path

import schemathesis
from conftest import scripted_settings
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings

from app.main import create_app

# The app (and its lifespan: store, runner) lives for the whole module; the
# fuzzed requests go through schemathesis' own ASGI client.
_tmp = tempfile.TemporaryDirectory(prefix="fsunav-fuzz-")
app = create_app(scripted_settings(Path(_tmp.name) / "data", scripted_step_s=0.0, max_steps=5))
_client = TestClient(app)
_client.__enter__()

CALLS: list[str] = []
schema = schemathesis.openapi.from_asgi("/openapi.json", app).exclude(path_regex=r"/events/stream$")

# 18 operations x 8 generated examples (+ schemathesis' own coverage cases): a few hundred requests, ~10 s
@schema.parametrize()
@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
def test_no_server_errors(case):
    CALLS.append(case.method)
    response = case.call()
    assert response.status_code < 500, f"{case.method} {case.formatted_path} -> {response.status_code}: {response.text[:300]}"
    if response.status_code >= 400:
        ctype = response.headers.get("content-type")
        ctype = ctype[0] if isinstance(ctype, list) else ctype
        assert ctype.startswith("application/problem+json"), (case.method, case.formatted_path, ctype)


def teardown_module() -> None:
    print(f"schemathesis sent {len(CALLS)} requests")
    _client.__exit__(None, None, None)
    _tmp.cleanup()
