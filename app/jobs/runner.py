"""The job runner: takes queued jobs from the store and runs their chunks on an executor.

By default chunks run on a local process pool sized to the cores (workers are spawned and
warmed up: they load the IK kernels from the shared kernel cache, or compile them once per
worker, not per chunk); with
``dask_scheduler="tcp://HOST:PORT"`` they run on an existing Dask distributed cluster. One
dispatcher thread plans jobs, keeps a bounded window of chunks in flight, stores each finished
chunk (progress) and notices cancellations.

With ``in_server_until_ready`` (the server's runner, while the kernel cache is on), a chunk of
a light kind (:attr:`JobKind.light`: ik_batch, ik_trajectory) that comes before any local
worker has warmed up runs on a thread of this process instead, one at a time: the kernels load
from the cache in milliseconds, so a job submitted right after the server starts need not wait
a second or two for a worker to spawn. It is the same function on the same arguments, so the
result is the same; what a thread cannot do is stop (a cancelled or interrupted chunk finishes
in the background and its result is dropped) or cap its memory, hence light kinds only.
Once a worker is ready, every chunk goes to the pool.

One runner per database (:mod:`app.jobs.db_lock`). Local workers die with the server, have a
memory cap, and are killed when the job of a chunk they run is cancelled (the pool is replaced
and the other jobs' chunks in flight are queued again). When the Dask scheduler is lost, the
chunks in flight are queued again, the jobs show "waiting for the Dask scheduler", and the
runner reconnects with backoff. Cancelling a job stops its chunks running on Dask workers too
(:mod:`app.jobs.dask_chunks`).

A chunk counts as finished only once the store holds it, and a job is done only with all of
them stored (:meth:`JobStore.finish` counts them); a chunk, plan or result the database cannot
take (a full disk) fails its job with the cause.
"""

from __future__ import annotations

import functools
import json
import logging
import multiprocessing
import os
import sqlite3
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    Executor,
    Future,
    ProcessPoolExecutor,
    ThreadPoolExecutor,
    wait,
)
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any

from app.jobs.dask_chunks import interrupt_job, run_interruptible
from app.jobs.db_lock import DatabaseLock
from app.jobs.kind import ArrayJobKind, EncodedChunk, JobKind, JsonJobKind, Payload
from app.jobs.registry import JOB_KINDS
from app.jobs.store import ChunksMissingError, ClaimedJob, JobStore, database_error_text
from app.jobs.worker import DEFAULT_WARM_UP, encode_json, robot_from_json, warm_up
from app.jobs.worker_process import DEFAULT_MEMORY_LIMIT_MB, prepare_worker, run_chunk
from app.process.startup import WORKERS_AFTER_LIMIT
from app.process.threads import hold_sigint_for_children
from core import IKMethod, Robot, robot_to_dict
from core.kernel_cache import remove_orphaned_builds

log = logging.getLogger(__name__)

CHECKPOINT_INTERVAL = 0.5
"""Seconds between the runner's checkpoints of the job store's write-ahead log."""

WAITING_FOR_DASK = "waiting for the Dask scheduler"
"""The note a running job shows while the Dask scheduler is unreachable."""

_RECONNECT_DELAYS = (0.5, 1.0, 2.0, 4.0, 8.0)
"""Seconds between reconnection attempts to a lost Dask scheduler (then the last, repeated)."""


@dataclass
class _ActiveJob:
    id: str
    kind: JobKind
    robot: Robot
    robot_json: str
    params: dict[str, Any]
    payloads: list[Payload]
    results: dict[int, EncodedChunk]
    in_flight: dict[Future[EncodedChunk], int] = field(default_factory=dict)

    def pending(self) -> list[int]:
        busy = set(self.in_flight.values())
        return [i for i in range(len(self.payloads)) if i not in self.results and i not in busy]

    def complete(self) -> bool:
        return len(self.results) == len(self.payloads)


