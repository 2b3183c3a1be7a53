"""The FastAPI app factory. The lifespan opens the store (running migrations),
marks missions the last server left running as ``interrupted``, starts the
viser scenes and the mission runner, and stops them in reverse order."""

from __future__ import annotations

import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import APIRouter, FastAPI
from fastapi.staticfiles import StaticFiles

from app.api import errors, goal_images, missions, pages, stream, system
from app.api.limits import BodyLimit
from app.api.pages import ASSETS
from app.settings import Settings
from missions.runner import MissionRunner, RunnerConfig, navigator_available
from missions.store import Store


def effective_source(settings: Settings) -> str:
    if settings.source == "sim" and not navigator_available():
        print("warning: navcore.simrun is not available; missions run on the scripted demo source "
              "(they say source=scripted)", file=sys.stderr)
        return "scripted"
    return settings.source


def create_app(settings: Settings | None = None, announce: bool = False) -> FastAPI:
    """The console app; ``announce`` prints its URLs once it is up (for ``fsunav serve``)."""
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        settings.data_dir.mkdir(parents=True, exist_ok=True)
        store = Store(settings.data_dir)
        interrupted = store.recover_after_crash()
        if interrupted:
            print(f"marked {len(interrupted)} mission(s) interrupted: {', '.join(interrupted)}", file=sys.stderr)
        live = None
        if settings.live:
            from app.live import LiveScenes

            live = LiveScenes(settings.host, settings.viser_port, settings.replay_viser_port, settings.data_dir)
        runner = MissionRunner(
            store,
            RunnerConfig(source=app.state.source, realtime=settings.realtime, scripted_step_s=settings.scripted_step_s,
                         vlm=settings.vlm, vlm_preset=settings.vlm_preset, vlm_model=settings.vlm_model,
                         vlm_url=settings.vlm_url, vlm_api_key=settings.vlm_api_key),
            observers=[live.live] if live else [],
        )
        app.state.store, app.state.runner, app.state.live = store, runner, live
        runner.start()
        if announce:
            shown = "localhost" if settings.host in ("127.0.0.1", "0.0.0.0") else settings.host
            print(f"FSUNav console: http://{shown}:{settings.port}/   (API /api/v1, docs /docs)", file=sys.stderr)
            if live is not None:
                print(f"3-D scene: http://{shown}:{live.live_port}/   replay: http://{shown}:{live.replay_port}/",
                      file=sys.stderr)
            print(f"data: {settings.data_dir.resolve()} · missions run on: {app.state.source}", file=sys.stderr)
        try:
            yield
        finally:
            runner.shutdown()
            if live is not None:
                live.stop()
            store.close()

    app = FastAPI(
        title="FSUNav mission console",
        version="1.0",
        description="Submit text, image or category goals to the robot, watch them run, review past missions.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.source = effective_source(settings)
    errors.install(app)
    app.add_middleware(BodyLimit)
    api = APIRouter(prefix="/api/v1")
    api.include_router(missions.router)
    api.include_router(stream.router)
    api.include_router(goal_images.router)
    api.include_router(system.router)
    app.include_router(api)
    app.include_router(pages.router)
    app.mount("/static", StaticFiles(directory=ASSETS), name="static")
    return app
