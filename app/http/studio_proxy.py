"""``/studio/``: the viser studio's page and websocket, proxied from its internal port.

viser listens on 127.0.0.1 on an internal port that refuses everything without the proxy's
secret header (:mod:`app.studio.proxy_gate`); the browser only ever talks to the public port,
through :class:`app.http.front_door.FrontDoor`. Websocket frames are relayed as they come, binary
as binary, in both directions at once, with no per-message work beyond the copy.
"""

from __future__ import annotations

import asyncio
import contextlib
from dataclasses import dataclass

import httpx
import websockets.exceptions
from fastapi import APIRouter, HTTPException, Request, WebSocket
from fastapi.responses import RedirectResponse, Response
from starlette.websockets import WebSocketDisconnect
from websockets.asyncio.client import ClientConnection, connect
from websockets.typing import Subprotocol

from app.studio.proxy_gate import PROXY_SECRET_HEADER

STUDIO_PATH = "/studio/"
"""Where the studio is served on the public port."""


@dataclass(frozen=True)
class StudioUpstream:
    """The internal viser port and the secret it requires (``app.state.studio_upstream``)."""

    port: int
    secret: str

    @property
    def headers(self) -> dict[str, str]:
        """The header that lets the proxy through the internal port's gate."""
        return {PROXY_SECRET_HEADER: self.secret}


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
        upstream = _upstream(request.app.state)
        headers = dict(upstream.headers)
        if "accept-encoding" in request.headers:
            headers["accept-encoding"] = request.headers["accept-encoding"]
        url = f"http://127.0.0.1:{upstream.port}/{path}"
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
        if upstream is None:
            await websocket.close(code=1011, reason="no live studio on this server")
            return
        asked = [Subprotocol(p) for p in websocket.scope.get("subprotocols", [])]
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


async def _relay(browser: WebSocket, studio: ClientConnection) -> None:
    """Copy frames both ways until either side closes, then close the other."""

    async def to_browser() -> None:
        async for message in studio:
            if isinstance(message, bytes):
                await browser.send_bytes(message)
            else:
                await browser.send_text(message)

    async def to_studio() -> None:
        while True:
            message = await browser.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await studio.send(data if data is not None else message.get("text") or "")

    tasks = [asyncio.create_task(to_browser()), asyncio.create_task(to_studio())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        await studio.close()
        with contextlib.suppress(RuntimeError, WebSocketDisconnect, OSError):
            await browser.close(code=studio.close_code or 1000)
