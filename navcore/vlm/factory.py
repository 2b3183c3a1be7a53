"""``make_vlm(backend, **settings)``: one entry point for every VLM backend.

- ``sim``: the simulated VLM; needs ``truth`` (a :class:`GroundTruth`), takes
  ``preset`` (name or :class:`SimVLMConfig`), ``seed``, ``real_time``.
- ``ollama`` / ``openai``: remote servers; any field of :class:`RemoteSettings`
  (``url``, ``model``, ``api_key``, ``timeout_s``, ``max_side``, ``coords``...).

Unknown backends or settings raise ``ValueError`` with a sentence that lists
the valid ones (the CLI prints it as a one-line error).
"""

from __future__ import annotations

import dataclasses
from typing import Any

from navcore.vlm.base import VLM
from navcore.vlm.parse import COORDS
from navcore.vlm.resilience import RemoteSettings

BACKENDS = ("sim", "ollama", "openai")
DEFAULT_MODELS = {"ollama": "qwen3-vl:32b", "openai": "Qwen/Qwen3-VL-32B-Instruct"}  # the paper's model


def remote_settings(backend: str, **settings: Any) -> RemoteSettings:
    fields = {f.name for f in dataclasses.fields(RemoteSettings)}
    unknown = sorted(set(settings) - fields)
    if unknown:
        raise ValueError(f"unknown {backend} setting(s) {', '.join(unknown)}; known: {', '.join(sorted(fields))}")
    values = {k: v for k, v in settings.items() if v is not None}
    if backend == "ollama":
        from navcore.vlm.ollama import DEFAULT_URL
    else:
        from navcore.vlm.openai import DEFAULT_URL
    values.setdefault("url", DEFAULT_URL)
    values.setdefault("model", DEFAULT_MODELS[backend])
    if values.get("coords") not in (None, *COORDS):
        raise ValueError(f"unknown coordinate convention {values['coords']!r}; use one of {', '.join(COORDS)}")
    for name in ("timeout_s", "max_side", "max_concurrency"):
        if name in values and not values[name] > 0:
            raise ValueError(f"{name} must be positive (got {values[name]})")
    return RemoteSettings(**values)


def make_vlm(backend: str, **settings: Any) -> VLM:
    """Build a VLM backend by name. See the module docstring for the settings."""
    b = (backend or "").strip().lower()
    if b == "sim":
        from navcore.sim.vlm import SimulatedVLM

        truth = settings.pop("truth", None)
        if truth is None:
            raise ValueError("the simulated VLM needs the world's ground truth (truth=world.truth)")
        allowed = {"preset", "seed", "real_time"}
        unknown = sorted(set(settings) - allowed)
        if unknown:
            raise ValueError(f"unknown sim setting(s) {', '.join(unknown)}; known: {', '.join(sorted(allowed))}")
        return SimulatedVLM(truth, **settings)
    if b in ("ollama", "openai"):
        rs = remote_settings(b, **settings)
        if b == "ollama":
            from navcore.vlm.ollama import OllamaVLM

            return OllamaVLM(rs)
        from navcore.vlm.openai import OpenAIVLM

        return OpenAIVLM(rs)
    raise ValueError(f"unknown VLM backend {backend!r}; use one of {', '.join(BACKENDS)}")
