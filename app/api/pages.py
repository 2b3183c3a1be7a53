"""The console's pages: plain HTML from frontend_assets/ (no build step)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from fastapi import APIRouter
from fastapi import Path as PathParam
from fastapi.responses import HTMLResponse

ASSETS = Path(__file__).resolve().parents[2] / "frontend_assets"

router = APIRouter(include_in_schema=False)


def _page(name: str) -> HTMLResponse:
    return HTMLResponse((ASSETS / name).read_text(encoding="utf-8"), headers={"Cache-Control": "no-cache"})


@router.get("/", response_class=HTMLResponse)
def console() -> HTMLResponse:
    return _page("index.html")


@router.get("/missions", response_class=HTMLResponse)
def history() -> HTMLResponse:
    return _page("history.html")


@router.get("/missions/{mission_id}", response_class=HTMLResponse)
def review(mission_id: Annotated[str, PathParam(max_length=64)]) -> HTMLResponse:
    return _page("review.html")
