"""Request guards: the body size limit (413) and the optional API token (401)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from starlette.requests import ClientDisconnect
from starlette.types import ASGIApp, Message, Receive, Scope, Send

from app.http.early_answer import send_error
from app.http.front_door import cookie_name_for, credential
from app.http.sessions import Sessions

MAX_BODY_BYTES = 8 * 1024 * 1024
"""Largest request body (bytes): room for 10,000 full-pose targets."""


class BodySizeLimit:
    """ASGI middleware answering 413 when a request body exceeds ``max_bytes``."""

    def __init__(self, app: ASGIApp, *, max_bytes: int = MAX_BODY_BYTES) -> None:
        self.app = app
        self.max_bytes = max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._reject(send)
            return
        received = 0
        started = rejected = False

        async def limited_receive() -> Message:
            nonlocal received, rejected
            if rejected:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    # Answer now; the app sees a disconnected client and its reply is dropped.
                    rejected = True
                    if not started:
                        await self._reject(send)
                    return {"type": "http.disconnect"}
            return message

        async def guarded_send(message: Message) -> None:
            nonlocal started
            if rejected:
                return
            if message["type"] == "http.response.start":
                started = True
            await send(message)

        try:
            await self.app(scope, limited_receive, guarded_send)
        except ClientDisconnect:
            if not rejected:
                raise
            # A route reading the raw body stops at the disconnect: the 413 is its answer.

    async def _reject(self, send: Send) -> None:
        await send_error(send, 413, f"request body too large: at most {self.max_bytes} bytes")


_bearer = HTTPBearer(auto_error=False, description="API token (set with --api-token).")


def bearer_guard(token: str, *, sessions: Sessions) -> Any:
    """A dependency requiring ``Authorization: Bearer <token>`` or a session cookie of
    ``sessions``.

    :class:`app.http.front_door.FrontDoor` already refused such requests before their body was
    read; this keeps the bearer scheme in the OpenAPI document (the docs' "Authorize").
    """

    async def require_token(
        request: Request,
        credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    ) -> None:
        name = cookie_name_for(request.scope)
        if credential(request.headers, token=token, sessions=sessions, cookie_name=name) is None:
            raise HTTPException(
                status_code=401,
                detail="missing or wrong API token: send 'Authorization: Bearer <token>'",
                headers={"WWW-Authenticate": "Bearer"},
            )

    return require_token
