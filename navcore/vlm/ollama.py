"""The Ollama backend: ``POST /api/chat`` over httpx.

Request as Ollama documents it: images in ``messages[].images`` as bare
base64 (no ``data:`` prefix), the answer's JSON schema in ``format``,
``options`` with temperature and seed, ``keep_alive`` so the model stays
loaded between a mission's calls, ``think: false`` for thinking models, and
``stream: false``. With ``format`` set, ``message.content`` is a JSON string.
"""

from __future__ import annotations

import base64
import time
from collections.abc import Callable
from typing import Any

import httpx

from navcore.vlm.client import RawAnswer, RemoteVLM
from navcore.vlm.prompts import Prompt
from navcore.vlm.resilience import BackendError, PreparedImage, RemoteSettings, TransientError

DEFAULT_URL = "http://127.0.0.1:11434"  # Ollama's default listen address


def _snippet(text: str, n: int = 120) -> str:
    t = " ".join(text.split())
    return t if len(t) <= n else t[: n - 3] + "..."


def _error_text(r: httpx.Response) -> str:
    try:
        body = r.json()
        if isinstance(body, dict) and isinstance(body.get("error"), str):
            return body["error"]
    except ValueError:
        pass
    return _snippet(r.text)


class OllamaVLM(RemoteVLM):
    """A VLM served by Ollama (the paper's setup: ``qwen3-vl:32b``)."""

    name = "ollama"

    def __init__(
        self,
        settings: RemoteSettings,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        transport: httpx.BaseTransport | None = None,
    ) -> None:
        super().__init__(settings, clock, sleep)
        self.url = settings.url.rstrip("/")
        # connect fails fast (a down server is known in <= 5 s); the read
        # timeout is the per-call limit, since a non-streaming answer arrives at once.
        timeout = httpx.Timeout(settings.timeout_s, connect=min(5.0, settings.timeout_s))
        self._http = httpx.Client(base_url=self.url, timeout=timeout, transport=transport)
        self._send_think = True  # dropped if the server rejects the field

    def close(self) -> None:
        self._http.close()

    def request_body(self, prompt: Prompt, images: list[PreparedImage]) -> dict[str, Any]:
        s = self.settings
        message: dict[str, Any] = {"role": "user", "content": prompt.text}
        if images:
            message["images"] = [base64.b64encode(img.jpeg).decode("ascii") for img in images]
        body: dict[str, Any] = {
            "model": s.model,
            "messages": [message],
            "stream": False,
            "format": prompt.schema,
            "options": {"temperature": s.temperature, "seed": s.seed, "num_predict": s.max_tokens},
            "keep_alive": s.keep_alive,
        }
        if self._send_think:
            body["think"] = s.think
        return body

    def _send(self, prompt: Prompt, images: list[PreparedImage]) -> RawAnswer:
        where = f"{self.url}/api/chat"
        try:
            r = self._http.post("/api/chat", json=self.request_body(prompt, images))
        except httpx.TimeoutException:
            raise TransientError(f"timed out after {self.settings.timeout_s:g} s waiting for {where}") from None
        except httpx.ConnectError:
            raise TransientError(f"cannot connect to {self.url} (server down or wrong URL? "
                                 "start it with `ollama serve`)") from None
        except httpx.HTTPError as exc:
            raise TransientError(f"HTTP failure talking to {where}: {exc}") from None
        if r.status_code >= 500 or r.status_code == 429:  # overloaded: worth a retry after backoff
            raise TransientError(f"server error {r.status_code} from {where}: {_error_text(r)}")
        if r.status_code >= 400:
            err = _error_text(r)
            if r.status_code == 400 and "think" in err.lower() and self._send_think:
                # Older servers (or non-thinking models) refuse the field: drop it once, for good.
                self._send_think = False
                return self._send(prompt, images)
            if r.status_code == 404 and "model" in err.lower():
                raise BackendError(f"model {self.model!r} is not available on {self.url} "
                                   f"(pull it with `ollama pull {self.model}`): {err}")
            if r.status_code == 404:
                raise BackendError(f"{where} does not exist (404): is {self.url} an Ollama server?")
            raise BackendError(f"request rejected by {where} ({r.status_code}): {err}")
        try:
            data = r.json()
        except ValueError:
            raise BackendError(f"the reply from {where} is not JSON ({_snippet(r.text, 60)!r}); "
                               f"is {self.url} an Ollama server?") from None
        msg = data.get("message") if isinstance(data, dict) else None
        if not isinstance(msg, dict):
            raise BackendError(f"the reply from {where} has no message (keys: {list(data)[:6] if isinstance(data, dict) else type(data).__name__})")
        return RawAnswer(
            content=str(msg.get("content") or ""),
            thinking=str(msg.get("thinking") or ""),
            tokens_in=data.get("prompt_eval_count"),
            tokens_out=data.get("eval_count"),
        )
