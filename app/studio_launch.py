"""Building the viser studio while the REST API already answers (``python -m app serve``).

The API listens as soon as its routes exist; the studio (viser, its scene and panels, about a
second of a fresh process) is built on a thread meanwhile, and the device's control loop starts
only once the studio is up, collision guard and all. Until then ``/studio/`` answers a page
that reloads itself and ``/api/v1/studio`` answers 503 "starting" (both with ``Retry-After``).
A studio that fails to start (a serial bridge that does not answer, say) stops the server.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

log = logging.getLogger(__name__)

S = TypeVar("S")


class StudioLaunch(Generic[S]):
    """Runs ``build`` once on a background thread and keeps what it made for ``stop``.

    Args:
        build: Makes and starts the studio (blocking); what it returns is handed to ``close``.
        close: Stops what ``build`` made (at server shutdown).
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
        self._thread = threading.Thread(target=self._run, name="studio-launch", daemon=True)
        self._built: S | None = None
        self.ready = threading.Event()
        """Set once the studio is up."""
        self.failed: BaseException | None = None
        """Why the studio did not start, or None."""

    def start(self) -> None:
        """Start building in the background."""
        self._thread.start()

    def stop(self) -> None:
        """Wait for a build under way to end, then stop what it made (idempotent)."""
        if self._thread.ident is not None:
            self._thread.join()
        built, self._built = self._built, None
        if built is not None:
            self._close(built)

    def _run(self) -> None:
        try:
            self._built = self._build()
        except BaseException as exc:  # reported to the server, which stops
            self.failed = exc
            self._on_failure(exc)
            return
        self.ready.set()
