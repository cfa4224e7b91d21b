"""The job runner: takes queued jobs from the store and runs their chunks on an executor
(:mod:`app.jobs.executors`).

By default chunks run on a local process pool sized to the cores (workers are spawned and
warmed up: they load the IK kernels from the shared kernel cache, or compile them once per
worker, not per chunk); with ``dask_scheduler="tcp://HOST:PORT"`` they run on an existing Dask
distributed cluster. One dispatcher thread plans jobs, keeps a bounded window of chunks in
flight, stores each finished chunk (progress) and notices cancellations.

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

import json
import logging
import os
import sqlite3
import threading
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from typing import Any

from app.jobs.db_lock import DatabaseLock
from app.jobs.executors import ChunkExecutor, DaskChunks, LocalChunks, WorkersLost, describe
from app.jobs.kind import ArrayJobKind, EncodedChunk, JobKind, JsonJobKind, Payload
from app.jobs.registry import JOB_KINDS
from app.jobs.store import ChunksMissingError, ClaimedJob, JobStore, database_error_text
from app.jobs.worker import encode_json
from app.jobs.worker_process import DEFAULT_MEMORY_LIMIT_MB
from app.process.threads import hold_sigint_for_children
from app.process.warm_up import DEFAULT_WARM_UP, robot_from_json
from core import IKMethod, Robot, robot_to_dict
from core.kernel_cache import remove_orphaned_builds

log = logging.getLogger(__name__)

CHECKPOINT_INTERVAL = 0.5
"""Seconds between the runner's checkpoints of the job store's write-ahead log."""

WAITING_FOR_DASK = "waiting for the Dask scheduler"
"""The note a running job shows while the Dask scheduler is unreachable."""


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
            set, or :data:`~app.process.startup.WORKERS_AFTER_LIMIT` s after the start, or as
            soon as a chunk needs one (as :class:`~app.http.compute.ComputePool`'s); None: at start.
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
        self.poll_interval = poll_interval
        self._lock = DatabaseLock(store.path)
        self._ready = threading.Event()
        self._start_error: BaseException | None = None
        robot_json = json.dumps(robot_to_dict(robot))
        self._stop = threading.Event()
        self._chunks: ChunkExecutor
        if dask_scheduler is not None:
            self._chunks = DaskChunks(
                dask_scheduler, robot_json=robot_json, warm_up_combos=warm_up_combos
            )
        else:
            self._chunks = LocalChunks(
                robot_json=robot_json,
                warm_up_combos=warm_up_combos,
                max_workers=self.max_workers,
                memory_limit_mb=memory_limit_mb,
                in_process=in_process,
                in_server_until_ready=in_server_until_ready,
                workers_after=workers_after,
                stopping=self._stop,
            )
        self._active: dict[str, _ActiveJob] = {}
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._checkpointer: threading.Thread | None = None
        self._last_cancel_check = 0.0
        self.rounds = 0
        """Dispatcher steps taken since the start (each looks at the queue, the executor and
        the chunks in flight once)."""

    @property
    def ran_in_server(self) -> int:
        """Chunks run in this process because no local worker was ready yet."""
        return self._chunks.ran_in_server if isinstance(self._chunks, LocalChunks) else 0

    @property
    def worker_ready(self) -> bool:
        """Whether a local worker has warmed up since the runner started."""
        return self._chunks.worker_ready

    @property
    def active_job_ids(self) -> tuple[str, ...]:
        """The jobs the runner holds now (planned, with chunks to run or to store)."""
        return tuple(self._active)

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
        # Chunks in flight are redone after a restart, so the workers need not finish them.
        self._chunks.shutdown()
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

    # --- dispatcher -----------------------------------------------------------------------

    def _loop(self) -> None:
        hold_sigint_for_children()
        try:
            self._chunks.start()
        except BaseException as exc:
            self._start_error = exc
            self._ready.set()
            return
        self._ready.set()  # start() returns; the workers spawn meanwhile
        self._chunks.tick()
        while not self._stop.is_set():
            try:
                self._chunks.tick()
                self._step()
            except Exception:
                log.exception("job runner step failed")
                self._stop.wait(1.0)
            self.rounds += 1

    def _checkpoint_loop(self) -> None:
        """Copy the store's write-ahead log into its database now and then, so that the
        dispatcher's commits never do it (two fsyncs and megabytes of chunks each time)."""
        while not self._stop.wait(CHECKPOINT_INTERVAL):
            try:
                self.store.checkpoint()
            except Exception as exc:  # a busy or vanished database: try again next time
                log.debug("checkpoint of the job store: %s", describe(exc))

    def _step(self) -> None:
        try:
            self.store.store_failures()  # those a full disk refused before
        except sqlite3.Error as exc:
            log.debug("job failures not stored yet: %s", describe(exc))
        self._claim()
        if not self._available():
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

    def _available(self) -> bool:
        """Whether chunks can be submitted now. A lost Dask scheduler queues the chunks in
        flight again (and notes it on the jobs); the executor then reconnects with backoff."""
        availability = self._chunks.availability()
        if availability == "lost":
            self._requeue_in_flight()
            self.store.set_note(list(self._active), WAITING_FOR_DASK)
            availability = self._chunks.availability()  # reconnect at once if it can
        if availability == "reconnected":
            self.store.set_note(list(self._active), None)
        return availability in ("ready", "reconnected")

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
            self._fail(job_id, describe(exc))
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
        if isinstance(self._chunks, DaskChunks) and not self._chunks.connected:
            self.store.set_note([job_id], WAITING_FOR_DASK)

    def _submit(self) -> None:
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
                    future = self._chunks.submit(job.id, chunk, light=job.kind.light)
                except WorkersLost as lost:
                    self._abandon(job, error=lost.reason)
                    self._fail_in_flight(lost.reason)
                    return
                job.in_flight[future] = index
                in_flight += 1
                progressed = True

    def _collect(self, future: Future[EncodedChunk]) -> None:
        job = next((j for j in self._active.values() if future in j.in_flight), None)
        if job is None:
            return
        index = job.in_flight.pop(future)
        if future.cancelled():
            return
        exc = future.exception()
        if exc is not None:
            try:
                why = self._chunks.failed(future, exc)
            except WorkersLost as lost:
                why = lost.reason
                self._fail_in_flight(f"chunk {index}: {why}")
            if why is None:
                return  # the Dask scheduler went away: queued again on the next step
            self._abandon(job, error=f"chunk {index}: {why}")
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
                self._abandon(job, error=f"combining results: {describe(exc)}")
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

    def _drop_cancelled(self) -> None:
        self._last_cancel_check = time.monotonic()
        statuses = self.store.statuses(list(self._active))
        cancelled = [self._active[job_id] for job_id, s in statuses.items() if s != "running"]
        if not cancelled:
            return
        with_chunks = [job.id for job in cancelled if job.in_flight]
        futures = [f for job in cancelled for f in job.in_flight]
        replaced = self._chunks.cancel(with_chunks, futures)
        for job in cancelled:
            self._abandon(job, error=None)
        if replaced:
            self._requeue_in_flight()  # the local pool was replaced to stop them

    def _abandon(self, job: _ActiveJob, *, error: str | None) -> None:
        for future in job.in_flight:
            future.cancel()
        self._active.pop(job.id, None)
        if error is not None:
            self._fail(job.id, error)

    def _requeue_in_flight(self) -> None:
        """Queue every chunk in flight again (the executor lost them without a fault of
        theirs)."""
        for job in self._active.values():
            job.in_flight.clear()

    def _fail_in_flight(self, error: str) -> None:
        """Fail every job with a chunk in flight (a local worker died under them); while the
        runner stops they stay running instead, and resume on the next start."""
        if self._stop.is_set():
            return
        for job in [j for j in self._active.values() if j.in_flight]:
            self._abandon(job, error=error)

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
