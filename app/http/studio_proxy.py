"""``/studio/``: the viser studio's page and websocket, proxied from its internal port.

viser listens on 127.0.0.1 on an internal port that refuses everything without the proxy's
secret header (:mod:`app.studio.proxy_gate`); the browser only ever talks to the public port,
through :class:`app.http.front_door.FrontDoor`. Websocket frames are relayed as they come, binary
as binary, in both directions at once. What the browser sends is bounded per connection: more
than :data:`MESSAGE_BURST` messages at once or :data:`MESSAGES_PER_SECOND` a second on average
(viser's client throttles its camera and drags to 20-50 per second each), or a frame that is not
a msgpack map as every viser client message is, closes that connection with a close code and
reason, logged once, before viser sees it.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import websockets.exceptions
from fastapi import APIRouter, HTTPException, Request, WebSocket
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from starlette.websockets import WebSocketDisconnect
from websockets.typing import Subprotocol

from app.studio.proxy_gate import PROXY_SECRET_HEADER

if TYPE_CHECKING:
    from websockets.asyncio.client import ClientConnection

log = logging.getLogger(__name__)

STUDIO_PATH = "/studio/"
"""Where the studio is served on the public port."""

MESSAGES_PER_SECOND = 200.0
"""Messages a second one browser connection may send to the studio on average."""

MESSAGE_BURST = 400
"""Messages one browser connection may send at once."""

TOO_MANY_MESSAGES = 1008
"""Close code (policy violation) of a connection that sent too many messages."""

NOT_A_MESSAGE = 1003
"""Close code (unsupported data) of a connection that sent something viser's client never
sends."""

_MSGPACK_MAP = frozenset({*range(0x80, 0x90), 0xDE, 0xDF})
"""First bytes of a msgpack map (fixmap, map 16, map 32)."""


class MessageBudget:
    """A token bucket of messages: :data:`MESSAGE_BURST` at once, refilled at
    :data:`MESSAGES_PER_SECOND`.

    Args:
        rate: Messages a second (average).
        burst: Messages at once.
        clock: Monotonic clock (s).
    """

    def __init__(
        self,
        *,
        rate: float = MESSAGES_PER_SECOND,
        burst: int = MESSAGE_BURST,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.rate = float(rate)
        self.burst = float(burst)
        self._clock = clock
        self._tokens = self.burst
        self._last = clock()

    def take(self) -> bool:
        """Spend one message; False when none is left."""
        now = self._clock()
        self._tokens = min(self.burst, self._tokens + (now - self._last) * self.rate)
        self._last = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True


@dataclass(frozen=True)
class StudioUpstream:
    """The internal viser port and the secret it requires (``app.state.studio_upstream``)."""

    port: int
    secret: str

    @property
    def headers(self) -> dict[str, str]:
        """The header that lets the proxy through the internal port's gate."""
        return {PROXY_SECRET_HEADER: self.secret}


