"""The OpenAI-compatible backend (vLLM, llama.cpp server, LM Studio, Ollama's ``/v1``).

Through the official ``openai`` client: ``chat.completions`` with image parts
as ``data:image/jpeg;base64,...`` URIs and ``response_format`` set to the
answer's JSON schema. Servers that reject ``response_format`` (HTTP 400/422)
are asked once more without it, and not asked with it again; the prompt text
names the JSON in any case. The client's own retries are off: ours (with
backoff and the circuit breaker) are in ``client.py``.
"""

from __future__ import annotations

import base64
import os
import time
from collections.abc import Callable
from typing import Any

import httpx
import openai as openai_sdk  # absolute import: the official SDK, not this module

from navcore.vlm.client import RawAnswer, RemoteVLM
from navcore.vlm.prompts import Prompt
from navcore.vlm.resilience import BackendError, PreparedImage, RemoteSettings, TransientError

DEFAULT_URL = "http://127.0.0.1:8000/v1"  # vLLM's default


def base_url(url: str) -> str:
    """``http://host:8000`` -> ``http://host:8000/v1``; a URL with a path is kept as given."""
    u = httpx.URL(url.rstrip("/"))
    if u.path in ("", "/"):
        return str(u.copy_with(path="/v1"))
    return str(u)


class OpenAIVLM(RemoteVLM):
    """A VLM behind any OpenAI-compatible chat-completions server."""

    name = "openai"

    def __init__(
        self,
        settings: RemoteSettings,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        super().__init__(settings, clock, sleep)
        self.url = base_url(settings.url)
        # Local servers accept any key; the SDK insists on a non-empty one.
        key = settings.api_key or os.environ.get("OPENAI_API_KEY") or "EMPTY"
        self._client = openai_sdk.OpenAI(base_url=self.url, api_key=key, timeout=settings.timeout_s, max_retries=0)
        self.use_response_format = True

    def close(self) -> None:
        self._client.close()

    def request_kwargs(self, prompt: Prompt, images: list[PreparedImage]) -> dict[str, Any]:
        s = self.settings
        parts: list[dict[str, Any]] = [
            {"type": "image_url", "image_url": {"url": "data:image/jpeg;base64," + base64.b64encode(img.jpeg).decode("ascii")}}
            for img in images
        ]
        parts.append({"type": "text", "text": prompt.text})
        kwargs: dict[str, Any] = {
            "model": s.model,
            "messages": [{"role": "user", "content": parts}],
            "temperature": s.temperature,
            "seed": s.seed,
            "max_tokens": s.max_tokens,
        }
        if self.use_response_format:
            kwargs["response_format"] = {
                "type": "json_schema",
                "json_schema": {"name": prompt.prompt_id, "schema": prompt.schema},
            }
        return kwargs

    def _send(self, prompt: Prompt, images: list[PreparedImage]) -> RawAnswer:
        where = f"{self.url}/chat/completions"
        try:
            resp = self._client.chat.completions.create(**self.request_kwargs(prompt, images))
        except openai_sdk.APITimeoutError:
            raise TransientError(f"timed out after {self.settings.timeout_s:g} s waiting for {where}") from None
        except openai_sdk.APIConnectionError:
            raise TransientError(f"cannot connect to {self.url} (server down or wrong URL?)") from None
        except openai_sdk.APIStatusError as exc:
            code = exc.status_code
            detail = _detail(exc)
            if code in (400, 422) and self.use_response_format:
                self.use_response_format = False
                try:
                    answer = self._send(prompt, images)
                except BackendError:
                    self.use_response_format = True  # the rejection was about something else
                    raise
                self._log_once(f"server rejected response_format ({code}: {detail}); sending without it")
                return answer
            if code >= 500 or code == 429:
                raise TransientError(f"server error {code} from {where}: {detail}") from None
            if code == 404:
                raise BackendError(f"model {self.model!r} or {where} not found (404): {detail}") from None
            if code in (401, 403):
                raise BackendError(f"the server refused the API key ({code}): {detail}") from None
            raise BackendError(f"request rejected by {where} ({code}): {detail}") from None
        except openai_sdk.APIResponseValidationError as exc:
            raise BackendError(f"the reply from {where} is not an OpenAI chat completion: {exc}") from None
        if isinstance(resp, str) or not getattr(resp, "choices", None):
            text = resp if isinstance(resp, str) else repr(resp)
            raise BackendError(f"the reply from {where} is not a chat completion ({' '.join(text.split())[:60]!r})")
        msg = resp.choices[0].message
        content = msg.content or ""
        # vLLM puts a reasoning model's thinking in reasoning_content; others in reasoning.
        thinking = getattr(msg, "reasoning_content", None) or getattr(msg, "reasoning", None) or ""
        usage = resp.usage
        return RawAnswer(
            content=content if isinstance(content, str) else str(content),
            thinking=str(thinking),
            tokens_in=getattr(usage, "prompt_tokens", None) if usage else None,
            tokens_out=getattr(usage, "completion_tokens", None) if usage else None,
        )


def _detail(exc: openai_sdk.APIStatusError) -> str:
    body = exc.body  # the SDK unwraps {"error": ...}: a dict, a plain string (Ollama's /v1), or None
    if isinstance(body, str) and body.strip():
        return body.strip()[:200]
    if isinstance(body, dict):
        err = body.get("error", body)
        if isinstance(err, dict):
            return str(err.get("message", err))[:200]
        return str(err)[:200]
    return " ".join(str(exc.message).split())[:200]
