"""Where the runner's chunks run, behind one interface: the local process pool
(:class:`LocalChunks`) or an existing Dask distributed cluster (:class:`DaskChunks`).

The runner (:mod:`app.jobs.runner`) keeps the jobs' books: which chunk is in flight on which
future, what is stored, what failed. An executor runs chunks and says what happened to the
ones in flight when it could not run them: a local worker died (every chunk in flight is lost,
:class:`WorkersLost`), the Dask scheduler went away (the chunks in flight are queued again), or
a cancel could only be honoured by replacing the local pool (the other jobs' chunks in flight
are queued again). Both executors are driven by the runner's one dispatcher thread.
"""

from __future__ import annotations

import functools
import logging
import multiprocessing
import os
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor, Future, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Literal

from app.jobs.dask_chunks import interrupt_job, run_interruptible
from app.jobs.kind import EncodedChunk, Payload
from app.jobs.worker_process import prepare_worker, run_chunk
from app.process.startup import WORKERS_AFTER_LIMIT
from app.process.warm_up import warm_up
from core import IKMethod

log = logging.getLogger(__name__)

Chunk = tuple[str, str, Payload, str | None]
"""What a worker runs: (kind name, robot JSON, the chunk's payload, the carry JSON or None)."""

Availability = Literal["ready", "waiting", "lost", "reconnected"]
"""Whether chunks can be submitted now: "ready"; "reconnected" (ready again after a loss);
"lost" (just lost: every chunk in flight is gone and will not report); "waiting"."""

_RECONNECT_DELAYS = (0.5, 1.0, 2.0, 4.0, 8.0)
"""Seconds between reconnection attempts to a lost Dask scheduler (then the last, repeated)."""


class WorkersLost(Exception):
    """A local worker died: every chunk in flight is lost; the pool was replaced.

    Attributes:
        reason: What died and, with a memory cap, the likely cause (for the jobs' errors).
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def describe(exc: BaseException) -> str:
    """``Type: message`` of an exception (the type alone when it has no message)."""
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class ChunkExecutor(ABC):
    """Runs chunks for the runner's dispatcher thread."""

    @abstractmethod
    def start(self) -> None:
        """Make the executor (called on the dispatcher thread: local workers die with it).

        Raises:
            Exception: it cannot be made (e.g. the Dask scheduler is unreachable at start).
        """

    @abstractmethod
    def tick(self) -> None:
        """Called once the runner has started and then on every dispatcher step: the local
        workers spawn when they are due; the Dask workers warm up the first time."""

    @abstractmethod
    def availability(self) -> Availability:
        """Whether chunks can be submitted now (see :data:`Availability`)."""

    @abstractmethod
    def submit(self, job_id: str, chunk: Chunk, *, light: bool) -> Future[EncodedChunk]:
        """Run ``chunk`` of job ``job_id``; ``light``: of a kind that may run in this process.

        Raises:
            WorkersLost: a local worker had died (the pool was replaced).
        """

    @abstractmethod
    def failed(self, future: Future[EncodedChunk], exc: BaseException) -> str | None:
        """Why the chunk of ``future`` failed with ``exc``, or None when it did not fail by
        itself (the Dask scheduler went away: the chunk is queued again).

        Raises:
            WorkersLost: a local worker died under it (the pool was replaced).
        """

    @abstractmethod
    def cancel(self, job_ids: Sequence[str], futures: Iterable[Future[EncodedChunk]]) -> bool:
        """Stop the chunks of cancelled jobs (``futures``: theirs in flight).

        Returns:
            True when the executor had to drop every chunk in flight to do so (the local pool
            was replaced): the other jobs' chunks in flight are to be queued again.
        """

    @abstractmethod
    def shutdown(self) -> None:
        """Stop at once; chunks in flight are abandoned (they are redone after a restart)."""

    @property
    def worker_ready(self) -> bool:
        """Whether a local worker has warmed up since the start."""
        return False


