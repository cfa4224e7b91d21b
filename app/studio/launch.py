"""Building the viser studio while the REST API already answers (``python -m app serve``).

The API listens as soon as its routes exist; the studio (viser, its scene and panels, about a
second of a fresh process) is built on a thread meanwhile, and the device's control loop starts
only once the studio is up, collision guard and all. Until then ``/studio/`` answers a page
that reloads itself and ``/api/v1/studio`` answers 503 "starting" (both with ``Retry-After``).
A studio that fails to start (a serial bridge that does not answer, say) stops the server.

The thread that builds the studio lives until the server stops and stops the studio itself:
processes it starts (the serial link's) are tied to it by their parent-death signal, which
Linux sends when the creating thread ends, not the process.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Generic, TypeVar

S = TypeVar("S")


class StudioLaunch(Generic[S]):
    """Runs ``build`` on a background thread that then waits for :meth:`stop` and runs
    ``close`` on what it made.

    Args:
        build: Makes and starts the studio (blocking).
        close: Stops what ``build`` made (at server shutdown, on the same thread).
        on_failure: Called with the exception if ``build`` raises (on the launch thread).
    """

    def __init__(
        self,
        *,
        build: Callable[[], S],
        close: Callable[[S], None],
        on_failure: Callable[[BaseException], None],
    ) -> None:
        self._build = build
        self._close = close
        self._on_failure = on_failure
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="studio-launch", daemon=True)
        self.ready = threading.Event()
        """Set once the studio is up."""
        self.failed: BaseException | None = None
        """Why the studio did not start, or None."""

    def start(self) -> None:
        """Start building in the background."""
        self._thread.start()

    def stop(self, *, wait_for_build: bool = True) -> None:
        """Stop the studio and wait until it is stopped; idempotent.

        Args:
            wait_for_build: Wait for a build under way to end (then stop what it made).
                False returns at once while it builds (a server stopped while it starts
                exits at once); the build then closes what it made when it ends.
        """
        self._stop.set()
        if self._thread.ident is None:
            return
        if wait_for_build or self.ready.is_set() or self.failed is not None:
            self._thread.join()

    def _run(self) -> None:
        try:
            built = self._build()
        except BaseException as exc:  # reported to the server, which stops
            self.failed = exc
            self._on_failure(exc)
            return
        self.ready.set()
        self._stop.wait()
        self._close(built)
