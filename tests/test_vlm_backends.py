"""The real backends against fake Ollama and OpenAI-compatible servers on loopback.

Real HTTP (http.server in a thread), recorded real answers, injected faults
(slow, 500, garbage, thinking-only, refusals, rejected fields), and checks of
the request bodies our clients send.
"""

from __future__ import annotations

import base64
import io
import json
import socket
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from navcore.types import Goal, GoalError, SemanticNode, TargetProfile
from navcore.vlm.base import VLM
from navcore.vlm.factory import make_vlm
from navcore.vlm.ollama import OllamaVLM
from navcore.vlm.openai import OpenAIVLM, base_url
from navcore.vlm.prompts import DETECT_SCHEMA, GOAL_SCHEMA, VERDICT_SCHEMA
from navcore.vlm.resilience import RemoteSettings

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
FIXTURE = SHARED / "fixtures" / "vlm" / "qwen3vl_grounding_640x479.txt"
CHAIR = TargetProfile(core="chair", attributes={"color": "red"})


def qwen3_answer() -> str:
    if not FIXTURE.exists():
        pytest.skip(f"shared fixtures absent ({FIXTURE})")
    return FIXTURE.read_text()


# --------------------------------------------------------------------------- fake servers


class FakeServer:
    """A loopback HTTP server that answers from a script of behaviours.

    Each request pops the next behaviour (the last one repeats):
    ("ok", content) | ("thinking", text) | ("status", code, json_body) |
    ("garbage", text) | ("slow", seconds, content) | ("reject_field", field, content)
    """

    def __init__(self, flavour: str) -> None:
        self.flavour = flavour  # "ollama" | "openai"
        self.script: list[tuple] = [("ok", '{"answer": "yes", "reason": "ok"}')]
        self.requests: list[dict] = []
        self.headers: list[dict] = []
        self.in_flight = 0
        self.max_in_flight = 0
        self._lock = threading.Lock()
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args):  # keep test output clean
                pass

            def do_POST(self):
                n = int(self.headers.get("Content-Length", 0))
                body = json.loads(self.rfile.read(n) or b"{}")
                with fake._lock:
                    fake.requests.append({"path": self.path, "body": body})
                    fake.headers.append({k.lower(): v for k, v in self.headers.items()})
                    fake.in_flight += 1
                    fake.max_in_flight = max(fake.max_in_flight, fake.in_flight)
                    step = fake.script.pop(0) if len(fake.script) > 1 else fake.script[0]
                try:
                    try:
                        code, ctype, payload = fake.respond(step, body)
                    finally:
                        # Count a request as in flight only until its answer is ready: once the
                        # bytes go out the client may release its slot and send the next one
                        # before this thread runs again, which would over-count.
                        with fake._lock:
                            fake.in_flight -= 1
                    self.send_response(code)
                    self.send_header("Content-Type", ctype)
                    self.send_header("Content-Length", str(len(payload)))
                    self.end_headers()
                    self.wfile.write(payload)
                except (BrokenPipeError, ConnectionResetError):
                    pass  # the client gave up (timeout test)

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.httpd.daemon_threads = True
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}"
        self.thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
        self.thread.start()

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()

    def _ok(self, content: str, thinking: str = "") -> bytes:
        if self.flavour == "ollama":
            msg = {"role": "assistant", "content": content}
            if thinking:
                msg["thinking"] = thinking
            return json.dumps({"model": "m", "created_at": "2026-01-01T00:00:00Z", "message": msg, "done": True,
                               "done_reason": "stop", "total_duration": 1, "prompt_eval_count": 321,
                               "eval_count": 45}).encode()
        msg = {"role": "assistant", "content": content}
        if thinking:
            msg["reasoning_content"] = thinking
        return json.dumps({"id": "c1", "object": "chat.completion", "created": 0, "model": "m",
                           "choices": [{"index": 0, "message": msg, "finish_reason": "stop"}],
                           "usage": {"prompt_tokens": 321, "completion_tokens": 45, "total_tokens": 366}}).encode()

    def respond(self, step: tuple, body: dict) -> tuple[int, str, bytes]:
        kind = step[0]
        if kind == "ok":
            return 200, "application/json", self._ok(step[1])
        if kind == "thinking":
            return 200, "application/json", self._ok("", thinking=step[1])
        if kind == "status":
            return step[1], "application/json", json.dumps(step[2]).encode()
        if kind == "garbage":
            return 200, "text/html", step[1].encode()
        if kind == "slow":
            time.sleep(step[1])
            return 200, "application/json", self._ok(step[2])
        if kind == "reject_field":
            if step[1] in body:
                return 400, "application/json", json.dumps({"error": {"message": f"unsupported {step[1]}"}}).encode()
            return 200, "application/json", self._ok(step[2])
        raise AssertionError(kind)


