"""A cap on request bodies, so no request can exhaust the server's memory.

Uploads may be 10 MB (plus multipart framing); JSON bodies are small. A body
over the cap is refused with 413 before it is read, or as soon as a chunked
body crosses it.
"""

from __future__ import annotations

import json
from typing import Any

UPLOAD_LIMIT = 10 * 1024 * 1024 + 64 * 1024  # the 10 MB image plus multipart headers
JSON_LIMIT = 256 * 1024  # a mission payload is a few hundred bytes


class BodyTooLarge(Exception):
    pass


class BodyLimit:
    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        limit = UPLOAD_LIMIT if scope["path"].startswith("/api/v1/goal-images") else JSON_LIMIT
        headers = dict(scope.get("headers") or [])
        try:
            declared = int(headers.get(b"content-length", b"0") or 0)
        except ValueError:
            declared = 0
        if declared > limit:
            await _refuse(send, limit)
            return
        seen = 0
        started = exceeded = refused = False

        async def limited_receive() -> dict:
            nonlocal seen, exceeded
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    exceeded = True
                    raise BodyTooLarge
            return message

        async def tracking_send(message: dict) -> None:
            # a parser may catch BodyTooLarge and answer 400 itself: answer 413 instead
            nonlocal started, refused
            if exceeded:
                if not started and not refused:
                    refused = True
                    await _refuse(send, limit)
                return
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except BodyTooLarge:
            if not started and not refused:
                await _refuse(send, limit)


async def _refuse(send: Any, limit: int) -> None:
    body = json.dumps({"type": "about:blank", "title": "Content Too Large", "status": 413,
                       "detail": f"the request body is larger than {limit // 1024} KB; this route accepts no more"}).encode()
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/problem+json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
