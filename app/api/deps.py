"""Dependencies shared by the routers: the store, the runner, settings, the token check."""

from __future__ import annotations

import secrets
from typing import Annotated

from fastapi import Depends, Header, Request

from app.api.errors import ApiProblem
from app.settings import Settings
from missions.runner import MissionRunner
from missions.store import Store


def get_store(request: Request) -> Store:
    return request.app.state.store


def get_runner(request: Request) -> MissionRunner:
    return request.app.state.runner


def get_settings(request: Request) -> Settings:
    return request.app.state.settings


def require_token(
    request: Request, authorization: Annotated[str | None, Header(include_in_schema=False)] = None
) -> None:
    """When FSUNAV_API_TOKEN is set, mutating routes need ``Authorization: Bearer <token>``."""
    token = request.app.state.settings.api_token
    if not token:
        return
    scheme, _, given = (authorization or "").partition(" ")
    if scheme.lower() != "bearer" or not secrets.compare_digest(given.strip().encode(), token.encode()):
        raise ApiProblem(401, "this route needs the API token: send 'Authorization: Bearer <FSUNAV_API_TOKEN>'")


StoreDep = Annotated[Store, Depends(get_store)]
RunnerDep = Annotated[MissionRunner, Depends(get_runner)]
SettingsDep = Annotated[Settings, Depends(get_settings)]
Auth = Depends(require_token)