def _describe(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class JobRunner:
    """Runs the store's jobs in the background.

    Args:
        store: The job store.
        robot: The server's robot (used to warm up workers).
        kinds: Job kinds by name.
        dask_scheduler: "tcp://HOST:PORT" of an existing Dask scheduler; None for the local
            process pool.
        max_workers: Local pool size; default the number of cores.
        max_active_jobs: Jobs run side by side (their chunks share the workers).
        warm_up_combos: (target kind, method) pairs each worker loads at start.
        poll_interval: Seconds between checks for new jobs and cancellations.
        in_process: Run chunks one at a time on a thread of this process instead of a worker
            pool (no process spawn or warm-up; for small local jobs such as a CLI run).
        memory_limit_mb: Data-segment cap of each local worker (MiB); a chunk that needs more
            fails its job with a message saying so. None: no cap.
        in_server_until_ready: Run chunks on a thread of this process, one at a time, until the
            first local worker has warmed up (see the module's docstring).
        workers_after: With ``in_server_until_ready``, the local workers spawn once this is
            set, or :data:`WORKERS_AFTER_LIMIT` s after the start, or as soon as a chunk needs
            one (as :class:`~app.http.compute.ComputePool`'s); None: at start.
    """

    def __init__(
        self,
        store: JobStore,
        *,
        robot: Robot,
        kinds: Mapping[str, JobKind] = JOB_KINDS,
        dask_scheduler: str | None = None,
        max_workers: int | None = None,
        max_active_jobs: int = 2,
        warm_up_combos: Sequence[tuple[str, IKMethod]] = DEFAULT_WARM_UP,
        poll_interval: float = 0.1,
        in_process: bool = False,
        memory_limit_mb: int | None = DEFAULT_MEMORY_LIMIT_MB,
        in_server_until_ready: bool = False,
        workers_after: threading.Event | None = None,
    ) -> None:
        self.store = store
        self.robot = robot
        self.kinds = kinds
        self.dask_scheduler = dask_scheduler
        self.max_workers = max_workers or os.cpu_count() or 1
        self.max_active_jobs = max_active_jobs
        self.warm_up_combos = tuple(warm_up_combos)
        self.poll_interval = poll_interval
        self.in_process = in_process
        self.memory_limit_mb = memory_limit_mb
        self.in_server_until_ready = in_server_until_ready
        self.workers_after = workers_after if in_server_until_ready else None
        self._spawn_due = 0.0  # monotonic time the deferred workers spawn at the latest
        self._spawned = False
        self._worker_was_ready = False  # it only ever turns True
        self._warm_ups: list[Future[int]] = []  # one per local worker: done once it is warm
        self._in_server: Future[EncodedChunk] | None = None  # the chunk running on a thread here
        self.ran_in_server = 0
        """Chunks run in this process because no local worker was ready yet."""
        self._lock = DatabaseLock(store.path)
        self._ready = threading.Event()
        self._start_error: BaseException | None = None
        self._reconnect_attempt = 0
        self._reconnect_at = 0.0
        self._robot_json = json.dumps(robot_to_dict(robot))
        self._executor: Executor | None = None
        self._client: Any = None
        self._active: dict[str, _ActiveJob] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._checkpointer: threading.Thread | None = None
        self._last_cancel_check = 0.0

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> None:
        """Take the database lock, requeue jobs a previous run left running, start the
        dispatcher and its executor.

        Raises:
            DatabaseInUseError: another runner (server) runs this database's jobs.
        """
        if self._thread is not None:
            return
        self._lock.acquire()
        try:
            remove_orphaned_builds()  # left by workers killed while compiling
            requeued = self.store.requeue_interrupted()
            if requeued:
                log.info("requeued %d interrupted job(s)", requeued)
            self._stop.clear()
            self._ready.clear()
            self._start_error = None
            # The dispatcher thread spawns every worker: they die with it (parent-death signal).
            self._thread = threading.Thread(target=self._loop, name="job-runner", daemon=True)
            self._thread.start()
            self._ready.wait()
            if self._start_error is not None:
                self._thread.join()
                self._thread = None
                raise self._start_error
            self._checkpointer = threading.Thread(
                target=self._checkpoint_loop, name="job-store-checkpoint", daemon=True
            )
            self._checkpointer.start()
        except BaseException:
            self._lock.release()
            raise

    def stop(self) -> None:
        """Stop at once; running jobs stay 'running' in the store and resume on the next start."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=30.0)
            self._thread = None
        if self._checkpointer is not None:
            self._checkpointer.join(timeout=30.0)
            self._checkpointer = None
        executor, self._executor = self._executor, None
        if isinstance(executor, ProcessPoolExecutor):
            # Chunks in flight are redone after a restart, so the workers need not finish them.
            _terminate_pool(executor)
        elif executor is not None:  # Dask's ClientExecutor cancels pending futures itself
            executor.shutdown(wait=False)
        self._close_client()
        self._active.clear()
        self._lock.release()

    def wake(self) -> None:
        """Look at the queue now (call after submitting)."""
        self._wake.set()

    def __enter__(self) -> JobRunner:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _make_executor(self) -> Executor:
        if self.in_process:
            return ThreadPoolExecutor(max_workers=1, thread_name_prefix="job-chunk")
        if self.dask_scheduler is not None:
            from distributed import Client

            self._client = Client(self.dask_scheduler, timeout="20s", set_as_default=False)
            return self._client.get_executor(pure=False)
        executor = ProcessPoolExecutor(
            max_workers=self.max_workers,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=functools.partial(
                prepare_worker, parent_pid=os.getpid(), memory_limit_mb=self.memory_limit_mb
            ),
            initargs=(self._robot_json, self.warm_up_combos),
        )
        return executor

    def _spawn_workers(self) -> None:
        """Spawn (and warm up) every local worker now; a warm-up is done once its worker is
        ready."""
        self._spawned = True
        if isinstance(self._executor, ProcessPoolExecutor):
            self._warm_ups = [self._executor.submit(os.getpid) for _ in range(self.max_workers)]

    def _spawn_workers_when_due(self) -> None:
        """:meth:`_spawn_workers` once ``workers_after`` is set or its time limit passed."""
        if self._spawned:
            return
        after = self.workers_after
        if after is None or after.is_set() or time.monotonic() >= self._spawn_due:
            self._spawn_workers()

    def _close_client(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            try:
                client.close(timeout=2)
            except Exception as exc:  # a client whose scheduler is gone may fail to close
                log.debug("closing the Dask client: %s", _describe(exc))

    # --- dispatcher -----------------------------------------------------------------------

    def _loop(self) -> None:
        hold_sigint_for_children()
        try:
            self._executor = self._make_executor()
        except BaseException as exc:
            self._start_error = exc
            self._ready.set()
            return
        self._ready.set()  # start() returns; the workers spawn meanwhile
        self._spawn_due = time.monotonic() + WORKERS_AFTER_LIMIT
        self._spawn_workers_when_due()
        self._warm_up_dask()
        while not self._stop.is_set():
            try:
                self._spawn_workers_when_due()
                self._step()
            except Exception:
                log.exception("job runner step failed")
                self._stop.wait(1.0)

    def _checkpoint_loop(self) -> None:
        """Copy the store's write-ahead log into its database now and then, so that the
        dispatcher's commits never do it (two fsyncs and megabytes of chunks each time)."""
        while not self._stop.wait(CHECKPOINT_INTERVAL):
            try:
                self.store.checkpoint()
            except Exception as exc:  # a busy or vanished database: try again next time
                log.debug("checkpoint of the job store: %s", _describe(exc))

    def _warm_up_dask(self) -> None:
        if self._client is not None:
            try:
                self._client.run(warm_up, self._robot_json, self.warm_up_combos)
            except Exception as exc:  # a worker without the kernels still works, slower
                log.warning("dask warm-up failed: %s", _describe(exc))

    def _step(self) -> None:
        try:
            self.store.store_failures()  # those a full disk refused before
        except sqlite3.Error as exc:
            log.debug("job failures not stored yet: %s", _describe(exc))
        self._claim()
        if self.dask_scheduler is not None and not self._dask_connected():
            self._wake.wait(self.poll_interval)
            self._wake.clear()
            self._drop_cancelled()
            return
        self._submit()
        futures = [f for job in self._active.values() for f in job.in_flight]
        if futures:
            done, _ = wait(futures, timeout=self.poll_interval, return_when=FIRST_COMPLETED)
        else:
            self._wake.wait(self.poll_interval)
            self._wake.clear()
            done = set()
        for future in done:
            self._collect(future)
        if time.monotonic() - self._last_cancel_check > 0.25 or self._wake.is_set():
            self._drop_cancelled()
        for job in [j for j in self._active.values() if j.complete()]:
            self._finish(job)

    # --- the Dask scheduler ---------------------------------------------------------------

    def _dask_connected(self) -> bool:
        """Whether chunks can go to Dask now; notices a lost scheduler and reconnects."""
        client = self._client
        if client is not None and client.status == "running" and self._executor is not None:
            return True
        if self._executor is not None:
            self._lose_scheduler()
        if time.monotonic() < self._reconnect_at:
            return False
        from distributed import Client

        try:
            client = Client(self.dask_scheduler, timeout="3s", set_as_default=False)
        except Exception as exc:
            delay = _RECONNECT_DELAYS[min(self._reconnect_attempt, len(_RECONNECT_DELAYS) - 1)]
            self._reconnect_attempt += 1
            self._reconnect_at = time.monotonic() + delay
            log.info("Dask scheduler %s unreachable (%s)", self.dask_scheduler, _describe(exc))
            return False
        log.warning("reconnected to the Dask scheduler %s", self.dask_scheduler)
        self._client = client
        self._executor = client.get_executor(pure=False)
        self._reconnect_attempt = 0
        self._warm_up_dask()
        self.store.set_note(list(self._active), None)
        return True

    def _lose_scheduler(self) -> None:
        log.warning(
            "lost the Dask scheduler %s; chunks in flight are queued again", self.dask_scheduler
        )
        for job in self._active.values():
            job.in_flight.clear()  # their chunks are pending again
        self._executor = None
        self._close_client()
        self._reconnect_at = 0.0
        self.store.set_note(list(self._active), WAITING_FOR_DASK)

    def _claim(self) -> None:
        while len(self._active) < self.max_active_jobs and not self._stop.is_set():
            claimed = self.store.claim_next()
            if claimed is None:
                return
            self._plan(claimed)

    def _plan(self, claimed: ClaimedJob) -> None:
        job_id = claimed.record.id
        kind = self.kinds.get(claimed.record.kind)
        if kind is None:
            self._fail(job_id, f"unknown job kind {claimed.record.kind!r} on this server")
            return
        try:
            robot_json = json.dumps(claimed.robot)
            robot = robot_from_json(robot_json)
            payloads = kind.plan(robot, claimed.params)
        except Exception as exc:
            self._fail(job_id, _describe(exc))
            return
        try:
            self.store.set_plan(job_id, len(payloads))
        except sqlite3.Error as exc:
            self._fail(job_id, f"its plan could not be stored: {database_error_text(exc)}")
            return
        self._active[job_id] = _ActiveJob(
            id=job_id,
            kind=kind,
            robot=robot,
            robot_json=robot_json,
            params=claimed.params,
            payloads=payloads,
            # A chunk stored in another encoding than its kind's is computed again.
            results={
                i: r
                for i, r in claimed.chunks.items()
                if i < len(payloads) and isinstance(r, bytes) == isinstance(kind, ArrayJobKind)
            },
        )
        if self.dask_scheduler is not None and self._executor is None:
            self.store.set_note([job_id], WAITING_FOR_DASK)

    def _submit(self) -> None:
        assert self._executor is not None
        window = 2 * self.max_workers
        in_flight = sum(len(j.in_flight) for j in self._active.values())
        progressed = True
        while in_flight < window and progressed:  # round-robin over the active jobs
            progressed = False
            for job in self._active.values():
                if in_flight >= window:
                    break
                sequential = isinstance(job.kind, JsonJobKind) and job.kind.sequential
                if sequential and job.in_flight:
                    continue
                pending = job.pending()
                if not pending:
                    continue
                index = pending[0]
                carry = None
                if sequential and index > 0:
                    previous = job.results[index - 1]
                    assert isinstance(previous, str)  # sequential kinds have JSON results
                    carry = previous
                chunk = (job.kind.name, job.robot_json, job.payloads[index], carry)
                try:
                    if self.dask_scheduler is not None:
                        future = self._executor.submit(run_interruptible, job.id, *chunk)
                    elif self._may_run_in_server(job.kind):
                        future = self._run_in_server(chunk)
                    else:
                        if not self._spawned:
                            self._spawn_workers()  # deferred workers: this chunk needs one now
                        future = self._executor.submit(run_chunk, *chunk)
                except BrokenProcessPool:
                    error = self._worker_death()
                    self._abandon(job, error=error)
                    self._restart_pool(error=error)
                    return
                job.in_flight[future] = index
                in_flight += 1
                progressed = True

    def _may_run_in_server(self, kind: JobKind) -> bool:
        """Whether the next chunk, of ``kind``, runs on a thread here: a light kind, no local
        worker has been ready yet and no other chunk runs here."""
        if not (self.in_server_until_ready and kind.light) or self.in_process:
            return False
        if self.worker_ready:
            return False
        return self._in_server is None or self._in_server.done()

    @property
    def worker_ready(self) -> bool:
        """Whether a local worker has warmed up since the runner started."""
        if not self._worker_was_ready:
            warm_ups = list(self._warm_ups)
            self._worker_was_ready = any(
                w.done() and not w.cancelled() and w.exception() is None for w in warm_ups
            )
        return self._worker_was_ready

    def _run_in_server(self, chunk: tuple[str, str, Payload, str | None]) -> Future[EncodedChunk]:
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

    def _collect(self, future: Future[EncodedChunk]) -> None:
        job = next((j for j in self._active.values() if future in j.in_flight), None)
        if job is None:
            return
        index = job.in_flight.pop(future)
        if future.cancelled():
            return
        exc = future.exception()
        if exc is not None:
            error = f"chunk {index}: {_describe(exc)}"
            if isinstance(exc, BrokenProcessPool):
                error = f"chunk {index}: {self._worker_death()}"
                self._restart_pool(error=error)
            if self.dask_scheduler is not None and self._scheduler_lost(future):
                return  # queued again by _lose_scheduler on the next step
            self._abandon(job, error=error)
            return
        result = future.result()
        try:
            stored = self.store.save_chunk(job.id, index, result)
        except sqlite3.Error as exc:  # e.g. "database or disk is full"
            error = f"chunk {index} could not be stored: {database_error_text(exc)}"
            self._abandon(job, error=error)
            return
        if not stored:
            self._abandon(job, error=None)  # cancelled meanwhile
            return
        job.results[index] = result  # only a stored chunk counts as finished

    def _finish(self, job: _ActiveJob) -> None:
        text, artifacts = None, None
        kind = job.kind
        if isinstance(kind, JsonJobKind):  # else the stored chunks are the result
            try:
                chunks = [job.results[i] for i in range(len(job.payloads))]
                text, artifacts = _combined(job, kind, [c for c in chunks if isinstance(c, str)])
            except Exception as exc:
                self._abandon(job, error=f"combining results: {_describe(exc)}")
                return
        try:
            keep_chunks = isinstance(kind, ArrayJobKind)
            self.store.finish(job.id, text, artifacts, keep_chunks=keep_chunks)
        except ChunksMissingError as exc:
            self._abandon(job, error=str(exc))
            return
        except sqlite3.Error as exc:
            self._abandon(job, error=f"the result could not be stored: {database_error_text(exc)}")
            return
        self._active.pop(job.id, None)

    def _scheduler_lost(self, future: Future[EncodedChunk]) -> bool:
        """Whether ``future`` failed because the scheduler went away (not the chunk)."""
        client = self._client
        status = getattr(future, "status", None)
        return client is None or client.status != "running" or status in ("lost", "cancelled")

    def _drop_cancelled(self) -> None:
        self._last_cancel_check = time.monotonic()
        statuses = self.store.statuses(list(self._active))
        running_chunks = False
        cancelled = []
        for job_id, status in statuses.items():
            if status != "running":
                job = self._active[job_id]
                in_pool = [f for f in job.in_flight if f is not self._in_server]
                running_chunks |= not all(f.cancel() for f in in_pool)
                if job.in_flight:
                    cancelled.append(job_id)
                self._abandon(job, error=None)
        if running_chunks and isinstance(self._executor, ProcessPoolExecutor):
            # A process pool cannot stop one task: replace the pool, killing its workers.
            self._restart_pool(requeue=True)
        if cancelled and self._client is not None:
            self._interrupt_on_dask(cancelled)

    def _interrupt_on_dask(self, job_ids: list[str]) -> None:
        """Stop the cancelled jobs' chunks that Dask workers are running (cancelling a Dask
        future only drops its result; the worker would compute on)."""
        try:
            for job_id in job_ids:
                self._client.run(interrupt_job, job_id, on_error="ignore")
        except Exception as exc:  # a lost scheduler is noticed (and handled) by the next step
            log.warning("stopping cancelled chunks on Dask: %s", _describe(exc))

    def _abandon(self, job: _ActiveJob, *, error: str | None) -> None:
        for future in job.in_flight:
            future.cancel()
        self._active.pop(job.id, None)
        if error is not None:
            self._fail(job.id, error)

    def _fail(self, job_id: str, error: str) -> None:
        """Mark the job failed with ``error``; one the database cannot take yet (a full disk)
        is reported failed by the store and written by a later step."""
        try:
            self.store.fail(job_id, error)
        except sqlite3.Error as exc:
            log.warning(
                "job %s failed (%s); its database cannot store that yet: %s",
                job_id,
                error,
                database_error_text(exc),
            )

    def _worker_death(self) -> str:
        """Why the local pool broke: a worker's exit, and the memory cap when one is set."""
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

    def _restart_pool(self, *, requeue: bool = False, error: str | None = None) -> None:
        """Replace the local pool (its workers are killed). Chunks in flight are queued again
        (``requeue``) or fail their jobs with ``error`` (a worker died under them)."""
        if self.dask_scheduler is not None or self._stop.is_set():
            return
        old = self._executor
        self._executor = self._make_executor()
        self._spawn_workers()
        if isinstance(old, ProcessPoolExecutor):
            _terminate_pool(old)
        for job in list(self._active.values()):
            if not job.in_flight:
                continue
            if requeue:
                job.in_flight.clear()
            else:
                self._abandon(job, error=error or self._worker_death())


def _combined(
    job: _ActiveJob, kind: JsonJobKind, texts: list[str]
) -> tuple[str, dict[str, tuple[str, bytes]]]:
    """The result of a job of JSON chunks, as JSON text, and its PNG plot and exports."""
    if len(texts) != len(job.payloads):
        raise TypeError("a chunk result is not JSON text")
    if kind.combine_json is not None:
        text = kind.combine_json(texts)
        needs_result = kind.render_png is not None or bool(kind.exports)
        result = json.loads(text) if needs_result else None
    else:
        result = kind.combine(job.robot, job.params, [json.loads(t) for t in texts])
        text = encode_json(result)
    artifacts = {}
    if kind.render_png is not None:
        assert result is not None
        artifacts["png"] = ("image/png", kind.render_png(result))
    for name, (media_type, render) in kind.exports.items():
        assert result is not None
        artifacts[name] = (media_type, render(result))
    return text, artifacts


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
