"""How long and how much a client may hold the API server: budgets of connections and requests
that always admit an e-stop, a deadline for the request headers and one for the request body.

uvicorn bounds idle keep-alive connections, but not a client that sends its headers or body
slowly, and its ``limit_concurrency`` answers 503 to every request, the e-stop included, once
that many connections are open, idle ones too. :class:`HeaderDeadlineProtocol` keeps its own
account instead: beyond ``MAX_CONNECTIONS`` open connections (a few KiB each; fewer if the
process may not open that many files) a new one closes the connection idle the longest
(between requests, or still without a complete request head), beyond ``MAX_REQUESTS`` requests
in progress new ones answer 503 "server busy", and an e-stop request
(:mod:`app.http.stop_requests`) is served whatever the counts. Idle connections are closed
only when the budget is full, not as soon as there are many: a client that reopens every
connection the server closes would otherwise keep the server busy accepting them.

It also closes a connection whose request headers are not complete ``HEADER_TIMEOUT`` seconds
after it opened (or after its previous response), and :class:`BodyDeadline` answers 408 to a
body that takes longer than ``BODY_TIMEOUT`` (one log line, no traceback). Both
``python -m app serve`` and :func:`app.http.local_server.serve_in_thread` use
:func:`uvicorn_limits`.
"""

from __future__ import annotations

import asyncio
import collections
import logging
import resource
import urllib.parse
from typing import Any, cast

import httptools
from starlette.requests import ClientDisconnect
from starlette.types import ASGIApp, Message, Receive, Scope, Send
from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from app.http.early_answer import send_error
from app.http.stop_requests import is_stop_request

log = logging.getLogger(__name__)

HEADER_TIMEOUT = 10.0
"""Seconds a connection may take to send a request's headers."""

BODY_TIMEOUT = 20.0
"""Seconds a request may take to send its whole body (8 MiB at 0.4 MiB/s)."""

KEEP_ALIVE_TIMEOUT = 5
"""Seconds an idle keep-alive connection stays open."""

MAX_CONNECTIONS = 4096
"""Open connections beyond which the longest idle one is closed."""

MAX_REQUESTS = 512
"""Requests in progress (websockets included) beyond which new ones but an e-stop answer 503."""

RESERVED_FILES = 256
"""File descriptors kept for everything but client connections (databases, workers' pipes, the
studio's sockets): the connection budget never counts on them."""

BACKLOG = 512
"""Connections the kernel queues before the server accepts them."""

MAX_HEADER_BYTES = 64 * 1024
"""Largest request head (request line + headers), bytes."""

GRACEFUL_SHUTDOWN = 10
"""Seconds requests in progress get to finish when the server stops."""


class _ConnectionBudget:
    """The connections of one server that hold no request, the longest idle first."""

    def __init__(self) -> None:
        self.idle: collections.OrderedDict[HeaderDeadlineProtocol, None] = collections.OrderedDict()
        self.closing = 0
        """Connections this budget closed whose loss has not been reported yet."""


