"""Missions through the API with the lifespan running: submit to terminal, queue, cancel, pause, pages."""

from __future__ import annotations

import json
import time

from conftest import png_bytes, wait_for, wait_status

from navcore.events import EVENT_TYPES


def submit(client, **body):
    body.setdefault("goal", {"kind": "category", "category": "chair"})
    r = client.post("/api/v1/missions", json=body)
    assert r.status_code == 202, r.text
    return r.json()


def test_category_mission_runs_to_success_with_every_event_type(client):
    r = client.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "chair"}, "labels": ["smoke"]})
    assert r.status_code == 202
    m = r.json()
    assert r.headers["location"] == f"/api/v1/missions/{m['id']}"
    assert m["status"] in ("queued", "running")
    done = wait_status(client, m["id"])
    assert done["status"] == "succeeded"
    assert done["result"]["success"] is True and done["result"]["steps"] > 0 and done["result"]["vlm_calls"] > 0
    assert done["started_at"] and done["ended_at"] and done["duration_s"] > 0
    events = client.get(f"/api/v1/missions/{m['id']}/events", params={"limit": 5000}).json()["items"]
    seqs = [e["seq"] for e in events]
    assert seqs == list(range(1, len(seqs) + 1)), "events are stored gap-free in order"
    assert set(EVENT_TYPES) <= {e["type"] for e in events}
    assert events[-1]["type"] == "mission.status" and events[-1]["data"]["status"] == "succeeded"
    # the camera frame stored with a step event is served as a real JPEG
    step = next(e for e in events if e["type"] == "step" and e["data"]["frame_ref"])
    f = client.get(f"/api/v1/missions/{m['id']}/frames/{step['seq']}.jpg")
    assert f.status_code == 200 and f.headers["content-type"] == "image/jpeg" and f.content[:2] == b"\xff\xd8"
    assert client.get(f"/api/v1/missions/{m['id']}/frames/1.jpg").status_code == 404  # mission.status has no frame
    mp = next(e for e in events if e["type"] == "map.update")
    png = client.get(f"/api/v1/missions/{m['id']}/artifacts/{mp['data']['map_ref']}")
    assert png.status_code == 200 and png.content.startswith(b"\x89PNG")
    # export: one header line, then every event
    lines = client.get(f"/api/v1/missions/{m['id']}/export.jsonl").text.splitlines()
    assert json.loads(lines[0])["id"] == m["id"] and len(lines) == 1 + len(events)
    assert [json.loads(x)["seq"] for x in lines[1:]] == seqs


def test_missions_queue_in_order_one_at_a_time(client):
    ids = [submit(client, max_steps=30)["id"] for _ in range(3)]
    second = client.get(f"/api/v1/missions/{ids[2]}").json()
    assert second["status"] == "queued" and second["queue_position"] in (1, 2)
    done = [wait_status(client, i) for i in ids]
    assert all(d["status"] == "succeeded" for d in done)
    starts = [d["started_at"] for d in done]
    ends = [d["ended_at"] for d in done]
    assert starts == sorted(starts)
    assert starts[1] >= ends[0] and starts[2] >= ends[1], "a mission starts only after the previous one ended"


def test_cancel_running_and_queued_missions(make_client):
    client = make_client(scripted_step_s=0.05)
    a, b = submit(client)["id"], submit(client)["id"]
    wait_status(client, a, {"running"})
    rb = client.post(f"/api/v1/missions/{b}/cancel")
    assert rb.status_code == 202 and rb.json()["status"] == "canceled"
    ra = client.post(f"/api/v1/missions/{a}/cancel")
    assert ra.status_code == 202 and ra.json()["status"] in ("canceling", "canceled")
    assert wait_status(client, a)["status"] == "canceled"
    assert client.get(f"/api/v1/missions/{b}/events").json()["items"] == [], "a mission canceled in the queue never ran"
    again = client.post(f"/api/v1/missions/{a}/cancel")
    assert again.status_code == 409 and again.headers["content-type"] == "application/problem+json"
    assert "already ended" in again.json()["detail"]


def test_pause_holds_the_robot_and_resume_finishes(make_client):
    client = make_client(scripted_step_s=0.03)
    mid = submit(client)["id"]
    wait_for(lambda: client.get(f"/api/v1/missions/{mid}").json()["last_seq"] > 5, what="some events")
    r = client.post(f"/api/v1/missions/{mid}/pause")
    assert r.status_code == 202 and r.json()["status"] == "paused"
    time.sleep(0.3)  # the step in flight lands
    seq1 = client.get(f"/api/v1/missions/{mid}").json()["last_seq"]
    time.sleep(0.4)
    m = client.get(f"/api/v1/missions/{mid}").json()
    assert m["status"] == "paused" and m["last_seq"] == seq1, "no steps while paused"
    state = client.get("/api/v1/robot/state").json()
    assert state["mission_id"] == mid and state["status"] == "paused" and state["pose"] is not None
    assert client.post(f"/api/v1/missions/{mid}/resume").json()["status"] == "running"
    assert client.post(f"/api/v1/missions/{mid}/resume").status_code == 202  # resuming a running mission is a no-op
    assert wait_status(client, mid)["status"] == "succeeded"
    for verb in ("pause", "resume", "cancel"):
        r = client.post(f"/api/v1/missions/{mid}/{verb}")
        assert r.status_code == 409, verb