@pytest.fixture
def ollama_server():
    s = FakeServer("ollama")
    yield s
    s.stop()


@pytest.fixture
def openai_server():
    s = FakeServer("openai")
    yield s
    s.stop()


class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def settings(url: str, **kw) -> RemoteSettings:
    base = dict(url=url, model="qwen3-vl:32b", timeout_s=5.0, max_retries=2, backoff_base_s=0.01,
                breaker_failures=3, breaker_cooldown_s=30.0)
    base.update(kw)
    return RemoteSettings(**base)


def image(w: int = 640, h: int = 479) -> np.ndarray:
    rng = np.random.default_rng(0)
    return rng.integers(0, 255, (h, w, 3), dtype=np.uint8)


def decode(b64: str) -> Image.Image:
    return Image.open(io.BytesIO(base64.b64decode(b64, validate=True)))


# --------------------------------------------------------------------------- Ollama


def test_ollama_detect_request_and_parsed_fixture(ollama_server):
    ollama_server.script = [("ok", qwen3_answer())]
    vlm = OllamaVLM(settings(ollama_server.url))
    assert isinstance(vlm, VLM)
    dets, call = vlm.detect(image(), CHAIR)
    assert call.ok, call.error
    assert len(dets) == 27
    assert dets[0].box == pytest.approx((47.36, 172.919, 207.36, 387.032))
    assert (call.backend, call.model, call.prompt_id) == ("ollama", "qwen3-vl:32b", "detect")
    assert call.prompt_version and call.tokens_in == 321 and call.tokens_out == 45
    assert call.raw_text.startswith("```json")
    req = ollama_server.requests[0]
    assert req["path"] == "/api/chat"
    body = req["body"]
    assert body["model"] == "qwen3-vl:32b" and body["stream"] is False
    assert body["format"] == DETECT_SCHEMA
    assert body["options"]["temperature"] == 0 and body["options"]["seed"] == 0
    assert body["keep_alive"] == "30m" and body["think"] is False
    (img_b64,) = body["messages"][0]["images"]
    assert not img_b64.startswith("data:")  # bare base64, as Ollama wants
    sent = decode(img_b64)
    assert sent.format == "JPEG" and sent.size == (640, 479)
    assert "0-1000" in body["messages"][0]["content"] and "chair" in body["messages"][0]["content"]


def test_ollama_verify_instance_sends_both_images(ollama_server):
    ollama_server.script = [("ok", '{"answer": "no", "reason": "the chair is blue", "confidence": 0.9}')]
    vlm = OllamaVLM(settings(ollama_server.url))
    verdict, call = vlm.verify_instance(image(100, 80), CHAIR, goal_image=image(64, 64))
    assert verdict.answer == "no" and verdict.reason == "the chair is blue" and call.ok
    body = ollama_server.requests[0]["body"]
    assert len(body["messages"][0]["images"]) == 2 and body["format"] == VERDICT_SCHEMA


def test_ollama_parse_goal_text_and_category(ollama_server):
    ollama_server.script = [("ok", '{"core": "sofa", "attributes": {"color": "blue", "material": "fabric"}, '
                                   '"context": [{"relation": "next to", "object": "plant"}], "room": "living room"}')]
    vlm = OllamaVLM(settings(ollama_server.url))
    profile, call = vlm.parse_goal(Goal("text", text="the blue fabric sofa next to the plant in the living room"))
    assert call.ok and profile.core == "sofa" and profile.attributes == {"color": "blue", "material": "fabric"}
    assert profile.room == "living_room" and profile.context[0].object == "plant"
    assert ollama_server.requests[0]["body"]["format"] == GOAL_SCHEMA
    assert "images" not in ollama_server.requests[0]["body"]["messages"][0]
    # a category needs no request
    profile, call = vlm.parse_goal(Goal("category", category="TV_monitor"))
    assert profile.core == "tv_monitor" and call.ok and len(ollama_server.requests) == 1
    with pytest.raises(GoalError):
        vlm.parse_goal(Goal("text", text="   "))
    with pytest.raises(GoalError, match="names no object"):
        vlm.parse_goal(Goal("text", text="1234 !!"))


