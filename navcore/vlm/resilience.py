"""What keeps a remote VLM from taking a mission down: retries with exponential
backoff, a circuit breaker, a concurrency limit, and image downscaling.

Shared by the Ollama and OpenAI-compatible backends (``navcore/vlm/client.py``).
"""

from __future__ import annotations

import io
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from PIL import Image


class TransientError(Exception):
    """A failure worth retrying: timeout, connection refused, HTTP 5xx."""


class BackendError(Exception):
    """A failure that a retry will not fix: model not found, bad URL, 4xx, non-JSON body."""


@dataclass(frozen=True)
class RemoteSettings:
    """Settings of a remote VLM backend. Defaults and where they came from."""

    url: str = ""
    model: str = ""
    api_key: str | None = None  # OpenAI-compatible servers; None -> $OPENAI_API_KEY at call time, else "EMPTY"
    # Box convention of the model's answers (see parse.py); None: from the model name.
    coords: str | None = None
    # The paper serves Qwen3-VL-32B on two RTX 4090: 1-3 s per call when warm;
    # 60 s leaves room for a long answer without hanging a mission for minutes.
    timeout_s: float = 60.0
    # Two retries with 0.5 s, 1 s waits ride out a server restart or a brief
    # overload without doubling a step's latency in the common case.
    max_retries: int = 2
    backoff_base_s: float = 0.5
    backoff_max_s: float = 8.0
    # Three consecutive failed calls open the breaker; after 30 s one trial
    # call is let through (half-open). A dead server then costs one timeout per
    # 30 s instead of one per VLM query.
    breaker_failures: int = 3
    breaker_cooldown_s: float = 30.0
    # Ollama serves one request per model at a time by default
    # (OLLAMA_NUM_PARALLEL=1); two in flight keeps it busy without queueing deep.
    max_concurrency: int = 2
    # Qwen3-VL tokenises 32x32 patches: a 1024 px side is ~1000 visual tokens,
    # enough for room-scale detection; 640x480 frames pass unscaled.
    max_side: int = 1024
    # Qwen2.5-VL answers in pixels of a frame whose sides are multiples of 28;
    # sending exactly such a frame makes "the frame the model saw" known.
    pixel_multiple: int = 28
    jpeg_quality: int = 90  # visually lossless for detection; ~4x smaller than PNG
    temperature: float = 0.0  # deterministic answers, as the paper's evaluation
    seed: int = 0
    max_tokens: int = 1024  # a 30-box detection answer is ~700 tokens
    keep_alive: str = "30m"  # Ollama: keep the model loaded between calls of a mission
    think: bool = False  # thinking models: off, the answers must be JSON


def backoff_delays(settings: RemoteSettings) -> Iterator[float]:
    """Waits before each retry: base, 2*base, 4*base ... capped at ``backoff_max_s``."""
    for k in range(settings.max_retries):
        yield min(settings.backoff_max_s, settings.backoff_base_s * (2.0**k))


class CircuitBreaker:
    """Opens after ``failures`` consecutive failures; half-open after ``cooldown_s``.

    While open, calls are refused without touching the server. In half-open
    state one trial call goes through: success closes the breaker, failure
    opens it again for another cooldown.
    """

    def __init__(self, failures: int, cooldown_s: float, clock: Callable[[], float] = time.monotonic) -> None:
        self.failures = max(1, failures)
        self.cooldown_s = cooldown_s
        self._clock = clock
        self._count = 0
        self._opened_at: float | None = None
        self._trial_in_flight = False
        self._lock = threading.Lock()

    @property
    def state(self) -> str:
        with self._lock:
            return self._state()

    def _state(self) -> str:
        if self._opened_at is None:
            return "closed"
        if self._clock() - self._opened_at >= self.cooldown_s:
            return "half_open"
        return "open"

    @property
    def is_open(self) -> bool:
        return self.state == "open"

    def allow(self) -> bool:
        """May a call go out now? In half-open state only one trial at a time."""
        with self._lock:
            st = self._state()
            if st == "closed":
                return True
            if st == "half_open" and not self._trial_in_flight:
                self._trial_in_flight = True
                return True
            return False

    def record_success(self) -> None:
        with self._lock:
            self._count = 0
            self._opened_at = None
            self._trial_in_flight = False

    def record_failure(self) -> None:
        with self._lock:
            self._count += 1
            if self._trial_in_flight or self._count >= self.failures:
                self._opened_at = self._clock()
            self._trial_in_flight = False

    def seconds_until_retry(self) -> float:
        with self._lock:
            if self._opened_at is None:
                return 0.0
            return max(0.0, self.cooldown_s - (self._clock() - self._opened_at))


@dataclass(frozen=True)
class PreparedImage:
    """An image as sent: JPEG bytes and the size the model sees."""

    jpeg: bytes
    sent_size: tuple[int, int]  # (w, h) of the sent frame
    original_size: tuple[int, int]  # (w, h) of the caller's frame


def _round_multiple(x: float, m: int) -> int:
    return max(m, int(round(x / m)) * m)


def prepare_image(image: np.ndarray, max_side: int, quality: int = 90, multiple: int | None = None) -> PreparedImage:
    """Downscale so the longer side is at most ``max_side`` and encode as JPEG.

    ``multiple``: also round both sides to a multiple of it (for models that
    answer in pixels of such a frame, Qwen2.5-VL: 28).
    """
    if not isinstance(image, np.ndarray) or image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an RGB image (H, W, 3), got shape {getattr(image, 'shape', None)}")
    h, w = image.shape[:2]
    scale = min(1.0, max_side / float(max(h, w))) if max_side > 0 else 1.0
    nw, nh = max(1, int(round(w * scale))), max(1, int(round(h * scale)))
    if multiple:
        nw, nh = _round_multiple(nw, multiple), _round_multiple(nh, multiple)
    pil = Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8))
    if (nw, nh) != (w, h):
        pil = pil.resize((nw, nh), Image.Resampling.BILINEAR)
    buf = io.BytesIO()
    pil.save(buf, format="JPEG", quality=quality)
    return PreparedImage(buf.getvalue(), (nw, nh), (w, h))

