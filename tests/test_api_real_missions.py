"""Real missions (navcore.simrun on the embedded simulator) through the API with the lifespan running."""

from __future__ import annotations

import time

import pytest
from conftest import wait_for, wait_status

from missions.runner import navigator_available

pytestmark = pytest.mark.skipif(not navigator_available(), reason="navcore.simrun (the navigator) is not installed")


@pytest.fixture
def sim_client(make_client):
    # perfect simulated VLM, as fast as the loop runs: a small house takes seconds
    return make_client(source="sim", vlm_preset="perfect", realtime=False, max_steps=150)


def test_real_category_and_text_missions_reach_a_terminal_state(sim_client):
    c = sim_client
    a = c.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "chair"}, "scene": {"seed": 1}}).json()
    b = c.post("/api/v1/missions", json={"goal": {"kind": "text", "text": "a bed"}, "scene": {"seed": 2},
                                         "vlm_preset": "default"}).json()
    assert a["source"] == "sim" and b["vlm"] == "sim:default"
    ma, mb = wait_status(c, a["id"], timeout=90), wait_status(c, b["id"], timeout=90)
    assert ma["status"] == "succeeded", ma  # seed 1 has a chair in view range; the perfect VLM finds it
    assert ma["result"]["success"] and 0 < ma["result"]["spl"] <= 1 and ma["result"]["vlm_calls"] > 0
    assert mb["status"] in ("succeeded", "failed") and mb["result"] is not None
    if mb["status"] == "failed":
        assert mb["result"]["failure_cause"], "a failed real mission names its cause"
    types = {e["type"] for e in c.get(f"/api/v1/missions/{a['id']}/events", params={"limit": 5000}).json()["items"]}
    assert {"step", "map.update", "detections", "verification", "vlm.call", "mission.result"} <= types


def test_real_mission_cancel_and_pause(make_client):
    c = make_client(source="sim", vlm_preset="perfect", realtime=True, max_steps=400)  # 10 Hz: time to act
    m = c.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "toilet"}, "scene": {"seed": 3}}).json()
    wait_for(lambda: c.get(f"/api/v1/missions/{m['id']}").json()["last_seq"] > 10, 60, what="the mission to move")
    assert c.post(f"/api/v1/missions/{m['id']}/pause").json()["status"] == "paused"
    wait_for(lambda: c.get("/api/v1/robot/state").json()["pose"] is not None, 10, what="a pose")
    time.sleep(0.5)  # a step in flight may still land
    seq = c.get(f"/api/v1/missions/{m['id']}").json()["last_seq"]
    time.sleep(1.0)
    assert c.get(f"/api/v1/missions/{m['id']}").json()["last_seq"] == seq, "no events while paused"
    assert c.post(f"/api/v1/missions/{m['id']}/resume").json()["status"] == "running"
    # nothing like it in the house: it explores for a while, time enough to stop it
    second = c.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "spaceship"},
                                              "scene": {"seed": 2}}).json()
    assert c.post(f"/api/v1/missions/{m['id']}/cancel").status_code == 202
    done = wait_status(c, m["id"], timeout=30)
    assert done["status"] == "canceled" and done["message"] == "canceled by the operator"
    # the next one in the queue starts; the emergency stop halts it at once
    wait_for(lambda: c.get(f"/api/v1/missions/{second['id']}").json()["last_seq"] > 5, 60, what="the second mission")
    r = c.post("/api/v1/robot/stop").json()
    assert r["stopped"] and r["mission_id"] == second["id"]
    stopped = wait_status(c, second["id"], timeout=30)
    assert stopped["status"] == "canceled" and "emergency stop" in stopped["message"]
    assert c.get("/api/v1/robot/state").json()["status"] == "idle"


def test_image_goal_from_a_picture_taken_in_the_house(sim_client):
    c = sim_client
    # pick 5 in house 1 is a bookshelf with a same-category distractor in the house, 31 steps away
    shot = c.post("/api/v1/goal-images/sample", json={"seed": 1, "pick": 5})
    assert shot.status_code == 201
    img = shot.json()
    assert img["scene_seed"] == 1 and img["category"] and (img["width"], img["height"]) == (640, 480)
    m = c.post("/api/v1/missions", json={"goal": {"kind": "image", "image_id": img["image_id"]}, "scene": {"seed": 1}}).json()
    done = wait_status(c, m["id"], timeout=90)
    assert done["status"] == "succeeded", done  # the perfect simulated VLM recognises the view it was shown
    bad = c.post("/api/v1/goal-images/sample", json={"seed": 1, "category": "spaceship"})
    assert bad.status_code == 422 and "spaceship" in bad.json()["detail"]


def test_unreachable_real_vlm_is_reported_not_fatal(make_client):
    from conftest import free_port

    # an Ollama URL where nothing listens: every call fails fast, the mission goes on on geometry
    c = make_client(source="sim", vlm="ollama", vlm_url=f"http://127.0.0.1:{free_port()}", realtime=False, max_steps=25)
    assert c.get("/api/v1/health").json()["vlm"] == "ollama"
    r = c.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "chair"}, "vlm_preset": "perfect"})
    assert r.status_code == 422 and "simulated VLM only" in r.json()["detail"]
    m = c.post("/api/v1/missions", json={"goal": {"kind": "category", "category": "chair"}, "scene": {"seed": 1}}).json()
    done = wait_status(c, m["id"], timeout=90)
    assert done["status"] == "failed" and done["vlm"] == "ollama"
    calls = c.get(f"/api/v1/missions/{m['id']}/events", params={"type": "vlm.call"}).json()["items"]
    remote = [e for e in calls if e["data"]["latency_s"] > 0]  # a category goal is parsed without the model
    assert remote and all("cannot connect" in e["data"]["error"] for e in remote), "each failed call says why"
    said = [e["data"]["message"] for e in c.get(f"/api/v1/missions/{m['id']}/events",
                                                 params={"type": "mission.status"}).json()["items"]]
    assert any("VLM" in msg for msg in said), "the operator is told the VLM is down"
    steps = c.get(f"/api/v1/missions/{m['id']}/events", params={"type": "step"}).json()["items"]
    assert len(steps) > 1, "the robot kept exploring without the VLM"
