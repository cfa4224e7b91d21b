"""The one front door: every request to the public port (API, pages, the proxied studio and its
websocket) passes :class:`FrontDoor` before anything reads its body.

In this order it refuses:

1. a ``Host`` outside ``trusted_hosts`` (403; on a loopback bind this stops DNS rebinding);
2. a websocket upgrade or a state-changing request (POST, PUT, PATCH, DELETE) whose ``Origin``
   is not this server's own (403): no page from another origin can drive the arm, even one
   served from another port of the same machine, to which the browser sends the same cookies.
   Browsers always send ``Origin`` there, so a request without one comes from a non-browser
   client;
3. with a token configured: a request that presents the token to be compared (a bearer header,
   ``POST /login``) from a client address that sent too many wrong ones (429 with
   ``Retry-After``, a wait that grows with each further failure; see
   :mod:`app.http.token_attempts`), except an e-stop (:mod:`app.http.stop_requests`), whose
   token is always compared; then a request with neither ``Authorization: Bearer <token>`` nor
   a valid session cookie (401; for an HTML page the 401 is the login page; a stale cookie is
   deleted); then a websocket or state-changing request authenticated by its session cookie
   only that has no ``Origin`` (403: a browser always sends one, so such a request is a
   replayed cookie, not the operator's browser). Sessions (:mod:`app.http.sessions`) are
   random and unguessable: they are never slowed down nor counted, so no one's wrong tokens
   lock a logged-in browser out;
4. a state-changing ``/api`` request with a body that is not JSON (415 naming
   ``Content-Type``): a form or ``text/plain`` body is what another site can send unasked.
"""

from __future__ import annotations

import hmac
import html
import socket
from collections.abc import Iterable
from typing import Literal

from starlette.datastructures import Headers
from starlette.types import ASGIApp, Receive, Scope, Send

from app.http.early_answer import send_answer, send_error
from app.http.sessions import Sessions, session_cookie_name
from app.http.stop_requests import is_stop_request
from app.http.token_attempts import TokenAttempts
from core.errors import InvalidInput

LOGIN_PATH = "/login"
"""The login page (GET) and form / JSON endpoint (POST)."""

STATE_CHANGING = frozenset({"POST", "PUT", "PATCH", "DELETE"})
"""Methods that may change something: their Origin must be this server's."""

BODY_MEDIA_TYPES: dict[str, frozenset[str]] = {"/api/v1/paths/svg": frozenset({"image/svg+xml"})}
"""State-changing API routes whose body is not JSON, and the media types they take."""

JSON = frozenset({"application/json"})

MIN_TOKEN_LENGTH = 16
"""Shortest API token accepted (characters). The wait after wrong tokens is not all that stands
against guessing: an e-stop's bearer token is compared even while its address must wait."""

USUAL_LOOPBACK = ("127.0.0.1", "localhost", "::1")
"""Loopback binds whose server is named 127.0.0.1, localhost or [::1]."""

Credential = Literal["bearer", "session"]
"""How a request proved it may come in."""


def check_token(token: str, *, option: str) -> None:
    """Refuse an API token too short to withstand guessing.

    Raises:
        InvalidInput: ``token`` has fewer than :data:`MIN_TOKEN_LENGTH` characters (the field
            is ``option``; the message never quotes the token).
    """
    if len(token) < MIN_TOKEN_LENGTH:
        raise InvalidInput(
            option,
            f"the API token must have at least {MIN_TOKEN_LENGTH} characters, got "
            f"{len(token)} (e.g. python -c 'import secrets; print(secrets.token_urlsafe(24))')",
        )


def loopback_hosts(port: int, *, address: str = "127.0.0.1") -> frozenset[str]:
    """``Host`` header values that name a server on ``port`` of the loopback ``address``.

    127.0.0.1, localhost and ::1 give ``127.0.0.1``, ``localhost`` and ``[::1]``; another
    loopback address (127.0.0.2) gives itself and the names this machine resolves to it (its
    hosts file), looked up once here, never per request: a name that some DNS server resolves
    to it later is exactly what DNS rebinding sends.
    """
    if address.lower() in USUAL_LOOPBACK:
        names = {"127.0.0.1", "localhost", "[::1]"}
    else:
        names = {f"[{address}]" if ":" in address else address}
        names |= _names_of(address)
    hosts = {f"{name}:{port}" for name in names}
    if port == 80:  # browsers leave the default port out of Host
        hosts |= names
    return frozenset(hosts)


def _names_of(address: str) -> set[str]:
    """Host names that this machine resolves to ``address`` and back."""
    try:
        primary, aliases, _ = socket.gethostbyaddr(address)
    except OSError:
        return set()
    names = set()
    for name in (primary, *aliases):
        try:
            resolved = {info[4][0] for info in socket.getaddrinfo(name, None)}
        except OSError:
            continue
        if address in resolved:
            names.add(name.lower())
    return names


def cookie_name_for(scope: Scope) -> str:
    """The session cookie's name on the port ``scope``'s request came in on."""
    server = scope.get("server")
    return session_cookie_name(server[1] if server and server[1] else None)


