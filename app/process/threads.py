"""The product's background threads: one way to start and stop a daemon worker."""

from __future__ import annotations

import multiprocessing.resource_tracker
import signal
import threading
from collections.abc import Callable

STOP_TIMEOUT = 2.0
"""Seconds :meth:`StoppableThread.stop` waits for the worker to finish its current step."""


class StoppableThread:
    """A daemon thread running ``target(stop)`` until :meth:`stop` sets ``stop``.

    ``target`` must return soon after the event is set (wait on it instead of sleeping).
    :meth:`start` is idempotent; a stopped thread can be started again.

    Args:
        target: The worker; gets the stop event.
        name: Thread name (shown in stack dumps).
    """

    def __init__(self, target: Callable[[threading.Event], None], *, name: str) -> None:
        self._target = target
        self._name = name
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()

    @property
    def running(self) -> bool:
        """True between :meth:`start` and :meth:`stop`."""
        return self._thread is not None

    def start(self) -> bool:
        """Start the worker; False when it was already running."""
        with self._lock:
            if self._thread is not None:
                return False
            self._stop.clear()
            self._thread = threading.Thread(
                target=self._target, args=(self._stop,), name=self._name, daemon=True
            )
            self._thread.start()
            return True

    def stop(self, *, timeout: float = STOP_TIMEOUT) -> None:
        """Ask the worker to stop and wait up to ``timeout`` seconds for it."""
        self._stop.set()
        with self._lock:
            thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout)


class PeriodicThread(StoppableThread):
    """A daemon thread calling ``tick()`` every ``period`` seconds until stopped.

    Args:
        tick: Called from the thread; exceptions of the types in ``skip`` are passed to
            ``on_error`` (default: ignored) and the thread keeps going.
        period: Seconds between calls (s).
        name: Thread name.
        skip: Exception types a tick may raise without ending the thread.
        on_error: Called with each skipped exception.
    """

    def __init__(
        self,
        tick: Callable[[], object],
        *,
        period: float,
        name: str,
        skip: tuple[type[Exception], ...] = (),
        on_error: Callable[[Exception], None] | None = None,
    ) -> None:
        def run(stop: threading.Event) -> None:
            while not stop.wait(period):
                try:
                    tick()
                except skip as exc:
                    if on_error is not None:
                        on_error(exc)

        super().__init__(run, name=name)


def hold_sigint_for_children() -> None:
    """Block Ctrl-C (SIGINT) in the calling thread, so processes it spawns start with it held.

    A spawned worker inherits the mask: a Ctrl-C that reaches the whole process group while
    the worker still imports stays pending until the worker ignores SIGINT, and is then
    discarded, so it cannot print a traceback. The server's main thread still gets it.
    Call at the start of a thread that spawns workers (never on the main thread).
    """
    # Launching the resource tracker unblocks SIGINT in the calling thread: launch it first.
    multiprocessing.resource_tracker.ensure_running()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