def test_ollama_thinking_only_is_a_failed_call(ollama_server):
    ollama_server.script = [("thinking", "Let me look at the image carefully... " * 50)]
    vlm = OllamaVLM(settings(ollama_server.url))
    verdict, call = vlm.verify_scene(image(), CHAIR)
    assert verdict.answer == "unknown"  # not "no"
    assert not call.ok and "thinking" in call.error
    assert vlm.available  # the server answered: not a breaker failure


def test_ollama_retries_5xx_with_exponential_backoff(ollama_server):
    ollama_server.script = [("status", 500, {"error": "out of memory"}), ("status", 503, {"error": "busy"}),
                            ("ok", '{"answer": "yes", "reason": "there"}')]
    waits: list[float] = []
    vlm = OllamaVLM(settings(ollama_server.url, backoff_base_s=0.5), sleep=waits.append)
    verdict, call = vlm.verify_scene(image(), CHAIR)
    assert call.ok and verdict.answer == "yes"
    assert len(ollama_server.requests) == 3 and waits == [0.5, 1.0]


def test_ollama_circuit_breaker_opens_and_recovers(ollama_server):
    ollama_server.script = [("status", 500, {"error": "boom"})]
    clock = FakeClock()
    vlm = OllamaVLM(settings(ollama_server.url, max_retries=1), clock=clock, sleep=lambda s: None)
    for _ in range(3):
        dets, call = vlm.detect(image(), CHAIR)
        assert dets == [] and "server error 500" in call.error
    assert len(ollama_server.requests) == 6  # 3 calls x (1 try + 1 retry)
    assert not vlm.available
    dets, call = vlm.detect(image(), CHAIR)
    assert dets == [] and "circuit breaker open" in call.error
    assert len(ollama_server.requests) == 6  # refused without touching the server
    clock.t += 31.0  # cooldown over: one trial call
    ollama_server.script = [("ok", '{"detections": [{"label": "chair", "bbox_2d": [0, 0, 500, 500]}]}')]
    assert vlm.available
    dets, call = vlm.detect(image(), CHAIR)
    assert call.ok and len(dets) == 1 and vlm.available


def test_ollama_slow_server_times_out(ollama_server):
    ollama_server.script = [("slow", 1.5, '{"answer": "yes", "reason": "late"}')]
    vlm = OllamaVLM(settings(ollama_server.url, timeout_s=0.3, max_retries=1, backoff_base_s=0.0))
    t0 = time.monotonic()
    verdict, call = vlm.verify_scene(image(), CHAIR)
    assert verdict.answer == "unknown" and "timed out" in call.error
    assert len(ollama_server.requests) == 2  # a timeout is retried
    assert time.monotonic() - t0 < 1.5


@pytest.mark.parametrize(
    "step,needle",
    [
        (("garbage", "<html>502 Bad Gateway</html>"), "not JSON"),
        (("ok", '{"foo": 1}'), "unreadable"),
        (("ok", "I'm sorry, I can't help with that request."), "unreadable"),
        (("status", 404, {"error": 'model "qwen3-vl:32b" not found, try pulling it first'}), "ollama pull"),
        (("status", 400, {"error": "invalid format"}), "rejected"),
    ],
)
def test_ollama_faults_end_as_failed_calls(ollama_server, step, needle):
    ollama_server.script = [step]
    vlm = OllamaVLM(settings(ollama_server.url))
    dets, call = vlm.detect(image(), CHAIR)
    assert dets == [] and not call.ok and needle in call.error
    assert len(ollama_server.requests) == 1  # none of these is retried


