"""`fsunav vlm check` against a fake Ollama server on loopback, a dead port, and bad input."""

from __future__ import annotations

import json
import socket
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from app.cli import cli

runner = CliRunner()


@pytest.fixture
def fake_ollama():
    """Answers /api/chat with one chair box; 404 for an unknown model, like Ollama."""
    seen: list[dict] = []

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):
            pass

        def do_POST(self):
            body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
            seen.append(body)
            if body["model"] != "qwen3-vl:32b":
                code, out = 404, {"error": f'model "{body["model"]}" not found, try pulling it first'}
            else:
                content = '{"detections": [{"label": "chair", "bbox_2d": [100, 200, 300, 600], "score": 0.9}]}'
                code, out = 200, {"model": body["model"], "message": {"role": "assistant", "content": content},
                                  "done": True, "prompt_eval_count": 300, "eval_count": 30}
            data = json.dumps(out).encode()
            self.send_response(code)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    t = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    t.start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}", seen
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture
def png(tmp_path):
    p = tmp_path / "view.png"
    Image.fromarray(np.full((480, 640, 3), 120, np.uint8)).save(p)
    return p


def test_check_prints_latency_and_boxes(fake_ollama, png):
    url, seen = fake_ollama
    r = runner.invoke(cli, ["vlm", "check", "--backend", "ollama", "--url", url, "--model", "qwen3-vl:32b",
                            "--image", str(png), "--target", "chair"])
    assert r.exit_code == 0, r.output
    assert "answered in" in r.stdout and "tokens in/out: 300/30" in r.stdout
    assert "chair" in r.stdout and "(64.0, 96.0, 192.0, 288.0)" in r.stdout  # 0-1000 -> 640x480 pixels
    assert seen[0]["format"]["required"] == ["detections"]


def test_check_with_the_builtin_view(fake_ollama):
    url, seen = fake_ollama
    r = runner.invoke(cli, ["vlm", "check", "--url", url, "--json"])
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["ok"] and report["image"] == [640, 480] and report["detections"]
    assert len(seen[0]["messages"][0]["images"]) == 1


def test_model_not_pulled_is_one_clear_line(fake_ollama, png):
    url, _ = fake_ollama
    r = runner.invoke(cli, ["vlm", "check", "--url", url, "--model", "llava:7b", "--image", str(png)])
    assert r.exit_code == 1
    assert "ollama pull llava:7b" in r.stderr and "Traceback" not in r.output
    assert len([ln for ln in r.stderr.splitlines() if ln.startswith("error:")]) == 1


def test_server_down_is_one_clear_line(png):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = runner.invoke(cli, ["vlm", "check", "--backend", "openai", "--url", f"http://127.0.0.1:{port}",
                            "--image", str(png)])
    assert r.exit_code == 1 and "cannot connect" in r.stderr and "Traceback" not in r.output


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--backend", "gemini"], "unknown backend"),
        (["--url", "localhost:11434"], "must start with http"),
        (["--image", "/nonexistent/x.png"], "no such file"),
        (["--coords", "percent"], "coordinate convention"),
        (["--timeout", "0"], "timeout_s must be positive"),
    ],
)
def test_bad_input(args, needle):
    r = runner.invoke(cli, ["vlm", "check", *args])
    assert r.exit_code == 2 and needle in r.stderr and "Traceback" not in r.output
