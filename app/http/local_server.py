"""Serving the API from a background thread on a loopback port (benchmarks, tests, tools)."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import uvicorn
from fastapi import FastAPI

from app.http.server_limits import HEADER_TIMEOUT, MAX_CONNECTIONS, MAX_REQUESTS, uvicorn_limits


def loopback_socket(port: int = 0) -> socket.socket:
    """A TCP socket bound to 127.0.0.1:``port`` (0: a free port the kernel picks) and listening,
    for :func:`serve_in_thread`: its port is known, and owned, before the app is built (a
    client that connects while the server starts waits in the backlog)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # accepted sockets inherit it
    try:
        sock.bind(("127.0.0.1", port))
        sock.listen(2048)
    except OSError:
        sock.close()
        raise
    return sock


@contextmanager
def serve_in_thread(
    app: FastAPI,
    *,
    sock: socket.socket | None = None,
    lifespan: bool = True,
    startup_timeout: float = 60.0,
    header_timeout: float = HEADER_TIMEOUT,
    max_connections: int = MAX_CONNECTIONS,
    max_requests: int = MAX_REQUESTS,
) -> Iterator[str]:
    """Serve ``app`` with uvicorn on 127.0.0.1 until the block ends; yields the base URL.

    Args:
        app: The ASGI app.
        sock: A listening socket from :func:`loopback_socket`, closed when the block ends;
            None binds a free port.
        lifespan: Run the app's lifespan (the job runner); False serves requests only.
        startup_timeout: Seconds to wait for the server (and lifespan) to start.
        header_timeout: Seconds a connection may take to send a request's headers.
        max_connections: Open connections beyond which the longest idle one is closed.
        max_requests: Requests in progress beyond which new ones but an e-stop answer 503.
    """
    sock = sock or loopback_socket()
    url = f"http://127.0.0.1:{sock.getsockname()[1]}"
    config = uvicorn.Config(
        app,
        log_level="warning",
        lifespan="on" if lifespan else "off",
        access_log=False,
        **uvicorn_limits(
            header_timeout=header_timeout,
            max_connections=max_connections,
            max_requests=max_requests,
        ),
    )
    server = uvicorn.Server(config)
    thread = threading.Thread(
        target=server.run, kwargs={"sockets": [sock]}, name="api-server", daemon=True
    )
    thread.start()
    deadline = time.monotonic() + startup_timeout
    try:
        while not server.started:
            if not thread.is_alive():
                raise RuntimeError("the API server stopped during startup")
            if time.monotonic() > deadline:
                raise TimeoutError(f"the API server did not start within {startup_timeout} s")
            time.sleep(0.02)
        yield url
    finally:
        server.should_exit = True
        thread.join(timeout=60.0)
        sock.close()