def test_pausing_a_queued_mission_is_a_conflict(make_client):
    client = make_client(scripted_step_s=0.05)
    a, b = submit(client)["id"], submit(client)["id"]
    r = client.post(f"/api/v1/missions/{b}/pause")
    assert r.status_code == 409 and "only a running mission" in r.json()["detail"]
    client.post(f"/api/v1/missions/{a}/cancel")
    client.post(f"/api/v1/missions/{b}/cancel")


def test_emergency_stop_ends_the_running_mission(make_client):
    client = make_client(scripted_step_s=0.05)
    idle = client.post("/api/v1/robot/stop").json()
    assert idle["stopped"] is False
    mid = submit(client)["id"]
    wait_status(client, mid, {"running"})
    r = client.post("/api/v1/robot/stop")
    assert r.status_code == 202 and r.json() == {**r.json(), "stopped": True, "mission_id": mid}
    m = wait_status(client, mid)
    assert m["status"] == "canceled" and "emergency stop" in m["message"]
    last_step = client.get(f"/api/v1/missions/{mid}/events", params={"type": "step"}).json()["items"][-1]
    assert last_step["data"]["command"] == "stop"


def test_pagination_and_filters(client):
    ids = []
    for i in range(7):
        kind = "text" if i % 2 else "category"
        goal = {"kind": "text", "text": f"the red chair number {i}"} if kind == "text" else {"kind": "category", "category": "bed"}
        ids.append(submit(client, goal=goal, max_steps=5)["id"])
    for i in ids:
        wait_status(client, i)
    seen, cursor, pages = [], None, 0
    while True:
        params = {"limit": 3, **({"next": cursor} if cursor else {})}
        page = client.get("/api/v1/missions", params=params).json()
        seen += [m["id"] for m in page["items"]]
        pages += 1
        cursor = page["next"]
        if cursor is None:
            break
    assert pages == 3 and seen == ids[::-1], "newest first, every mission once"
    texts = client.get("/api/v1/missions", params={"goal_kind": "text"}).json()["items"]
    assert [m["id"] for m in texts] == [i for n, i in enumerate(ids) if n % 2][::-1]
    assert client.get("/api/v1/missions", params={"status": "failed"}).json()["items"] == []
    assert len(client.get("/api/v1/missions", params=[("status", "failed"), ("status", "succeeded")]).json()["items"]) == 7
    assert client.get("/api/v1/missions", params={"since": "2999-01-01T00:00:00Z"}).json()["items"] == []
    assert len(client.get("/api/v1/missions", params={"until": "2999-01-01"}).json()["items"]) == 7


def test_events_filters(client):
    mid = submit(client)["id"]
    wait_status(client, mid)
    steps = client.get(f"/api/v1/missions/{mid}/events", params={"type": "step", "limit": 5}).json()
    assert len(steps["items"]) == 5 and {e["type"] for e in steps["items"]} == {"step"}
    assert steps["next_after_seq"] == steps["items"][-1]["seq"]
    later = client.get(f"/api/v1/missions/{mid}/events", params={"after_seq": steps["next_after_seq"], "type": "step"}).json()
    assert all(e["seq"] > steps["next_after_seq"] for e in later["items"]) and later["items"]
    both = client.get(f"/api/v1/missions/{mid}/events", params=[("type", "verification"), ("type", "cooldown")]).json()
    assert {e["type"] for e in both["items"]} == {"verification", "cooldown"}


def test_image_goal_mission(client):
    up = client.post("/api/v1/goal-images", files={"file": ("goal.png", png_bytes(80, 60), "image/png")})
    assert up.status_code == 201
    img = up.json()
    assert (img["width"], img["height"]) == (80, 60) and img["image_id"] == img["sha256"]
    m = submit(client, goal={"kind": "image", "image_id": img["image_id"]})
    assert wait_status(client, m["id"])["status"] == "succeeded"
    got = client.get(f"/api/v1/goal-images/{img['image_id']}")
    assert got.status_code == 200 and got.content == png_bytes(80, 60)
    assert client.get(f"/api/v1/missions/{m['id']}/artifacts/{img['image_id']}").status_code == 200


def test_scenes_vocabulary_health(client):
    scenes = client.get("/api/v1/scenes").json()["items"]
    assert scenes and scenes[0]["kind"] == "procedural"
    vocab = client.get("/api/v1/vocabulary").json()
    assert vocab["open_vocabulary"] and {"chair", "bed", "toilet"} <= set(vocab["categories"])
    h = client.get("/api/v1/health").json()
    assert h["status"] == "ok" and h["source"] == "scripted" and h["auth_required"] is False
    # an unknown category is fine (open vocabulary); a registered scene id is accepted by id
    m = submit(client, goal={"kind": "category", "category": "umbrella stand"}, scene={"scene_id": scenes[1]["scene_id"]})
    assert m["goal"]["category"] == "umbrella stand" and m["scene"] == {"seed": scenes[1]["seed"]}
    wait_status(client, m["id"])


def test_graceful_shutdown_interrupts_the_running_mission_and_keeps_the_queue(make_client, tmp_path):
    client = make_client(scripted_step_s=0.05, data_dir=tmp_path / "d1")
    a, b = submit(client)["id"], submit(client)["id"]
    wait_status(client, a, {"running"})
    client.__exit__(None, None, None)  # the lifespan ends: runner shutdown
    again = make_client(scripted_step_s=0.01, data_dir=tmp_path / "d1")
    ma = again.get(f"/api/v1/missions/{a}").json()
    assert ma["status"] == "interrupted" and "shut down" in ma["message"]
    assert wait_status(again, b)["status"] == "succeeded", "the queued mission ran after the restart"
