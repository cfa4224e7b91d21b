"""``/login`` and ``/logout``: a session cookie for browsers when the server has an API token.

The token is POSTed in the body (an HTML form or ``{"token": ...}``), never in a URL; the
cookie holds a new random session id (:class:`~app.http.sessions.Sessions`: it expires, ends
at ``/logout`` and with the server), is named after the port, HttpOnly and SameSite=Strict.
Raw clients send ``Authorization: Bearer <token>`` instead.

Wrong tokens count against the client's address (:class:`~app.http.token_attempts.TokenAttempts`,
shared with the front door, which answers 429 with ``Retry-After`` before reading the body of a
login from an address that must wait); a right one resets the count. Every wrong token gets the
same answer, compared in constant time.
"""

from __future__ import annotations

import hmac
import json
from urllib.parse import parse_qs

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response

from app.http.front_door import (
    LOGIN_PATH,
    client_address,
    cookie_name_for,
    cookie_values,
    login_page,
    safe_next,
)
from app.http.sessions import Sessions
from app.http.token_attempts import TokenAttempts

MAX_LOGIN_BYTES = 4096
"""Largest login body (bytes)."""


def build_login_router(token: str, *, attempts: TokenAttempts, sessions: Sessions) -> APIRouter:
    """The login and logout routes for a server whose API token is ``token``; wrong tokens
    are counted in ``attempts`` (per client address), logins open ``sessions``."""
    router = APIRouter(include_in_schema=False)

    @router.get(LOGIN_PATH)
    def login_form(next: str = "/") -> HTMLResponse:
        return HTMLResponse(login_page(next_path=safe_next(next)), headers=_no_store())

    @router.post(LOGIN_PATH)
    async def login(request: Request) -> Response:
        media_type = request.headers.get("content-type", "").split(";", 1)[0].strip().lower()
        as_json = media_type == "application/json"
        if not as_json and media_type != "application/x-www-form-urlencoded":
            return _json(415, "send the token as a form or with 'Content-Type: application/json'")
        body = bytearray()
        async for chunk in request.stream():
            body += chunk
            if len(body) > MAX_LOGIN_BYTES:
                return _json(413, f"login body too large: at most {MAX_LOGIN_BYTES} bytes")
        given, next_path = _fields(bytes(body), as_json=as_json)
        client = client_address(request.scope)
        if not hmac.compare_digest(given.encode(), token.encode()):
            attempts.failed(client)
            if as_json:
                return _json(401, "wrong API token")
            page = login_page(next_path=next_path, message="Wrong token, try again.")
            return HTMLResponse(page, status_code=401, headers=_no_store())
        attempts.succeeded(client)
        response: Response = (
            JSONResponse({"detail": "logged in"}) if as_json else RedirectResponse(next_path, 303)
        )
        response.set_cookie(
            cookie_name_for(request.scope),
            sessions.open(),
            max_age=int(sessions.max_age),
            httponly=True,
            samesite="strict",
            secure=request.url.scheme == "https",
            path="/",
        )
        return response

    @router.post("/logout")
    def logout(request: Request) -> Response:
        name = cookie_name_for(request.scope)
        for session_id in cookie_values(request.headers, name):
            sessions.close(session_id)  # the cookie is worth nothing from here on
        response = RedirectResponse(LOGIN_PATH, 303)
        response.delete_cookie(name, path="/", httponly=True, samesite="strict")
        return response

    return router


def _fields(body: bytes, *, as_json: bool) -> tuple[str, str]:
    """``(token, next path)`` from a login body; empty strings when malformed."""
    if as_json:
        try:
            data = json.loads(body)
        except ValueError:
            return "", "/"
        if not isinstance(data, dict):
            return "", "/"
        token, next_path = data.get("token"), data.get("next", "/")
    else:
        form = parse_qs(body.decode("utf-8", "replace"))
        token, next_path = form.get("token", [""])[0], form.get("next", ["/"])[0]
    token = token if isinstance(token, str) else ""
    return token, safe_next(next_path if isinstance(next_path, str) else "/")


def _json(status: int, message: str) -> JSONResponse:
    """The error ``status`` in the shape of every other (``detail`` and ``message``)."""
    body = {"detail": message, "message": message}
    return JSONResponse(body, status_code=status, headers=_no_store())


def _no_store() -> dict[str, str]:
    return {"cache-control": "no-store"}
