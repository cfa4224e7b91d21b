"""The bounded pool that runs the API's CPU-heavy work (IK, trajectories, FK batches, growth,
insertion planning, SVG parsing, LED plans) off the event loop.

Threads, not processes: each task spends its time in compiled kernels and numpy between short
Python steps, so the event loop gets the interpreter back every switch interval (5 ms) and
cheap routes (``GET /robot``) keep answering; a process per task would add pickling of the
robot and results and a kernel load per worker. ``benchmarks/api_soak.py`` measures the
latency of cheap routes while the pool is busy.

A task waits for a worker at most while ``max_waiting`` others wait (else 503 "busy"), and a
request answers 503 after ``timeout`` seconds; the cost limits of the request models (SVG
size, IK iterations x restarts, steps, targets) bound how long the abandoned work runs on.
"""

from __future__ import annotations

import asyncio
import functools
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Any, TypeVar

from fastapi import HTTPException

T = TypeVar("T")

DEFAULT_TIMEOUT = 30.0
"""Seconds a heavy request may take before it answers 503."""

DEFAULT_MAX_WAITING = 64
"""Heavy requests that may wait for a worker before new ones answer 503."""


class ComputePool:
    """A bounded thread pool for CPU-heavy request work.

    Args:
        workers: Worker threads; default the number of cores (at least 2).
        max_waiting: Tasks allowed to wait for a worker; beyond that requests answer 503.
        timeout: Seconds a request waits for its result before answering 503.
    """

    def __init__(
        self,
        *,
        workers: int | None = None,
        max_waiting: int = DEFAULT_MAX_WAITING,
        timeout: float = DEFAULT_TIMEOUT,
    ) -> None:
        self.workers = workers or max(2, os.cpu_count() or 1)
        self.max_waiting = max_waiting
        self.timeout = timeout
        self._executor = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="compute")
        self._lock = threading.Lock()
        self._pending = 0  # submitted and not finished (running + waiting)

    @property
    def pending(self) -> int:
        """Tasks submitted and not yet finished (running or waiting)."""
        return self._pending

    async def run(self, function: Callable[..., T], /, *args: Any, **kwargs: Any) -> T:
        """``function(*args, **kwargs)`` on a worker thread; its exceptions propagate.

        Raises:
            HTTPException: 503 when too many tasks wait, or when the result takes longer than
                ``timeout`` (the task runs on to its end; its result is dropped).
        """
        with self._lock:
            if self._pending >= self.workers + self.max_waiting:
                raise HTTPException(
                    status_code=503,
                    detail=f"server busy: {self._pending} heavy requests in progress; retry later",
                    headers={"Retry-After": "1"},
                )
            self._pending += 1
        loop = asyncio.get_running_loop()
        try:
            future = loop.run_in_executor(
                self._executor, functools.partial(function, *args, **kwargs)
            )
        except BaseException:
            self._done()
            raise
        future.add_done_callback(lambda _: self._done())
        try:
            return await asyncio.wait_for(asyncio.shield(future), self.timeout)
        except TimeoutError:
            future.add_done_callback(_drop_result)
            raise HTTPException(
                status_code=503,
                detail=f"the computation took longer than {self.timeout:g} s; ask for less "
                "(fewer targets, steps or iterations) or submit a batch job",
            ) from None

    def _done(self) -> None:
        with self._lock:
            self._pending -= 1

    def shutdown(self) -> None:
        """Stop taking tasks; running ones finish in the background."""
        self._executor.shutdown(wait=False, cancel_futures=True)


def _drop_result(future: asyncio.Future[Any]) -> None:
    if not future.cancelled():
        future.exception()  # retrieved, so asyncio does not log it as never retrieved