def cookie_values(headers: Headers, name: str) -> list[str]:
    """Every value of cookie ``name`` (a browser may send several: another server on this
    host may have set one of the same name)."""
    values = []
    for header in headers.getlist("cookie"):
        for part in header.split(";"):
            key, sep, value = part.partition("=")
            if sep and key.strip() == name:
                values.append(value.strip().strip('"'))
    return values


def bearer_token(headers: Headers) -> str | None:
    """The token of ``Authorization: Bearer <token>``, or None."""
    scheme, _, given = headers.get("authorization", "").partition(" ")
    return given.strip() if scheme.lower() == "bearer" else None


def credential(
    headers: Headers, *, token: str, sessions: Sessions, cookie_name: str
) -> Credential | None:
    """How the request is authenticated: the bearer token (compared in constant time), a valid
    session cookie, or neither (None). Counts nothing."""
    given = bearer_token(headers)
    if given is not None and hmac.compare_digest(given.encode(), token.encode()):
        return "bearer"
    if any(sessions.is_valid(value) for value in cookie_values(headers, cookie_name)):
        return "session"
    return None


def client_address(scope: Scope) -> str:
    """The client's address (what failed token attempts are counted against)."""
    client = scope.get("client")
    return str(client[0]) if client else "unknown"


def throttled_message(wait: int) -> str:
    """What a client told to wait ``wait`` seconds after too many wrong tokens reads."""
    return f"too many wrong API tokens from this address: try again in {wait} s"


