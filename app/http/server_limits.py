"""How long and how much a client may hold the API server: uvicorn's limits, a deadline for the
request headers and one for the request body.

uvicorn bounds idle keep-alive connections and concurrency, but not a client that sends its
headers or body slowly; :class:`HeaderDeadlineProtocol` closes a connection whose request
headers are not complete ``HEADER_TIMEOUT`` seconds after it opened (or after its previous
response), and :class:`BodyDeadline` answers 408 to a body that takes longer than
``BODY_TIMEOUT`` (one log line, no traceback). Both ``python -m app serve`` and
:func:`app.http.local_server.serve_in_thread` use :func:`uvicorn_limits`.
"""

from __future__ import annotations

import asyncio
import json
import logging
from typing import Any

from starlette.requests import ClientDisconnect
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

log = logging.getLogger(__name__)

HEADER_TIMEOUT = 10.0
"""Seconds a connection may take to send a request's headers."""

BODY_TIMEOUT = 20.0
"""Seconds a request may take to send its whole body (8 MiB at 0.4 MiB/s)."""

KEEP_ALIVE_TIMEOUT = 5
"""Seconds an idle keep-alive connection stays open."""

MAX_CONNECTIONS = 512
"""Open connections (and tasks) beyond which new requests answer 503."""

BACKLOG = 512
"""Connections the kernel queues before the server accepts them."""

MAX_HEADER_BYTES = 64 * 1024
"""Largest request head (request line + headers), bytes."""

GRACEFUL_SHUTDOWN = 10
"""Seconds requests in progress get to finish when the server stops."""


class HeaderDeadlineProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol, closing connections whose request headers arrive too
    slowly and refusing request heads larger than ``MAX_HEADER_BYTES`` (400, as uvicorn
    answers any request it cannot parse).

    httptools (llhttp) parses a request in C, about a quarter cheaper on the event loop than
    h11, which every other route waits for under load; unlike h11 it has no head size limit of
    its own, hence the count here.
    """

    header_timeout = HEADER_TIMEOUT
    _header_timer: asyncio.TimerHandle | None = None
    _head_bytes = 0

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm_header_timer()

    def on_message_begin(self) -> None:
        super().on_message_begin()
        self._head_bytes = 0

    def on_url(self, url: bytes) -> None:
        self._count_head(len(url))
        super().on_url(url)

    def on_header(self, name: bytes, value: bytes) -> None:
        self._count_head(len(name) + len(value) + 4)  # ": " and CRLF
        super().on_header(name, value)

    def on_headers_complete(self) -> None:
        self._cancel_header_timer()  # a request's headers are in
        super().on_headers_complete()

    def handle_websocket_upgrade(self) -> None:
        self._cancel_header_timer()  # the websocket protocol owns the connection from here
        super().handle_websocket_upgrade()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._arm_header_timer()  # the next request's headers

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_header_timer()
        super().connection_lost(exc)

    def _count_head(self, size: int) -> None:
        self._head_bytes += size
        if self._head_bytes > MAX_HEADER_BYTES:
            # Raised inside a parser callback: uvicorn answers 400 and closes the connection.
            raise ValueError(f"request head over {MAX_HEADER_BYTES} bytes")

    def _arm_header_timer(self) -> None:
        self._cancel_header_timer()
        self._header_timer = self.loop.call_later(self.header_timeout, self._headers_too_slow)

    def _cancel_header_timer(self) -> None:
        if self._header_timer is not None:
            self._header_timer.cancel()
            self._header_timer = None

    def _headers_too_slow(self) -> None:
        self._header_timer = None
        if (self.cycle is None or self.cycle.response_complete) and not self.transport.is_closing():
            self.transport.close()


def uvicorn_limits(*, header_timeout: float = HEADER_TIMEOUT) -> dict[str, Any]:
    """Keyword arguments of ``uvicorn.run`` / ``uvicorn.Config`` that bound slow and many
    clients.

    Args:
        header_timeout: Seconds a connection may take to send a request's headers.
    """
    protocol = HeaderDeadlineProtocol
    if header_timeout != HEADER_TIMEOUT:
        protocol = type(
            "HeaderDeadlineProtocol", (HeaderDeadlineProtocol,), {"header_timeout": header_timeout}
        )
    return {
        "http": protocol,
        "timeout_keep_alive": KEEP_ALIVE_TIMEOUT,
        "limit_concurrency": MAX_CONNECTIONS,
        "backlog": BACKLOG,
        "timeout_graceful_shutdown": GRACEFUL_SHUTDOWN,
        # The proxied studio's frames are packed by viser already; deflate would only cost.
        "ws_per_message_deflate": False,
    }


class BodyDeadline:
    """ASGI middleware answering 408 when a request body takes longer than ``timeout`` s."""

    def __init__(self, app: ASGIApp, *, timeout: float = BODY_TIMEOUT) -> None:
        self.app = app
        self.timeout = timeout

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.timeout
        body_done = started = timed_out = False

        async def timed_receive() -> Message:
            nonlocal body_done, timed_out
            if timed_out:
                return {"type": "http.disconnect"}
            if body_done:
                return await receive()
            try:
                message = await asyncio.wait_for(receive(), max(deadline - loop.time(), 0.0))
            except TimeoutError:
                timed_out = True
                if not started:
                    await _send_408(send, self.timeout)
                return {"type": "http.disconnect"}
            if message["type"] != "http.request" or not message.get("more_body", False):
                body_done = True
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if timed_out:
                return
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, timed_receive, guarded_send)
        except ClientDisconnect:
            if not timed_out:
                raise
            # The route saw the disconnect this deadline made up: the 408 was its answer.
        if timed_out:
            client = scope.get("client")
            log.warning(
                "408 %s %s from %s: the request body did not arrive within %g s",
                scope.get("method"),
                scope.get("path"),
                client[0] if client else "unknown",
                self.timeout,
            )


async def _send_408(send: Send, timeout: float) -> None:
    message = f"request body too slow: it must arrive within {timeout:g} s"
    body = json.dumps({"detail": message, "message": message}).encode()
    await send(
        {
            "type": "http.response.start",
            "status": 408,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                (b"connection", b"close"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
