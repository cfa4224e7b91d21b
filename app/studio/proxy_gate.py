"""The studio's internal viser port answers only the front door's proxy.

The browser never talks to viser directly: ``python -m app serve`` binds viser to 127.0.0.1 on
an internal port and the FastAPI app (the one public port) proxies its page and websocket. Any
page in the operator's browser can still open ``ws://127.0.0.1:<internal port>`` (websockets
have no CORS), and so can any local process, so :func:`require_proxy_secret` makes that port
refuse (HTTP 403, before the websocket handshake) every request that does not carry
:data:`PROXY_SECRET_HEADER` with a per-process random secret only the proxy knows.
"""

from __future__ import annotations

import gc
import hmac
import http
import secrets
from typing import TYPE_CHECKING

from websockets.asyncio.server import Server, ServerConnection
from websockets.http11 import Request

if TYPE_CHECKING:
    import viser

PROXY_SECRET_HEADER = "X-Origami-Proxy"
"""Request header carrying the proxy's secret to the internal viser port."""


def new_proxy_secret() -> str:
    """A fresh random secret (URL-safe text, 256 bits)."""
    return secrets.token_urlsafe(32)


def require_proxy_secret(server: viser.ViserServer, secret: str) -> None:
    """Make ``server``'s port refuse every request without ``secret`` in
    :data:`PROXY_SECRET_HEADER` (403 before the websocket handshake, and for its HTTP page).

    Connections already open (none in practice: the port is fresh and not yet announced) are
    aborted, so nothing that came in before the gate stays connected.

    Raises:
        RuntimeError: viser's websocket server could not be found (then the studio must not
            be served).
    """
    ws_server = _websocket_server_on(server.get_port())
    viser_process_request = ws_server.process_request

    def gate(connection: ServerConnection, request: Request) -> object:
        given = request.headers.get(PROXY_SECRET_HEADER, "")
        if not hmac.compare_digest(given.encode(), secret.encode()):
            return connection.respond(
                http.HTTPStatus.FORBIDDEN, "this port only answers the studio's own server\n"
            )
        if viser_process_request is None:
            return None
        return viser_process_request(connection, request)

    # Why this and not something smaller: viser 1.1.1 (pinned) has no authentication hook; its
    # WebsockServer passes its own HTTP handler as ``process_request`` to
    # ``websockets.asyncio.server.serve`` inside its server thread and keeps no reference to
    # the resulting ``Server``. ``Server.process_request`` is websockets' documented hook for
    # refusing a handshake (its ``basic_auth`` is built on it) and is read for every new
    # connection, so wrapping that attribute gates the port without touching viser's private
    # names or patching any module. The ``Server`` is found by the port it listens on.
    ws_server.process_request = gate  # type: ignore[assignment]
    loop = ws_server.get_loop()
    for connection in list(ws_server.handlers):
        loop.call_soon_threadsafe(connection.transport.abort)


def _websocket_server_on(port: int) -> Server:
    """The live websockets ``Server`` listening on ``port`` (viser's)."""
    for candidate in gc.get_objects():
        if not isinstance(candidate, Server):
            continue
        try:
            sockets = candidate.sockets
        except AttributeError:  # not yet attached to its asyncio server
            continue
        if candidate.is_serving() and any(s.getsockname()[1] == port for s in sockets):
            return candidate
    raise RuntimeError(
        f"viser's websocket server on port {port} was not found: the studio cannot be "
        "protected, refusing to serve it"
    )