def test_box_outside_the_image_is_dropped(ollama_server):
    ollama_server.script = [("ok", '[{"bbox_2d": [1200, 100, 1500, 300], "label": "chair"},'
                                   ' {"bbox_2d": [900, 900, 1100, 1100], "label": "chair"}]')]
    vlm = OllamaVLM(settings(ollama_server.url))
    dets, call = vlm.detect(image(1000, 1000), CHAIR)
    assert call.ok and [d.box for d in dets] == [(900.0, 900.0, 1000.0, 1000.0)]


def test_unreachable_server_is_a_failed_call():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed once we leave: nothing listens there
    vlm = OllamaVLM(settings(f"http://127.0.0.1:{port}", max_retries=0))
    waypoint, call = vlm.propose_waypoint(image(), CHAIR)
    assert waypoint is None and "cannot connect" in call.error


def test_think_field_rejected_is_dropped(ollama_server):
    ollama_server.script = [("reject_field", "think", '{"answer": "yes", "reason": "x"}')]
    vlm = OllamaVLM(settings(ollama_server.url))
    verdict, call = vlm.verify_scene(image(), CHAIR)
    assert verdict.answer == "yes"
    assert "think" in ollama_server.requests[0]["body"] and "think" not in ollama_server.requests[1]["body"]


def test_downscale_and_map_back(ollama_server):
    ollama_server.script = [("ok", '[{"bbox_2d": [500, 500, 1000, 1000], "label": "bed"}]')]
    vlm = OllamaVLM(settings(ollama_server.url, max_side=512))
    dets, call = vlm.detect(image(2000, 1000), CHAIR)
    assert decode(ollama_server.requests[0]["body"]["messages"][0]["images"][0]).size == (512, 256)
    assert dets[0].box == pytest.approx((1000.0, 500.0, 2000.0, 1000.0))  # original frame


def test_pixel_coords_model_frame_is_multiple_of_28(ollama_server):
    # Qwen2.5-VL answers in pixels of the frame it saw; we send a 28-multiple frame
    ollama_server.script = [("ok", '[{"bbox_2d": [0, 0, 252, 196], "label": "bed"}]')]
    vlm = OllamaVLM(settings(ollama_server.url, model="qwen2.5vl:7b", max_side=512))
    dets, _ = vlm.detect(image(640, 480), CHAIR)
    sent = decode(ollama_server.requests[0]["body"]["messages"][0]["images"][0]).size
    assert sent == (504, 392) and sent[0] % 28 == 0 and sent[1] % 28 == 0
    assert dets[0].box == pytest.approx((0.0, 0.0, 252 * 640 / 504, 196 * 480 / 392))