class HeaderDeadlineProtocol(HttpToolsProtocol):
    """uvicorn's httptools protocol with a connection budget that always admits an e-stop,
    closing connections whose request headers arrive too slowly and refusing request heads
    larger than ``MAX_HEADER_BYTES`` (400, as uvicorn answers any request it cannot parse).

    httptools (llhttp) parses a request in C, about a quarter cheaper on the event loop than
    h11, which every other route waits for under load; unlike h11 it has no head size limit of
    its own, hence the count here.
    """

    header_timeout = HEADER_TIMEOUT
    max_connections = MAX_CONNECTIONS
    max_requests = MAX_REQUESTS
    _header_timer: asyncio.TimerHandle | None = None
    _head_bytes = 0
    _evicted = False

    @property
    def _budget(self) -> _ConnectionBudget:
        budget = getattr(self.server_state, "origami_budget", None)
        if budget is None:
            budget = _ConnectionBudget()
            self.server_state.origami_budget = budget  # type: ignore[attr-defined]
        return budget

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._make_room()
        self._budget.idle[self] = None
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
        self._budget.idle.pop(self, None)
        if len(self.tasks) < self.max_requests or self._asks_for_stop():
            super().on_headers_complete()
            return
        app, self.app = self.app, _server_busy  # uvicorn reads the app to run from here
        try:
            super().on_headers_complete()
        finally:
            self.app = app

    def handle_websocket_upgrade(self) -> None:
        self._cancel_header_timer()  # the websocket protocol owns the connection from here
        self._budget.idle.pop(self, None)
        super().handle_websocket_upgrade()

    def on_response_complete(self) -> None:
        super().on_response_complete()
        if not self.transport.is_closing():
            self._budget.idle[self] = None  # newest last
            self._arm_header_timer()  # the next request's headers

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_header_timer()
        budget = self._budget
        budget.idle.pop(self, None)
        if self._evicted:
            budget.closing -= 1
        super().connection_lost(exc)

    def _make_room(self) -> None:
        """Close the connections idle the longest while more than ``max_connections`` are
        open (this new one counted)."""
        budget = self._budget
        while len(self.connections) - budget.closing > self.max_connections and budget.idle:
            oldest, _ = budget.idle.popitem(last=False)
            oldest._evicted = True
            budget.closing += 1
            oldest.transport.close()

    def _asks_for_stop(self) -> bool:
        """Whether the request whose head just arrived is an e-stop (called from the parser,
        which exists until the connection is lost)."""
        parser = cast(httptools.HttpRequestParser, self.parser)
        path = httptools.parse_url(self.url).path.decode("ascii", "replace")
        if "%" in path:
            path = urllib.parse.unquote(path)  # as uvicorn makes the path the app sees
        return is_stop_request(parser.get_method().decode("ascii", "replace"), path)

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


async def _server_busy(scope: Scope, receive: Receive, send: Send) -> None:
    """What a request beyond the budget gets (503, ``Retry-After``)."""
    message = "server busy: too many requests in progress; retry in a moment (an e-stop is "
    message += "always served)"
    await send_error(send, 503, message, [(b"retry-after", b"1")])


def uvicorn_limits(
    *,
    header_timeout: float = HEADER_TIMEOUT,
    max_connections: int = MAX_CONNECTIONS,
    max_requests: int = MAX_REQUESTS,
) -> dict[str, Any]:
    """Keyword arguments of ``uvicorn.run`` / ``uvicorn.Config`` that bound slow and many
    clients.

    Args:
        header_timeout: Seconds a connection may take to send a request's headers.
        max_connections: Open connections beyond which the longest idle one is closed (at most
            the files this process may open, less :data:`RESERVED_FILES`).
        max_requests: Requests in progress beyond which new ones but an e-stop answer 503.
    """
    max_connections = min(max_connections, connections_the_file_limit_allows())
    protocol = HeaderDeadlineProtocol
    if (header_timeout, max_connections, max_requests) != (
        HEADER_TIMEOUT,
        MAX_CONNECTIONS,
        MAX_REQUESTS,
    ):
        protocol = type(
            "HeaderDeadlineProtocol",
            (HeaderDeadlineProtocol,),
            {
                "header_timeout": header_timeout,
                "max_connections": max_connections,
                "max_requests": max_requests,
            },
        )
    return {
        "http": protocol,
        "timeout_keep_alive": KEEP_ALIVE_TIMEOUT,
        "limit_concurrency": None,  # HeaderDeadlineProtocol's budgets instead: they admit a stop
        "backlog": BACKLOG,
        "timeout_graceful_shutdown": GRACEFUL_SHUTDOWN,
        # The proxied studio's frames are packed by viser already; deflate would only cost.
        "ws_per_message_deflate": False,
    }


def connections_the_file_limit_allows() -> int:
    """Client connections this process can hold: its open-file limit less
    :data:`RESERVED_FILES` (at least 64)."""
    soft, _ = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY:
        return MAX_CONNECTIONS
    return max(64, soft - RESERVED_FILES)


def raise_open_file_limit(*, wanted: int = MAX_CONNECTIONS + RESERVED_FILES) -> None:
    """Raise this process's soft open-file limit towards ``wanted`` (never above the hard
    limit, never lower than it is), so that the connection budget is not the shell's default
    of 1,024 files."""
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft == resource.RLIM_INFINITY or soft >= wanted:
        return
    target = wanted if hard == resource.RLIM_INFINITY else min(wanted, hard)
    if target > soft:
        resource.setrlimit(resource.RLIMIT_NOFILE, (target, hard))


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
    await send_error(send, 408, message, [(b"connection", b"close")])
