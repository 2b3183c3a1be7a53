"""fsunav serve: the mission console (FastAPI + viser + the mission runner)."""

from __future__ import annotations

import socket
from pathlib import Path
from typing import Annotated

import typer
from pydantic import ValidationError

from app.commands._common import fail


def _port_free(host: str, port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def serve_command(
    host: Annotated[str | None, typer.Option(help="bind address (127.0.0.1 unless you mean to expose it)")] = None,
    port: Annotated[int | None, typer.Option(help="HTTP port of the console and API")] = None,
    viser_port: Annotated[int | None, typer.Option(help="port of the 3-D scene (the next free one if busy)")] = None,
    data: Annotated[Path | None, typer.Option(help="data directory (fsunav.db and blobs)")] = None,
    vlm: Annotated[str | None, typer.Option(help="sim | ollama | openai")] = None,
    vlm_model: Annotated[str | None, typer.Option(help="model name for ollama/openai, e.g. qwen3-vl:32b")] = None,
    vlm_url: Annotated[str | None, typer.Option(help="server URL for ollama/openai")] = None,
    vlm_preset: Annotated[str | None, typer.Option(help="simulated VLM preset: perfect | default | hard")] = None,
    robot: Annotated[str | None, typer.Option(help="habitat | go2 | g1 | wheeled | LxW in metres, optionally :field=value,..., or a body .json")] = None,
    planner: Annotated[str | None, typer.Option(help="fmm | drl")] = None,
    source: Annotated[str | None, typer.Option(help="sim (embedded simulator) | scripted (demo events)")] = None,
    max_steps: Annotated[int | None, typer.Option(help="default step limit per mission")] = None,
) -> None:
    """Start the mission console (flags override FSUNAV_* environment variables)."""
    from app.settings import Settings
    from navcore.embodiment import EmbodimentError, parse_body

    given = dict(host=host, port=port, viser_port=viser_port, data_dir=data, vlm=vlm, vlm_model=vlm_model,
                 vlm_url=vlm_url, vlm_preset=vlm_preset, robot=robot, planner=planner, source=source,
                 max_steps=max_steps)
    try:
        settings = Settings(**{k: v for k, v in given.items() if v is not None})
    except ValidationError as exc:
        e = exc.errors()[0]
        fail(f"bad setting {'.'.join(str(x) for x in e['loc'])}: {e['msg']}")
    try:
        parse_body(settings.robot)
    except EmbodimentError as exc:
        fail(str(exc))
    if settings.port and not _port_free(settings.host, settings.port):
        fail(f"port {settings.port} on {settings.host} is in use; pick another with --port")
    try:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        fail(f"cannot use data directory {settings.data_dir}: {exc.strerror}")

    import uvicorn

    from app.main import create_app

    app = create_app(settings, announce=True)
    uvicorn.run(app, host=settings.host, port=settings.port, log_level="warning")