def test_concurrency_limit(ollama_server):
    ollama_server.script = [("slow", 0.2, '{"answer": "yes", "reason": "x"}')]
    vlm = OllamaVLM(settings(ollama_server.url, max_concurrency=2))
    results = []
    threads = [threading.Thread(target=lambda: results.append(vlm.verify_scene(image(64, 64), CHAIR)))
               for _ in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert len(results) == 6 and all(c.ok for _, c in results)
    assert ollama_server.max_in_flight == 2


def test_relations_send_boxes_in_model_coords(ollama_server):
    ollama_server.script = [("ok", '{"relations": [{"subject": 0, "relation": "on", "object": 1}]}')]
    vlm = OllamaVLM(settings(ollama_server.url))
    lamp = SemanticNode("n7", "lamp", (0, 0, 1))
    table = SemanticNode("n9", "table", (0, 0, 0.5))
    rels, call = vlm.relations(image(640, 480), [(lamp, (64, 48, 128, 96)), (table, (0, 96, 320, 240))])
    assert call.ok and [(r.subject, r.relation, r.object) for r in rels] == [("n7", "on", "n9")]
    text = ollama_server.requests[0]["body"]["messages"][0]["content"]
    assert "0: lamp at [100, 100, 200, 200]" in text and "1: table at [0, 200, 500, 500]" in text
    # one node: no request at all
    rels, call = vlm.relations(image(), [(lamp, (0, 0, 10, 10))])
    assert rels == [] and call.ok and len(ollama_server.requests) == 1


# --------------------------------------------------------------------------- OpenAI-compatible


def test_openai_detect_request_and_answer(openai_server):
    openai_server.script = [("ok", qwen3_answer())]
    vlm = OpenAIVLM(settings(openai_server.url, model="Qwen/Qwen3-VL-32B-Instruct", api_key="sk-test"))
    assert vlm.url.endswith("/v1")
    dets, call = vlm.detect(image(), CHAIR)
    assert call.ok, call.error
    assert len(dets) == 27 and dets[0].box == pytest.approx((47.36, 172.919, 207.36, 387.032))
    assert call.backend == "openai" and call.tokens_in == 321 and call.tokens_out == 45
    req = openai_server.requests[0]
    assert req["path"] == "/v1/chat/completions"
    body = req["body"]
    assert body["model"] == "Qwen/Qwen3-VL-32B-Instruct" and body["temperature"] == 0 and body["seed"] == 0
    assert body["response_format"]["type"] == "json_schema"
    assert body["response_format"]["json_schema"]["schema"] == DETECT_SCHEMA
    parts = body["messages"][0]["content"]
    url = parts[0]["image_url"]["url"]
    assert parts[0]["type"] == "image_url" and url.startswith("data:image/jpeg;base64,")
    assert decode(url.split(",", 1)[1]).size == (640, 479)
    assert parts[-1]["type"] == "text" and "chair" in parts[-1]["text"]
    assert openai_server.headers[0].get("authorization") == "Bearer sk-test"


def test_openai_falls_back_without_response_format(openai_server):
    openai_server.script = [("reject_field", "response_format", '{"answer": "no", "reason": "not red"}')]
    vlm = OpenAIVLM(settings(openai_server.url))
    verdict, call = vlm.verify_scene(image(), CHAIR)
    assert verdict.answer == "no" and call.ok
    verdict, call = vlm.verify_scene(image(), CHAIR)
    bodies = [r["body"] for r in openai_server.requests]
    assert "response_format" in bodies[0] and all("response_format" not in b for b in bodies[1:])
    assert len(bodies) == 3  # the second call went straight without it


def test_openai_retries_breaker_and_faults(openai_server):
    openai_server.script = [("status", 500, {"error": {"message": "engine dead"}})]
    clock = FakeClock()
    vlm = OpenAIVLM(settings(openai_server.url, max_retries=1, breaker_failures=2), clock=clock, sleep=lambda s: None)
    for _ in range(2):
        v, call = vlm.verify_scene(image(), CHAIR)
        assert v.answer == "unknown" and "500" in call.error
    assert len(openai_server.requests) == 4 and not vlm.available


@pytest.mark.parametrize(
    "step,needle",
    [
        (("garbage", "<html>oops</html>"), "not"),
        (("thinking", "hmm " * 100), "thinking"),
        (("ok", "I cannot assist with that."), "unreadable"),
        (("status", 404, {"error": {"message": "The model `x` does not exist."}}), "not found"),
        (("status", 401, {"error": {"message": "bad key"}}), "API key"),
    ],
)
def test_openai_faults_end_as_failed_calls(openai_server, step, needle):
    openai_server.script = [step]
    vlm = OpenAIVLM(settings(openai_server.url))
    v, call = vlm.verify_instance(image(64, 64), CHAIR)
    assert v.answer == "unknown" and not call.ok and needle in call.error, call.error


def test_openai_timeout(openai_server):
    openai_server.script = [("slow", 1.5, '{"answer": "yes", "reason": "late"}')]
    vlm = OpenAIVLM(settings(openai_server.url, timeout_s=0.3, max_retries=0))
    v, call = vlm.verify_scene(image(64, 64), CHAIR)
    assert v.answer == "unknown" and "timed out" in call.error


def test_base_url_and_factory_errors():
    assert base_url("http://h:8000") == "http://h:8000/v1"
    assert base_url("http://h:11434/v1/") == "http://h:11434/v1"
    with pytest.raises(ValueError, match="unknown VLM backend"):
        make_vlm("gpt")
    with pytest.raises(ValueError, match="unknown ollama setting"):
        make_vlm("ollama", urll="http://x")
    with pytest.raises(ValueError, match="timeout_s must be positive"):
        make_vlm("openai", timeout_s=0)
    vlm = make_vlm("ollama", url="http://127.0.0.1:1", model="qwen2.5vl:7b")
    assert vlm.name == "ollama" and vlm.coords == "pixels"


# --------------------------------------------------------------------------- sim vs real


def test_cerebrum_cannot_tell_the_simulated_vlm_from_ollama(ollama_server):
    """The simulated VLM's answers, served by a fake Ollama, parse to the same results."""
    from test_vlm_sim import SCENE_BOXES, frame, make_truth

    from navcore.sim.vlm import SimulatedVLM

    truth = make_truth()
    img = frame(truth, SCENE_BOXES, depth={k: 3.0 for k in SCENE_BOXES})
    sim = SimulatedVLM(truth, "default", seed=3)
    real = OllamaVLM(settings(ollama_server.url))
    profile = TargetProfile("chair", {"color": "red"})
    calls = [
        ("detect", (img, profile)),
        ("verify_scene", (img, profile)),
        ("verify_instance", (img[200:400, 60:160], profile)),
        ("propose_waypoint", (img, TargetProfile("bed"))),
        ("parse_goal", (Goal("text", text="the red wood chair next to the dining table in the kitchen"),)),
    ]
    for _ in range(5):
        for name, args in calls:
            got_sim, call_sim = getattr(sim, name)(*args)
            ollama_server.script = [("ok", call_sim.raw_text)]
            got_real, call_real = getattr(real, name)(*args)
            assert call_sim.ok and call_real.ok, (name, call_real.error)
            assert (call_sim.prompt_id, call_sim.prompt_version) == (call_real.prompt_id, call_real.prompt_version)
            assert type(got_sim) is type(got_real), name
            if name == "detect":
                assert [d.label for d in got_sim] == [d.label for d in got_real]
                for a, b in zip(got_sim, got_real, strict=True):
                    assert a.box == pytest.approx(b.box, abs=0.6) and a.score == b.score
            elif name == "propose_waypoint":
                assert (got_sim is None) == (got_real is None)
                assert got_sim is None or got_sim == pytest.approx(got_real, abs=0.6)
            elif name == "parse_goal":
                assert (got_sim.core, got_sim.attributes, got_sim.context, got_sim.room) == (
                    got_real.core, got_real.attributes, got_real.context, got_real.room)
            else:
                assert (got_sim.answer, got_sim.reason, got_sim.confidence) == (
                    got_real.answer, got_real.reason, got_real.confidence)


def test_a_failing_server_is_logged_once(ollama_server, caplog):
    ollama_server.script = [("status", 500, {"error": "out of memory"})]
    vlm = OllamaVLM(settings(ollama_server.url, max_retries=0, breaker_failures=10))
    with caplog.at_level("WARNING", logger="navcore.vlm"):
        for _ in range(4):
            assert vlm.verify_scene(image(64, 64), CHAIR)[1].error
    records = [r for r in caplog.records if r.name == "navcore.vlm"]
    assert len(records) == 1 and "out of memory" in records[0].getMessage()


def test_openai_other_400_keeps_response_format(openai_server):
    openai_server.script = [("status", 400, {"error": {"message": "image too large"}})]
    vlm = OpenAIVLM(settings(openai_server.url))
    v, call = vlm.verify_scene(image(64, 64), CHAIR)
    assert v.answer == "unknown" and "image too large" in call.error
    assert vlm.use_response_format  # the schema was not the problem
    assert len(openai_server.requests) == 2  # asked once more without it, then gave up


def test_breaker_half_open_lets_one_trial_through():
    from navcore.vlm.resilience import CircuitBreaker

    clock = FakeClock()
    b = CircuitBreaker(failures=2, cooldown_s=10.0, clock=clock)
    b.record_failure()
    assert b.state == "closed" and b.allow()
    b.record_failure()
    assert b.state == "open" and not b.allow()
    clock.t += 10.0
    assert b.state == "half_open"
    assert b.allow() and not b.allow()  # one trial at a time
    b.record_failure()  # the trial failed: open for another cooldown
    assert b.state == "open" and b.seconds_until_retry() == pytest.approx(10.0)
    clock.t += 10.0
    assert b.allow()
    b.record_success()
    assert b.state == "closed" and b.allow() and b.allow()


def test_a_bad_image_is_a_failed_call_not_a_crash(ollama_server):
    vlm = OllamaVLM(settings(ollama_server.url))
    dets, call = vlm.detect(np.zeros((48, 64), np.uint8), CHAIR)  # grey, not RGB
    assert dets == [] and "bad image" in call.error and not ollama_server.requests
    assert vlm.available