class LocalChunks(ChunkExecutor):
    """Chunks on a local pool of spawned worker processes, or on a thread of this process.

    Args:
        robot_json: The server's robot (robot-file JSON) the workers warm up for.
        warm_up_combos: (target kind, method) pairs each worker loads at start.
        max_workers: Pool size.
        memory_limit_mb: Data-segment cap of each worker (MiB); None: no cap.
        in_process: One thread of this process instead of a pool.
        in_server_until_ready: Light chunks run on a thread of this process, one at a time,
            until the first worker has warmed up.
        workers_after: With ``in_server_until_ready``, the workers spawn once this is set, or
            :data:`WORKERS_AFTER_LIMIT` s after the start, or as soon as a chunk needs one;
            None: at start.
        stopping: Set when the runner stops: a broken pool is then not replaced.
    """

    def __init__(
        self,
        *,
        robot_json: str,
        warm_up_combos: Sequence[tuple[str, IKMethod]],
        max_workers: int,
        memory_limit_mb: int | None,
        in_process: bool,
        in_server_until_ready: bool,
        workers_after: threading.Event | None,
        stopping: threading.Event,
    ) -> None:
        self.robot_json = robot_json
        self.warm_up_combos = tuple(warm_up_combos)
        self.max_workers = max_workers
        self.memory_limit_mb = memory_limit_mb
        self.in_process = in_process
        self.in_server_until_ready = in_server_until_ready and not in_process
        self.workers_after = workers_after if self.in_server_until_ready else None
        self._stopping = stopping
        self._executor: Executor | None = None
        self._spawn_due = 0.0  # monotonic time the deferred workers spawn at the latest
        self._spawned = False
        self._worker_was_ready = False  # it only ever turns True
        self._warm_ups: list[Future[int]] = []  # one per worker: done once it is warm
        self._in_server: Future[EncodedChunk] | None = None  # the chunk on a thread here
        self.ran_in_server = 0
        """Chunks run in this process because no worker was ready yet."""

    def start(self) -> None:
        self._executor = self._make_executor()
        self._spawn_due = time.monotonic() + WORKERS_AFTER_LIMIT

    def _make_executor(self) -> Executor:
        if self.in_process:
            return ThreadPoolExecutor(max_workers=1, thread_name_prefix="job-chunk")
        return ProcessPoolExecutor(
            max_workers=self.max_workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=functools.partial(
                prepare_worker, parent_pid=os.getpid(), memory_limit_mb=self.memory_limit_mb
            ),
            initargs=(self.robot_json, self.warm_up_combos),
        )

    def tick(self) -> None:
        """Spawn the workers once ``workers_after`` is set or its time limit passed."""
        if self._spawned:
            return
        after = self.workers_after
        if after is None or after.is_set() or time.monotonic() >= self._spawn_due:
            self._spawn_workers()

    def _spawn_workers(self) -> None:
        """Spawn (and warm up) every worker now; a warm-up is done once its worker is ready."""
        self._spawned = True
        if isinstance(self._executor, ProcessPoolExecutor):
            self._warm_ups = [self._executor.submit(os.getpid) for _ in range(self.max_workers)]

    def availability(self) -> Availability:
        return "ready"

    def submit(self, job_id: str, chunk: Chunk, *, light: bool) -> Future[EncodedChunk]:
        assert self._executor is not None
        if light and self._may_run_in_server():
            return self._run_in_server(chunk)
        if not self._spawned:
            self._spawn_workers()  # deferred workers: this chunk needs one now
        try:
            return self._executor.submit(run_chunk, *chunk)
        except BrokenProcessPool:
            raise self._replaced() from None

    def _may_run_in_server(self) -> bool:
        """No worker has been ready yet and no other chunk runs here."""
        if not self.in_server_until_ready or self.worker_ready:
            return False
        return self._in_server is None or self._in_server.done()

    @property
    def worker_ready(self) -> bool:
        if not self._worker_was_ready:
            warm_ups = list(self._warm_ups)
            self._worker_was_ready = any(
                w.done() and not w.cancelled() and w.exception() is None for w in warm_ups
            )
        return self._worker_was_ready

    def _run_in_server(self, chunk: Chunk) -> Future[EncodedChunk]:
        """``run_chunk(*chunk)`` on a daemon thread of this process (a thread that cannot be
        stopped must not keep the process from exiting)."""
        future: Future[EncodedChunk] = Future()
        future.set_running_or_notify_cancel()

        def run() -> None:
            try:
                future.set_result(run_chunk(*chunk))
            except BaseException as exc:  # reported through the future, as a pool's would be
                future.set_exception(exc)

        self._in_server = future
        self.ran_in_server += 1
        threading.Thread(target=run, name="job-chunk-in-server", daemon=True).start()
        return future

    def failed(self, future: Future[EncodedChunk], exc: BaseException) -> str | None:
        if isinstance(exc, BrokenProcessPool):
            raise self._replaced()
        return describe(exc)

    def cancel(self, job_ids: Sequence[str], futures: Iterable[Future[EncodedChunk]]) -> bool:
        # A thread here cannot be stopped: its result is dropped when it finishes.
        in_pool = [f for f in futures if f is not self._in_server]
        if all(f.cancel() for f in in_pool) or not isinstance(self._executor, ProcessPoolExecutor):
            return False
        # A process pool cannot stop one task: replace the pool, killing its workers.
        self._replace()
        return True

    def _replaced(self) -> WorkersLost:
        """The pool replaced after a worker died, and why it died."""
        reason = self._worker_death()
        self._replace()
        return WorkersLost(reason)

    def _replace(self) -> None:
        if self._stopping.is_set():
            return
        old = self._executor
        self._executor = self._make_executor()
        self._spawn_workers()
        if isinstance(old, ProcessPoolExecutor):
            _terminate_pool(old)

    def _worker_death(self) -> str:
        """Why the pool broke: a worker's exit, and the memory cap when one is set."""
        processes = (getattr(self._executor, "_processes", None) or {}).values()
        codes = sorted({p.exitcode for p in processes if p.exitcode is not None})
        how = "a worker process died"
        if codes:
            how += f" (exit code {', '.join(str(c) for c in codes)})"
        if self.memory_limit_mb is not None:
            how += (
                f"; most likely the job needed more than a worker's memory limit of "
                f"{self.memory_limit_mb} MiB: ask for less (fewer modules, steps or targets)"
            )
        return how

    def shutdown(self) -> None:
        executor, self._executor = self._executor, None
        if isinstance(executor, ProcessPoolExecutor):
            _terminate_pool(executor)
        elif executor is not None:
            executor.shutdown(wait=False)


