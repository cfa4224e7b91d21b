"""Answers sent by middleware before any route runs (the front door's refusals, the budgets'
503, a body's 408 or 413): one JSON shape for errors, ``{"detail": ..., "message": ...}``
(``detail`` as in FastAPI's own errors)."""

from __future__ import annotations

import json
from collections.abc import Sequence

from starlette.types import Send


async def send_answer(
    send: Send,
    status: int,
    body: bytes,
    content_type: bytes,
    headers: Sequence[tuple[bytes, bytes]] = (),
) -> None:
    """Send a whole response (never cached) through the ASGI ``send``."""
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", content_type),
                (b"content-length", str(len(body)).encode()),
                (b"cache-control", b"no-store"),
                *headers,
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})


async def send_error(
    send: Send, status: int, message: str, headers: Sequence[tuple[bytes, bytes]] = ()
) -> None:
    """Send the error ``status`` whose text is ``message`` as JSON."""
    body = json.dumps({"detail": message, "message": message}).encode()
    await send_answer(send, status, body, b"application/json", headers)
