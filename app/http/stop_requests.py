"""The e-stop's way through the server: which requests are stops, and the threads they run on.

A stop only makes the arm safer, so nothing that protects the server from its clients may hold
one back: the connection budget always admits it (:mod:`app.http.server_limits`), the wait
after wrong tokens does not apply to it (:mod:`app.http.front_door`; it still needs the token
or a session when the server has a token), it is executed while the studio is still being
built (the controller exists from the start), and it runs on threads of its own rather than
waiting behind other requests for one of the shared pool's.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import anyio
import anyio.to_thread

if TYPE_CHECKING:
    from app.live.port import StudioPort

STOP_PATHS = frozenset({"/api/v1/device/stop", "/api/v1/studio/stop"})
"""The routes that e-stop the arm (``POST``)."""

STOP_THREADS = 2
"""Threads a router's stops run on, apart from the pool every other request shares."""


def is_stop_request(method: str, path: str) -> bool:
    """Whether ``method path`` (path without its query) asks for an e-stop."""
    return method == "POST" and path in STOP_PATHS


def stop_threads() -> anyio.CapacityLimiter:
    """A limiter of :data:`STOP_THREADS` threads for one router's stops (one per server: an
    anyio limiter belongs to the event loop that first uses it)."""
    return anyio.CapacityLimiter(STOP_THREADS)


async def stop_and_read(studio: StudioPort, *, threads: anyio.CapacityLimiter) -> dict[str, Any]:
    """E-stop ``studio`` on one of ``threads``; returns its state afterwards (SI units)."""

    def stop() -> dict[str, Any]:
        studio.stop()
        return studio.state()

    return await anyio.to_thread.run_sync(stop, limiter=threads)