class DaskChunks(ChunkExecutor):
    """Chunks on an existing Dask distributed cluster; a lost scheduler is reconnected to with
    backoff, and a cancel stops the job's chunks running on its workers
    (:mod:`app.jobs.dask_chunks`).

    Args:
        scheduler: "tcp://HOST:PORT" of the Dask scheduler.
        robot_json: The server's robot (robot-file JSON) the workers warm up for.
        warm_up_combos: (target kind, method) pairs each worker loads.
    """

    def __init__(
        self, scheduler: str, *, robot_json: str, warm_up_combos: Sequence[tuple[str, IKMethod]]
    ) -> None:
        self.scheduler = scheduler
        self.robot_json = robot_json
        self.warm_up_combos = tuple(warm_up_combos)
        self._client: Any = None
        self._executor: Executor | None = None
        self._reconnect_attempt = 0
        self._reconnect_at = 0.0
        self._warmed_up = False

    def start(self) -> None:
        from distributed import Client

        self._client = Client(self.scheduler, timeout="20s", set_as_default=False)
        self._executor = self._client.get_executor(pure=False)

    def tick(self) -> None:
        if not self._warmed_up:
            self._warmed_up = True
            self._warm_up()

    def _warm_up(self) -> None:
        if self._client is None:
            return
        try:
            self._client.run(warm_up, self.robot_json, self.warm_up_combos)
        except Exception as exc:  # a worker without the kernels still works, slower
            log.warning("dask warm-up failed: %s", describe(exc))

    def availability(self) -> Availability:
        """Ready while the client runs; notices a lost scheduler and reconnects."""
        client = self._client
        if client is not None and client.status == "running" and self._executor is not None:
            return "ready"
        if self._executor is not None:
            log.warning(
                "lost the Dask scheduler %s; chunks in flight are queued again", self.scheduler
            )
            self._executor = None
            self._close_client()
            self._reconnect_at = 0.0
            return "lost"
        if time.monotonic() < self._reconnect_at:
            return "waiting"
        from distributed import Client

        try:
            client = Client(self.scheduler, timeout="3s", set_as_default=False)
        except Exception as exc:
            delay = _RECONNECT_DELAYS[min(self._reconnect_attempt, len(_RECONNECT_DELAYS) - 1)]
            self._reconnect_attempt += 1
            self._reconnect_at = time.monotonic() + delay
            log.info("Dask scheduler %s unreachable (%s)", self.scheduler, describe(exc))
            return "waiting"
        log.warning("reconnected to the Dask scheduler %s", self.scheduler)
        self._client = client
        self._executor = client.get_executor(pure=False)
        self._reconnect_attempt = 0
        self._warm_up()
        return "reconnected"

    @property
    def connected(self) -> bool:
        """Whether the executor is connected to the scheduler now (without reconnecting)."""
        return self._executor is not None

    def submit(self, job_id: str, chunk: Chunk, *, light: bool) -> Future[EncodedChunk]:
        assert self._executor is not None
        return self._executor.submit(run_interruptible, job_id, *chunk)

    def failed(self, future: Future[EncodedChunk], exc: BaseException) -> str | None:
        client = self._client
        status = getattr(future, "status", None)
        if client is None or client.status != "running" or status in ("lost", "cancelled"):
            return None  # the scheduler went away, not the chunk: queued again
        return describe(exc)

    def cancel(self, job_ids: Sequence[str], futures: Iterable[Future[EncodedChunk]]) -> bool:
        # Cancelling a Dask future only drops its result; the worker would compute on.
        for future in futures:
            future.cancel()
        if job_ids and self._client is not None:
            try:
                for job_id in job_ids:
                    self._client.run(interrupt_job, job_id, on_error="ignore")
            except Exception as exc:  # a lost scheduler is noticed by the next availability()
                log.warning("stopping cancelled chunks on Dask: %s", describe(exc))
        return False

    def shutdown(self) -> None:
        executor, self._executor = self._executor, None
        if executor is not None:  # Dask's ClientExecutor cancels pending futures itself
            executor.shutdown(wait=False)
        self._close_client()

    def _close_client(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            try:
                client.close(timeout=2)
            except Exception as exc:  # a client whose scheduler is gone may fail to close
                log.debug("closing the Dask client: %s", describe(exc))


def _terminate_pool(executor: ProcessPoolExecutor) -> None:
    """Shut a process pool down without waiting for its tasks: its workers are terminated."""
    processes = list((getattr(executor, "_processes", None) or {}).values())
    executor.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5.0)
        if process.is_alive():
            process.kill()
