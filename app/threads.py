"""The product's background threads: one way to start and stop a daemon worker."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterator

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


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C (SIGINT) in this process for the duration, when called on the main thread.

    Child processes started meanwhile inherit the ignored disposition from the start, so a
    Ctrl-C that reaches the whole process group while they import cannot print their
    tracebacks; the parent, which stops them, handles it again right after.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
