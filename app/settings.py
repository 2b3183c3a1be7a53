"""Console configuration: command line flags and ``FSUNAV_*`` environment variables.

``fsunav serve --port 9000`` and ``FSUNAV_PORT=9000 fsunav serve`` mean the
same; flags win over the environment.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="FSUNAV_", extra="ignore")

    # Loopback by default: the console drives a robot, so exposing it is an
    # explicit decision (--host 0.0.0.0), never an accident.
    host: str = "127.0.0.1"
    port: int = Field(8000, ge=0, le=65535)
    # viser needs its own port (it cannot mount on an ASGI app) and silently
    # takes the next free one when this is busy; the real port is read back.
    viser_port: int = Field(8080, ge=0, le=65535)
    # The review page replays into a second viser scene so it never disturbs
    # the live one; 0 = the first free port after the live viser port.
    replay_viser_port: int = Field(0, ge=0, le=65535)
    live: bool = True  # start the viser scenes (tests of the API alone turn it off)
    data_dir: Path = Path("fsunav-data")

    # What a mission runs on. "sim" = navcore.simrun.SimMission (the embedded
    # simulator); "scripted" = missions.scripted, a fake mission with exact
    # timing used by tests and demos.
    source: Literal["sim", "scripted"] = "sim"
    robot: str = "habitat"
    planner: Literal["fmm", "drl"] = "fmm"
    vlm: Literal["sim", "ollama", "openai"] = "sim"
    vlm_preset: str = "default"
    vlm_model: str | None = None
    vlm_url: str | None = None  # unset: the backend's default (Ollama on localhost:11434, ...)
    vlm_api_key: str | None = None  # for OpenAI-compatible servers that want one
    # 500 steps: the paper's (and Habitat's) ObjectNav step limit.
    max_steps: int = Field(500, ge=1, le=5000)
    # Operators watch missions in real time (VLM latency is waited for, the
    # robot moves at its speed); benchmarks run as fast as they can.
    realtime: bool = True
    # Seconds a scripted mission waits per step (only for source=scripted).
    scripted_step_s: float = Field(0.05, ge=0.0, le=5.0)
    api_token: str | None = None

    @property
    def db_path(self) -> Path:
        return self.data_dir / "fsunav.db"
