"""Every bad input the issue lists: a problem+json with a human sentence, never a 5xx."""

from __future__ import annotations

import io

import numpy as np
import pytest
from conftest import png_bytes, wait_status
from PIL import Image

PROBLEM = "application/problem+json"


def post_mission(client, body, headers=None):
    return client.post("/api/v1/missions", json=body, headers=headers or {})


def assert_problem(r, status: int, *words: str) -> None:
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == PROBLEM
    body = r.json()
    assert body["status"] == status and body["title"] and isinstance(body["detail"], str)
    for w in words:
        assert w in body["detail"], (w, body["detail"])


@pytest.mark.parametrize("goal,words", [
    ({"kind": "category"}, ["non-empty category"]),
    ({"kind": "category", "category": "   "}, ["non-empty category"]),
    ({"kind": "text", "text": ""}, ["non-empty description"]),
    ({"kind": "image"}, ["image_id"]),
    ({"kind": "image", "image_id": "0" * 64}, ["no goal image", "upload it first"]),
    ({"kind": "image", "image_id": "../../etc/passwd"}, ["file path"]),
    ({"kind": "smell", "category": "chair"}, ["goal.kind"]),
])
def test_bad_goals_are_422(client, goal, words):
    assert_problem(post_mission(client, {"goal": goal}), 422, *words)


@pytest.mark.parametrize("scene,words", [
    ({"scene_id": "/etc/passwd"}, ["file path"]),
    ({"scene_id": "../scenes/house"}, ["file path"]),
    ({"scene_id": "house.json"}, ["file path"]),
    ({"scene_id": "C:\\houses\\a"}, ["file path"]),
    ({"scene_id": "nope"}, ["unknown scene id"]),
    ({"seed": 1, "scene_id": "seed-1"}, ["exactly one"]),
    ({}, ["exactly one"]),
    ({"seed": -3}, ["scene.seed"]),
    ({"path": "/home/user/house.glb"}, ["scene.path"]),
])
def test_bad_scenes_are_refused(client, scene, words):
    r = post_mission(client, {"goal": {"kind": "category", "category": "chair"}, "scene": scene})
    assert_problem(r, 422, *words)


def test_other_bad_mission_fields(client):
    goal = {"kind": "category", "category": "chair"}
    assert_problem(post_mission(client, {"goal": goal, "robot": "banana"}), 422, "unknown robot")
    assert_problem(post_mission(client, {"goal": goal, "robot": "/dev/robot"}), 422, "file path")
    assert_problem(post_mission(client, {"goal": goal, "planner": "teleport"}), 422, "planner")
    assert_problem(post_mission(client, {"goal": goal, "max_steps": 0}), 422, "max_steps")
    assert_problem(post_mission(client, {"goal": goal, "labels": ["../x"]}), 422, "file path")
    assert_problem(post_mission(client, {"goal": goal, "scene_file": "/tmp/x.json"}), 422, "scene_file")
    assert_problem(client.post("/api/v1/missions", content=b"{not json", headers={"content-type": "application/json"}), 422)
    assert_problem(post_mission(client, {}), 422, "goal")
    assert_problem(post_mission(client, {"goal": goal, "robot": "cart.json"}), 422, "file path")
    assert_problem(post_mission(client, {"goal": goal, "robot": "0.9x0.6:v_max=-1"}), 422, "v_max must be positive")
    # a custom body given as LxW metres is fine, with limits too
    assert post_mission(client, {"goal": goal, "robot": "0.9x0.6", "max_steps": 3}).status_code == 202
    assert post_mission(client, {"goal": goal, "robot": "0.9x0.6:v_max=0.5,v_min=0", "max_steps": 3}).status_code == 202


def test_oversized_bodies_are_refused_before_they_are_read(client):
    huge = b'{"goal": {"kind": "text", "text": "' + b"a" * (300 * 1024) + b'"}}'
    assert_problem(client.post("/api/v1/missions", content=huge, headers={"content-type": "application/json"}), 413,
                   "larger than")

    def chunks():
        for _ in range(200):
            yield b"x" * 65536  # 12.5 MB without a Content-Length

    r = client.post("/api/v1/goal-images", content=chunks(), headers={"content-type": "multipart/form-data; boundary=b"})
    assert_problem(r, 413, "larger than")
    assert client.get("/api/v1/health").status_code == 200, "the server is still fine"


def _png(w: int, h: int) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(np.zeros((h, w, 3), np.uint8)).save(buf, format="PNG")
    return buf.getvalue()


