"""``fsunav vlm check``: send one real detection request to a VLM server and report.

Prints the latency and the parsed answer, or one line saying why it failed
(server down, wrong URL, model not pulled, unreadable answer).
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np
import typer

from app.commands._common import fail, info

app = typer.Typer(no_args_is_help=True)

TEST_HOUSE_SEED = 3  # a generated house whose views show several pieces of furniture


def builtin_test_image() -> tuple[np.ndarray, str]:
    """A 640x480 view rendered by our simulator, and the category of its largest object."""
    from navcore.embodiment import PRESETS
    from navcore.sim.generate import generate_house
    from navcore.sim.world import World
    from navcore.types import Pose2D

    world = World(generate_house(TEST_HOUSE_SEED), PRESETS["habitat"], Pose2D(0, 0, 0), seed=0)
    rng = np.random.default_rng(0)
    best: tuple[int, np.ndarray, str] | None = None
    for _ in range(8):
        x, y = world.sample_navigable(rng)
        res = world.render(Pose2D(x, y, float(rng.uniform(-math.pi, math.pi))), register=False)
        counts = np.bincount(res.instance_ids.ravel())
        counts[0] = 0
        if counts.max() > (best[0] if best else 0):
            best = (int(counts.max()), res.rgb, world.scene.object(int(counts.argmax())).category)
    if best is None:
        raise RuntimeError("the test house rendered no objects")
    return best[1], best[2]


def _load_image(path: Path) -> np.ndarray:
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"))
    except FileNotFoundError:
        fail(f"{path}: no such file")
    except (UnidentifiedImageError, OSError) as exc:
        fail(f"{path}: not a readable image ({exc})")


@app.command("check")
def check(
    backend: str = typer.Option("ollama", help="ollama | openai"),
    url: str = typer.Option(None, help="server URL (default: http://127.0.0.1:11434 for Ollama, "
                                       "http://127.0.0.1:8000/v1 for OpenAI-compatible)"),
    model: str = typer.Option(None, help="model name (default: qwen3-vl:32b / Qwen/Qwen3-VL-32B-Instruct)"),
    api_key: str = typer.Option(None, help="API key for OpenAI-compatible servers (default: $OPENAI_API_KEY)"),
    image: Path = typer.Option(None, help="an RGB image to use instead of the built-in test view"),
    target: str = typer.Option(None, help="what to detect (default: the largest object of the test view)"),
    timeout: float = typer.Option(60.0, help="seconds to wait for the answer"),
    coords: str = typer.Option(None, help="box convention of the model: rel1000 | pixels | unit "
                                          "(default: from the model name)"),
    json_out: bool = typer.Option(False, "--json", help="print the result as JSON"),
) -> None:
    """Send one detection request to a real VLM server and print latency and answer."""
    from navcore.types import TargetProfile
    from navcore.vlm.factory import make_vlm

    # the failure is reported below as one line; the library's warning would repeat it
    logging.getLogger("navcore.vlm").setLevel(logging.ERROR)
    b = backend.strip().lower()
    if b not in ("ollama", "openai"):
        fail(f"unknown backend {backend!r}: use ollama or openai")
    if url is not None and not url.startswith(("http://", "https://")):
        fail(f"--url {url!r} must start with http:// or https://")
    try:
        # one retry: a check should answer quickly when the server is down
        vlm = make_vlm(b, url=url, model=model, api_key=api_key, timeout_s=timeout, coords=coords, max_retries=1)
    except ValueError as exc:
        fail(str(exc))
    if image is not None:
        frame = _load_image(image)
        what = target or "object"
        source = str(image)
    else:
        info("rendering the built-in test view ...")
        frame, largest = builtin_test_image()
        what = target or largest.replace("_", " ")
        source = f"built-in test view (house seed {TEST_HOUSE_SEED})"
    h, w = frame.shape[:2]
    info(f"asking {vlm.name} model {vlm.model!r} at {vlm.url} to find '{what}' in {source} ({w}x{h}) ...")
    dets, call = vlm.detect(frame, TargetProfile(core=what))
    vlm.close()
    report = {
        "backend": call.backend, "model": call.model, "url": vlm.url, "ok": call.ok, "error": call.error,
        "latency_s": round(call.latency_s, 3), "tokens_in": call.tokens_in, "tokens_out": call.tokens_out,
        "coords": vlm.coords, "target": what, "image": [w, h],
        "detections": [{"label": d.label, "box": [round(v, 1) for v in d.box], "score": d.score} for d in dets],
        "raw_text": call.raw_text[:2000],
    }
    if json_out:
        print(json.dumps(report, indent=1))
    if not call.ok:
        fail(f"{vlm.name} check failed after {call.latency_s:.1f} s: {call.error}", code=1)
    if not json_out:
        print(f"ok: {vlm.name} {vlm.model} answered in {call.latency_s:.2f} s "
              f"(tokens in/out: {call.tokens_in}/{call.tokens_out}, coords: {vlm.coords})")
        print(f"{len(dets)} detection(s) of '{what}' in {w}x{h} pixels:")
        for d in dets:
            x1, y1, x2, y2 = d.box
            print(f"  {d.label:<20} ({x1:.1f}, {y1:.1f}, {x2:.1f}, {y2:.1f})  score {d.score:.2f}")
        if not dets:
            print("  (none: the request worked, but the model saw no such object)")
