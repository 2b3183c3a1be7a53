"""The six VLM calls over any chat-style server, with the resilience around them.

:class:`RemoteVLM` renders the prompt, prepares the images, sends through a
backend's ``_send`` (Ollama or OpenAI-compatible, one file each), retries,
keeps the circuit breaker, parses the answer, and turns every failure into a
``VLMCall`` with ``error`` set and a safe result. Nothing here raises for a
server or model fault; a bad *goal* raises :class:`GoalError` (the user's
mistake, reported before a mission starts).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from navcore.types import (
    Detection,
    Goal,
    GoalError,
    Relation,
    SemanticNode,
    TargetProfile,
    Verdict,
    VLMCall,
)
from navcore.vlm import prompts
from navcore.vlm.answers import parse_profile, parse_relations, parse_verdict
from navcore.vlm.parse import ParseError, coords_for_model, parse_detections, parse_point
from navcore.vlm.resilience import (
    BackendError,
    CircuitBreaker,
    PreparedImage,
    RemoteSettings,
    TransientError,
    backoff_delays,
    prepare_image,
)

log = logging.getLogger("navcore.vlm")

T = TypeVar("T")

MAX_GOAL_TEXT = 500  # characters; longer is a paste accident, not a goal description


@dataclass
class RawAnswer:
    """What a server answered: the content text, any thinking text, token counts."""

    content: str
    thinking: str = ""
    tokens_in: int | None = None
    tokens_out: int | None = None


def check_text_goal(text: str) -> str:
    """Reject text goals no model can act on (empty, no letters, absurdly long)."""
    t = " ".join((text or "").split())
    if not t:
        raise GoalError("a text goal needs a non-empty description")
    if not any(ch.isalpha() for ch in t):
        raise GoalError(f"the text goal {t!r} names no object (no words in it)")
    if len(t) > MAX_GOAL_TEXT:
        raise GoalError(f"the text goal is {len(t)} characters; describe the object in at most {MAX_GOAL_TEXT}")
    return t


def category_profile(category: str) -> TargetProfile:
    """A category goal needs no model: the category is the core."""
    core = " ".join(category.strip().lower().split())
    return TargetProfile(core=core, description=core)


class RemoteVLM:
    """Base of the real backends. Subclasses implement ``_send`` (and ``close``)."""

    name = "remote"

    def __init__(
        self,
        settings: RemoteSettings,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not settings.url:
            raise ValueError(f"the {self.name} backend needs a server URL")
        if not settings.model:
            raise ValueError(f"the {self.name} backend needs a model name")
        self.settings = settings
        self.model = settings.model
        self.coords = settings.coords or coords_for_model(settings.model)
        self.breaker = CircuitBreaker(settings.breaker_failures, settings.breaker_cooldown_s, clock)
        self._sem = threading.BoundedSemaphore(max(1, settings.max_concurrency))
        self._sleep = sleep
        self._logged: set[str] = set()
        self._log_lock = threading.Lock()

    # ---------------------------------------------------------------- plumbing
    @property
    def available(self) -> bool:
        """False while the circuit breaker is open after repeated failures."""
        return not self.breaker.is_open

    def _send(self, prompt: prompts.Prompt, images: list[PreparedImage]) -> RawAnswer:
        raise NotImplementedError

    def close(self) -> None:
        """Release connections. Safe to call twice."""

    def _log_once(self, message: str) -> None:
        key = message[:120]
        with self._log_lock:
            if key in self._logged:
                return
            self._logged.add(key)
        log.warning("%s VLM (%s): %s", self.name, self.model, message)

    def _prepare(self, image: np.ndarray) -> PreparedImage:
        multiple = self.settings.pixel_multiple if self.coords == "pixels" else None
        return prepare_image(image, self.settings.max_side, self.settings.jpeg_quality, multiple)

    def _send_with_retries(self, prompt: prompts.Prompt, images: list[PreparedImage]) -> RawAnswer:
        delays = backoff_delays(self.settings)
        while True:
            try:
                return self._send(prompt, images)
            except TransientError:
                delay = next(delays, None)
                if delay is None:
                    raise
                self._sleep(delay)

    def _run(
        self,
        prompt: prompts.Prompt,
        images: list[np.ndarray],
        parse: Callable[[str, list[PreparedImage]], T],
        safe: Callable[[str], T],
    ) -> tuple[T, VLMCall]:
        call = VLMCall(backend=self.name, model=self.model, prompt_id=prompt.prompt_id,
                       prompt_version=prompt.version, started_at=time.time())
        t0 = time.monotonic()

        def failed(reason: str) -> tuple[T, VLMCall]:
            call.error = reason
            call.latency_s = time.monotonic() - t0
            self._log_once(reason)
            return safe(reason), call

        def refused() -> tuple[T, VLMCall]:
            wait = self.breaker.seconds_until_retry()
            return failed(f"backend unavailable: circuit breaker open after {self.breaker.failures} "
                          f"failed calls (next try in {wait:.0f} s)")

        if self.breaker.is_open:
            return refused()  # before any image work: an open breaker must cost nothing
        try:
            prepared = [self._prepare(img) for img in images]
        except ValueError as exc:
            return failed(f"bad image for {prompt.prompt_id}: {exc}")
        if not self.breaker.allow():  # half-open: only one trial call at a time
            return refused()
        with self._sem:
            try:
                answer = self._send_with_retries(prompt, prepared)
            except (TransientError, BackendError) as exc:
                self.breaker.record_failure()
                return failed(str(exc))
            except Exception as exc:  # a client-library surprise must not end a mission
                self.breaker.record_failure()
                return failed(f"unexpected {type(exc).__name__}: {exc}")
        self.breaker.record_success()
        call.latency_s = time.monotonic() - t0
        call.raw_text = answer.content
        call.tokens_in, call.tokens_out = answer.tokens_in, answer.tokens_out
        if not answer.content.strip():
            if answer.thinking.strip():
                return failed(f"the model returned only thinking text ({len(answer.thinking)} chars) and an "
                              "empty answer (a reasoning model, or a build that ignores think=false)")
            return failed("the model returned an empty answer")
        try:
            return parse(answer.content, prepared), call
        except ParseError as exc:
            return failed(f"unreadable {prompt.prompt_id} answer: {exc}")

    def _model_size(self, prepared: list[PreparedImage]) -> tuple[int, int] | None:
        return prepared[0].sent_size if self.coords == "pixels" and prepared else None

    # ---------------------------------------------------------------- the protocol
    def parse_goal(self, goal: Goal) -> tuple[TargetProfile, VLMCall]:
        goal.validate()
        if goal.kind == "category":
            profile = category_profile(goal.category or "")
            prompt = prompts.goal_category_prompt(profile.core)
            call = VLMCall(self.name, self.model, prompt.prompt_id, prompt.version, started_at=time.time(),
                           raw_text=f'{{"core": "{profile.core}", "attributes": {{}}, "context": []}}')
            return profile, call
        if goal.kind == "text":
            text = check_text_goal(goal.text or "")

            def parse_text(t: str, _: list[PreparedImage]) -> TargetProfile:
                p = parse_profile(t)
                p.description = text
                return p

            return self._run(prompts.goal_text_prompt(text), [], parse_text,
                             lambda _: TargetProfile(core=text.lower(), description=text))

        def parse_image(t: str, _: list[PreparedImage]) -> TargetProfile:
            p = parse_profile(t)
            p.description = "reference image: " + p.summary()
            return p

        return self._run(prompts.goal_image_prompt(), [goal.image], parse_image,
                         lambda _: TargetProfile(core="object", description="reference image (unread)"))

    def detect(self, image: np.ndarray, profile: TargetProfile) -> tuple[list[Detection], VLMCall]:
        h, w = image.shape[:2]
        return self._run(
            prompts.detect_prompt(profile, self.coords), [image],
            lambda t, prep: parse_detections(t, w, h, self.coords, self._model_size(prep)),
            lambda _: [],
        )

    def verify_scene(self, image: np.ndarray, profile: TargetProfile) -> tuple[Verdict, VLMCall]:
        return self._run(prompts.verify_scene_prompt(profile), [image], lambda t, _: parse_verdict(t),
                         lambda reason: Verdict("unknown", 0.0, reason))

    def verify_instance(
        self, crop: np.ndarray, profile: TargetProfile, goal_image: np.ndarray | None = None
    ) -> tuple[Verdict, VLMCall]:
        images = [crop] if goal_image is None else [crop, goal_image]
        return self._run(prompts.verify_instance_prompt(profile, goal_image is not None), images,
                         lambda t, _: parse_verdict(t), lambda reason: Verdict("unknown", 0.0, reason))

    def propose_waypoint(
        self, image: np.ndarray, profile: TargetProfile
    ) -> tuple[tuple[float, float] | None, VLMCall]:
        h, w = image.shape[:2]
        return self._run(
            prompts.waypoint_prompt(profile, self.coords), [image],
            lambda t, prep: parse_point(t, w, h, self.coords, self._model_size(prep)),
            lambda _: None,
        )

    def relations(
        self, image: np.ndarray, nodes: list[tuple[SemanticNode, tuple[float, float, float, float]]]
    ) -> tuple[list[Relation], VLMCall]:
        if len(nodes) < 2:
            # One node has no relations; asking would only cost latency.
            return [], VLMCall(self.name, self.model, "relations", prompts.PROMPT_VERSION,
                               started_at=time.time(), raw_text='{"relations": []}')
        h, w = image.shape[:2]
        sent_w, sent_h = self._prepare(image).sent_size if self.coords == "pixels" else (w, h)
        boxes = [to_model_box(box, w, h, self.coords, (sent_w, sent_h)) for _, box in nodes]
        ids = [n.node_id for n, _ in nodes]
        prompt = prompts.relations_prompt([n.label for n, _ in nodes], boxes, self.coords)
        return self._run(prompt, [image], lambda t, _: parse_relations(t, ids), lambda _: [])


def to_model_box(box: tuple[float, float, float, float], width: int, height: int, coords: str,
                 model_size: tuple[int, int]) -> tuple[float, float, float, float]:
    """A pixel box of the caller's frame -> the model's coordinate convention."""
    if coords == "rel1000":
        sx, sy = 1000.0 / width, 1000.0 / height
    elif coords == "unit":
        sx, sy = 1.0 / width, 1.0 / height
    else:
        sx, sy = model_size[0] / width, model_size[1] / height
    x1, y1, x2, y2 = box
    return (x1 * sx, y1 * sy, x2 * sx, y2 * sy)


def describe_failure(call: VLMCall) -> str:
    """One line for logs and the CLI."""
    return f"{call.backend}/{call.model} {call.prompt_id}: {call.error}" if call.error else "ok"