def test_goal_image_upload_validation(client):
    def up(data: bytes, name="g.png", ctype="image/png"):
        return client.post("/api/v1/goal-images", files={"file": (name, data, ctype)})

    assert_problem(up(b"this is not an image"), 422, "not a decodable image")
    assert_problem(up(png_bytes()[:60]), 422, "not a decodable image")  # truncated PNG
    assert_problem(up(b""), 422, "empty")
    big = b"\x89PNG\r\n\x1a\n" + b"\0" * (10 * 1024 * 1024 + 10)
    assert_problem(up(big), 422, "larger than 10 MB")
    assert_problem(up(_png(8200, 40)), 422, "8192")
    assert_problem(up(_png(16, 16)), 422, "at least 32")
    assert_problem(client.post("/api/v1/goal-images", data={"x": "1"}), 422, "file")
    buf = io.BytesIO()
    Image.fromarray(np.full((40, 50, 3), 200, np.uint8)).save(buf, format="JPEG")
    ok = up(buf.getvalue(), "g.jpg", "image/jpeg")
    assert ok.status_code == 201 and ok.json()["media_type"] == "image/jpeg" and ok.json()["width"] == 50


def test_unknown_ids_are_404(client):
    for method, path in [
        ("get", "/api/v1/missions/m-nope"), ("post", "/api/v1/missions/m-nope/cancel"),
        ("post", "/api/v1/missions/m-nope/pause"), ("post", "/api/v1/missions/m-nope/resume"),
        ("get", "/api/v1/missions/m-nope/events"), ("get", "/api/v1/missions/m-nope/events/stream"),
        ("get", "/api/v1/missions/m-nope/frames/3.jpg"), ("get", "/api/v1/missions/m-nope/export.jsonl"),
        ("get", f"/api/v1/goal-images/{'a' * 64}"), ("get", "/api/v1/no-such-route"),
    ]:
        r = getattr(client, method)(path)
        assert_problem(r, 404)
        assert "m-nope" in r.json()["detail"] or "no " in r.json()["detail"]


def test_bad_query_parameters(client):
    assert_problem(client.get("/api/v1/missions", params={"next": "garbage!"}), 422, "cursor")
    assert_problem(client.get("/api/v1/missions", params={"status": "exploding"}), 422, "status")
    assert_problem(client.get("/api/v1/missions", params={"limit": 0}), 422, "limit")
    assert_problem(client.get("/api/v1/missions", params={"since": "yesterday"}), 422, "since")
    mid = post_mission(client, {"goal": {"kind": "category", "category": "chair"}, "max_steps": 3}).json()["id"]
    wait_status(client, mid)
    assert_problem(client.get(f"/api/v1/missions/{mid}/events", params={"type": "nonsense"}), 422, "unknown event type")
    assert_problem(client.get(f"/api/v1/missions/{mid}/events", params={"after_seq": 2**80}), 422, "after_seq")
    assert_problem(client.get(f"/api/v1/missions/{mid}/events/stream", headers={"Last-Event-ID": "abc"}), 422,
                   "Last-Event-ID")
    assert_problem(client.delete(f"/api/v1/missions/{mid}"), 405, "not allowed")


def test_token_guards_mutating_routes(make_client):
    client = make_client(api_token="s3cret")
    body = {"goal": {"kind": "category", "category": "chair"}, "max_steps": 3}
    assert_problem(post_mission(client, body), 401, "Bearer")
    assert_problem(post_mission(client, body, {"Authorization": "Bearer wrong"}), 401)
    assert_problem(client.post("/api/v1/robot/stop"), 401)
    assert_problem(client.post("/api/v1/goal-images", files={"file": ("g.png", png_bytes(), "image/png")}), 401)
    ok = post_mission(client, body, {"Authorization": "Bearer s3cret"})
    assert ok.status_code == 202
    assert_problem(client.post(f"/api/v1/missions/{ok.json()['id']}/cancel"), 401)
    # reading needs no token
    assert client.get("/api/v1/missions").status_code == 200
    assert client.get("/api/v1/health").json()["auth_required"] is True


def test_startup_marks_running_missions_interrupted(tmp_path, make_client):
    from missions.store import Store

    store = Store(tmp_path / "data")
    rec = store.create_mission(goal={"kind": "category", "category": "chair"}, scene={"seed": 0}, robot="habitat",
                               planner="fmm", vlm="sim:default", max_steps=10, source="scripted")
    store.set_status(rec.id, "running", started_at=1.0)
    store.close()
    client = make_client()
    m = client.get(f"/api/v1/missions/{rec.id}").json()
    assert m["status"] == "interrupted" and "server stopped" in m["message"]
    assert_problem(client.post(f"/api/v1/missions/{rec.id}/resume"), 409)