def login_page(*, next_path: str, message: str = "") -> str:
    """The login form; the token is POSTed in the body to :data:`LOGIN_PATH`, never in a URL."""
    note = f'<p class="error" role="alert">{html.escape(message)}</p>' if message else ""
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Origami Studio — log in</title>
<style>body{{font-family:system-ui,sans-serif;max-width:26rem;margin:4rem auto;padding:0 1rem;
line-height:1.5}}input{{width:100%;padding:.4rem;margin:.3rem 0 .8rem}}
.error{{color:#a00}}</style></head>
<body><h1>Origami Studio</h1>
<p>This server needs its API token (the one it was started with, <code>--api-token</code>).</p>
{note}
<form method="post" action="{LOGIN_PATH}">
<label for="token">API token</label>
<input id="token" name="token" type="password" autocomplete="current-password" autofocus>
<input type="hidden" name="next" value="{html.escape(next_path)}">
<button type="submit">Log in</button>
</form></body></html>"""


def safe_next(path: str) -> str:
    """``path`` if it is a path on this server, else ``/`` (no open redirect)."""
    if path.startswith("/") and not path.startswith("//") and "\\" not in path:
        return path
    return "/"


class FrontDoor:
    """ASGI middleware: Host, Origin, credentials and content type, before any body is read.

    Args:
        app: The ASGI app behind the door.
        token: The API token; None serves without credentials (loopback only).
        sessions: The sessions ``POST /login`` opens (shared with it); default none open.
        trusted_hosts: ``Host`` header values accepted (lower case); None accepts any.
        public_paths: Paths that need no credentials (the login page).
        attempts: Failed token attempts per client address (shared with ``POST /login``);
            default a fresh :class:`~app.http.token_attempts.TokenAttempts`.
    """

    def __init__(
        self,
        app: ASGIApp,
        *,
        token: str | None,
        sessions: Sessions | None = None,
        trusted_hosts: Iterable[str] | None = None,
        public_paths: Iterable[str] = (LOGIN_PATH,),
        attempts: TokenAttempts | None = None,
    ) -> None:
        self.app = app
        self.token = token
        self.sessions = sessions if sessions is not None else Sessions()
        self.attempts = attempts if attempts is not None else TokenAttempts()
        self.trusted_hosts = None if trusted_hosts is None else frozenset(trusted_hosts)
        self.public_paths = frozenset(public_paths)

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        kind = scope["type"]
        if kind not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        host = headers.get("host", "").lower()
        method = scope.get("method", "GET")
        path: str = scope["path"]
        if self.trusted_hosts is not None and host not in self.trusted_hosts:
            await _refuse(scope, receive, send, 403, f"unknown Host {host!r}: use {_one(self)}")
            return
        origin = headers.get("origin")
        changes = kind == "websocket" or method in STATE_CHANGING
        if (
            changes
            and origin is not None
            and origin.lower() not in (f"http://{host}", f"https://{host}")
        ):
            message = f"cross-origin request refused: Origin {origin!r} is not this server"
            await _refuse(scope, receive, send, 403, message)
            return
        if self.token is not None and not await self._let_in(
            scope, receive, send, headers, changes=changes and origin is None
        ):
            return
        if kind == "http" and method in STATE_CHANGING and path.startswith("/api/"):
            problem = _body_type_problem(headers, BODY_MEDIA_TYPES.get(path, JSON))
            if problem is not None:
                await _send_json(send, 415, problem)
                return
        await self.app(scope, receive, send)

    async def _let_in(
        self, scope: Scope, receive: Receive, send: Send, headers: Headers, *, changes: bool
    ) -> bool:
        """Whether the request's credentials let it in; if not, it has been answered.

        Args:
            changes: The request may change something and says no ``Origin``.
        """
        assert self.token is not None
        method = scope.get("method", "GET")
        path: str = scope["path"]
        client = client_address(scope)
        cookie_name = cookie_name_for(scope)
        given = bearer_token(headers)
        if (given is not None or (path == LOGIN_PATH and method == "POST")) and not (
            scope["type"] == "http" and is_stop_request(method, path)
        ):
            wait = self.attempts.retry_after(client)
            if wait:  # the token is not even compared: no answer tells right from wrong
                await _refuse_throttled(scope, receive, send, headers, wait)
                return False
        if path in self.public_paths:
            return True
        found = credential(
            headers, token=self.token, sessions=self.sessions, cookie_name=cookie_name
        )
        if found == "bearer":
            return True
        if found == "session":
            if changes:
                message = (
                    "a request authenticated by the session cookie must say Origin (browsers "
                    "do); raw clients send 'Authorization: Bearer <token>'"
                )
                await _refuse(scope, receive, send, 403, message)
                return False
            return True
        if given is not None:
            self.attempts.failed(client)
        await _refuse_unauthenticated(scope, receive, send, headers, cookie_name)
        return False


def _one(door: FrontDoor) -> str:
    return " or ".join(f"http://{h}/" for h in sorted(door.trusted_hosts or ()))


def _body_type_problem(headers: Headers, allowed: frozenset[str]) -> str | None:
    """Why this body's ``Content-Type`` is refused, or None. A request without a body needs
    none (``curl -X POST .../studio/stop``)."""
    declared = headers.get("content-type")
    media_type = (declared or "").split(";", 1)[0].strip().lower()
    if media_type in allowed:
        return None
    has_body = headers.get("content-length", "0") != "0" or "transfer-encoding" in headers
    if declared is None and not has_body:
        return None
    wanted = " or ".join(f"'Content-Type: {m}'" for m in sorted(allowed))
    got = f"'{declared}'" if declared is not None else "no Content-Type"
    return f"unsupported Content-Type: send the body with {wanted} (got {got})"


def delete_cookie_header(cookie_name: str) -> bytes:
    """A ``Set-Cookie`` value that deletes the session cookie ``cookie_name``."""
    return f"{cookie_name}=; Max-Age=0; Path=/; HttpOnly; SameSite=Strict".encode()


def _wants_html(scope: Scope, headers: Headers) -> bool:
    return (
        scope["type"] == "http"
        and scope["method"] in ("GET", "POST")
        and "text/html" in headers.get("accept", "")
    )


def _asked_path(scope: Scope) -> str:
    query = scope.get("query_string", b"").decode("latin-1")
    return scope["path"] + (f"?{query}" if query else "")


async def _refuse_unauthenticated(
    scope: Scope, receive: Receive, send: Send, headers: Headers, cookie_name: str
) -> None:
    stale = (
        [(b"set-cookie", delete_cookie_header(cookie_name))]
        if cookie_values(headers, cookie_name)
        else []
    )
    if _wants_html(scope, headers) and scope["method"] == "GET":
        page = login_page(next_path=_asked_path(scope)).encode()
        await send_answer(send, 401, page, b"text/html; charset=utf-8", stale)
        return
    message = (
        "missing or wrong API token: send 'Authorization: Bearer <token>' or log in at "
        f"{LOGIN_PATH}"
    )
    if scope["type"] == "http":
        await _send_json(send, 401, message, stale)
        return
    await _refuse(scope, receive, send, 401, message)


async def _refuse_throttled(
    scope: Scope, receive: Receive, send: Send, headers: Headers, wait: int
) -> None:
    """429 with ``Retry-After`` (the login page saying so, for a browser)."""
    message = throttled_message(wait)
    retry = [(b"retry-after", str(wait).encode())]
    if _wants_html(scope, headers):
        next_path = _asked_path(scope) if scope["method"] == "GET" else "/"
        page = login_page(next_path=next_path, message=message[0].upper() + message[1:] + ".")
        await send_answer(send, 429, page.encode(), b"text/html; charset=utf-8", retry)
        return
    if scope["type"] == "http":
        await _send_json(send, 429, message, retry)
        return
    await _refuse(scope, receive, send, 429, message)


async def _refuse(scope: Scope, receive: Receive, send: Send, status: int, message: str) -> None:
    if scope["type"] == "http":
        await _send_json(send, status, message)
        return
    # A websocket refused before its handshake: uvicorn answers 403 (the ASGI
    # ``websocket.http.response`` alternative makes uvicorn log a spurious error).
    await receive()  # websocket.connect
    await send({"type": "websocket.close", "code": 1008, "reason": message[:120]})


async def _send_json(
    send: Send, status: int, message: str, extra: list[tuple[bytes, bytes]] | None = None
) -> None:
    headers = [(b"www-authenticate", b"Bearer")] if status == 401 else []
    await send_error(send, status, message, headers + (extra or []))