STARTING_PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><meta http-equiv="refresh" content="1">
<title>Origami Studio — starting</title></head>
<body style="font-family:system-ui,sans-serif;margin:4rem auto;max-width:26rem">
<h1>Origami Studio</h1><p role="status">The studio is starting; this page reloads itself.</p>
</body></html>"""
"""What ``/studio/`` answers (503) while the studio is still being built."""


def _studio_starting(app_state: object) -> bool:
    return bool(getattr(getattr(app_state, "context", None), "studio_starting", False))


def _upstream(app_state: object) -> StudioUpstream:
    upstream = getattr(app_state, "studio_upstream", None)
    if upstream is None:
        raise HTTPException(
            status_code=503,
            detail="no live studio on this server: start it with 'python -m app serve'",
        )
    return upstream


def build_studio_proxy_router() -> APIRouter:
    """``GET /studio/...`` (the page) and the websocket at ``/studio/``."""
    router = APIRouter(include_in_schema=False)

    @router.get(STUDIO_PATH.rstrip("/"))
    def studio_slash() -> RedirectResponse:
        return RedirectResponse(STUDIO_PATH, status_code=307)

    @router.get(STUDIO_PATH + "{path:path}")
    async def studio_page(path: str, request: Request) -> Response:
        if _studio_starting(request.app.state):
            return HTMLResponse(STARTING_PAGE, status_code=503, headers={"Retry-After": "1"})
        upstream = _upstream(request.app.state)
        headers = dict(upstream.headers)
        if "accept-encoding" in request.headers:
            headers["accept-encoding"] = request.headers["accept-encoding"]
        url = f"http://127.0.0.1:{upstream.port}/{path}"
        import httpx  # here, not at start-up (~45 ms); the studio's launch thread imports it

        try:
            async with (
                httpx.AsyncClient(timeout=30.0) as client,
                client.stream("GET", url, headers=headers) as reply,
            ):
                raw = b"".join([chunk async for chunk in reply.aiter_raw()])
        except httpx.HTTPError as exc:
            detail = f"the studio did not answer: {exc}"
            raise HTTPException(status_code=502, detail=detail) from exc
        passed = {
            name: reply.headers[name]
            for name in ("content-type", "content-encoding")
            if name in reply.headers
        }
        return Response(raw, status_code=reply.status_code, headers=passed)

    @router.websocket(STUDIO_PATH.rstrip("/"))  # where viser's client connects from /studio/
    @router.websocket(STUDIO_PATH + "{path:path}")
    async def studio_socket(websocket: WebSocket, path: str = "") -> None:
        upstream = getattr(websocket.app.state, "studio_upstream", None)
        asked = [Subprotocol(p) for p in websocket.scope.get("subprotocols", [])]
        if upstream is None and _studio_starting(websocket.app.state):
            # Accepted, then closed "try again later": viser's client reconnects by itself.
            await websocket.accept(subprotocol=asked[0] if asked else None)
            await websocket.close(code=1013, reason="the studio is starting: try again")
            return
        if upstream is None:
            await websocket.close(code=1011, reason="no live studio on this server")
            return
        # Imported by the studio's launch thread (serve) before the studio can be reached, so
        # not on the server's way to its first answer nor on the event loop.
        from websockets.asyncio.client import connect

        try:
            studio = await connect(
                f"ws://127.0.0.1:{upstream.port}/{path}",
                subprotocols=asked or None,
                additional_headers=upstream.headers,
                compression=None,  # as viser's own server: its messages are packed already
                max_size=None,  # our own viser: scene messages may be large
                open_timeout=30.0,
            )
        except (OSError, TimeoutError, websockets.exceptions.InvalidHandshake):
            await websocket.close(code=1011, reason="the studio did not answer")
            return
        await websocket.accept(subprotocol=studio.subprotocol)
        await _relay(websocket, studio)

    return router


Refusal = tuple[int, str]
"""Why the proxy closed a browser's connection: close code and reason."""


async def _relay(browser: WebSocket, studio: ClientConnection) -> None:
    """Copy frames both ways until either side closes (or the browser's frames are refused),
    then close the other."""

    async def to_browser() -> None:
        async for message in studio:
            if isinstance(message, bytes):
                await browser.send_bytes(message)
            else:
                await browser.send_text(message)

    async def to_studio() -> Refusal | None:
        budget = MessageBudget()
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return None
            data = message.get("bytes")
            if not data or data[0] not in _MSGPACK_MAP:
                return NOT_A_MESSAGE, "not a studio message: expected binary msgpack"
            if not budget.take():
                reason = f"too many messages: at most {MESSAGES_PER_SECOND:g} a second"
                return TOO_MANY_MESSAGES, reason
            await studio.send(data)

    upstream = asyncio.create_task(to_studio())
    tasks = [asyncio.create_task(to_browser()), upstream]
    refusal: Refusal | None = None
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
        if upstream.done() and not upstream.cancelled() and upstream.exception() is None:
            refusal = upstream.result()
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        code, reason = refusal or (studio.close_code or 1000, "")
        if refusal is not None:
            client = browser.client.host if browser.client else "unknown"
            log.warning("studio websocket from %s closed (%d): %s", client, code, reason)
        # The browser first: a refused one (a flood) gets its close frame at once, not after
        # the studio's own closing handshake.
        with contextlib.suppress(RuntimeError, WebSocketDisconnect, OSError):
            await browser.close(code=code, reason=reason)
        await studio.close()
