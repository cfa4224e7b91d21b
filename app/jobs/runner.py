"""The job runner: takes queued jobs from the store and runs their chunks on an executor.

By default chunks run on a local process pool sized to the cores (workers are spawned and
warmed up: they load the IK kernels from the shared kernel cache, or compile them once per
worker, not per chunk); with
``dask_scheduler="tcp://HOST:PORT"`` they run on an existing Dask distributed cluster. One
dispatcher thread plans jobs, keeps a bounded window of chunks in flight, stores each finished
chunk (progress) and notices cancellations between chunks.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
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

from app.jobs.kind import JobKind, Payload
from app.jobs.registry import JOB_KINDS
from app.jobs.store import ClaimedJob, JobStore
from app.jobs.worker import DEFAULT_WARM_UP, encode_json, execute_chunk, robot_from_json, warm_up
from core import IKMethod, Robot, robot_to_dict

log = logging.getLogger(__name__)


@dataclass
class _ActiveJob:
    id: str
    kind: JobKind
    robot: Robot
    robot_json: str
    params: dict[str, Any]
    payloads: list[Payload]
    results: dict[int, str]
    in_flight: dict[Future[str], int] = field(default_factory=dict)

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
    ) -> None:
        self.store = store
        self.robot = robot
        self.kinds = dict(kinds)
        self.dask_scheduler = dask_scheduler
        self.max_workers = max_workers or os.cpu_count() or 1
        self.max_active_jobs = max_active_jobs
        self.warm_up_combos = tuple(warm_up_combos)
        self.poll_interval = poll_interval
        self.in_process = in_process
        self._robot_json = json.dumps(robot_to_dict(robot))
        self._executor: Executor | None = None
        self._client: Any = None
        self._active: dict[str, _ActiveJob] = {}
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_cancel_check = 0.0

    # --- lifecycle ------------------------------------------------------------------------

    def start(self) -> None:
        """Requeue jobs a previous run left running, start the executor and the dispatcher."""
        if self._thread is not None:
            return
        requeued = self.store.requeue_interrupted()
        if requeued:
            log.info("requeued %d interrupted job(s)", requeued)
        self._executor = self._make_executor()
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="job-runner", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop at once; running jobs stay 'running' in the store and resume on the next start."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None:
            self._thread.join(timeout=30.0)
            self._thread = None
        executor, self._executor = self._executor, None
        if isinstance(executor, ProcessPoolExecutor):
            # Chunks in flight are redone after a restart, so the workers need not finish them.
            processes = list(getattr(executor, "_processes", {}).values())
            executor.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                process.terminate()
            for process in processes:
                process.join(timeout=5.0)
        elif executor is not None:  # Dask's ClientExecutor cancels pending futures itself
            executor.shutdown(wait=False)
        if self._client is not None:
            self._client.close()
            self._client = None
        self._active.clear()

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
            initializer=warm_up,
            initargs=(self._robot_json, self.warm_up_combos),
        )
        for _ in range(self.max_workers):  # spawn (and warm up) every worker now
            executor.submit(os.getpid)
        return executor

    # --- dispatcher -----------------------------------------------------------------------

    def _loop(self) -> None:
        if self._client is not None:
            try:
                self._client.run(warm_up, self._robot_json, self.warm_up_combos)
            except Exception as exc:  # a worker without the kernels still works, slower
                log.warning("dask warm-up failed: %s", _describe(exc))
        while not self._stop.is_set():
            try:
                self._step()
            except Exception:
                log.exception("job runner step failed")
                self._stop.wait(1.0)

    def _step(self) -> None:
        self._claim()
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
        if time.monotonic() - self._last_cancel_check > 0.25:
            self._drop_cancelled()
        for job in [j for j in self._active.values() if j.complete()]:
            self._finish(job)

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
            self.store.fail(job_id, f"unknown job kind {claimed.record.kind!r} on this server")
            return
        try:
            robot_json = json.dumps(claimed.robot)
            robot = robot_from_json(robot_json)
            payloads = kind.plan(robot, claimed.params)
        except Exception as exc:
            self.store.fail(job_id, _describe(exc))
            return
        self.store.set_plan(job_id, len(payloads))
        self._active[job_id] = _ActiveJob(
            id=job_id,
            kind=kind,
            robot=robot,
            robot_json=robot_json,
            params=claimed.params,
            payloads=payloads,
            results={i: r for i, r in claimed.chunks.items() if i < len(payloads)},
        )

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
                if job.kind.sequential and job.in_flight:
                    continue
                pending = job.pending()
                if not pending:
                    continue
                index = pending[0]
                carry = None
                if job.kind.sequential and index > 0:
                    carry = job.results[index - 1]
                try:
                    future = self._executor.submit(
                        execute_chunk, job.kind.name, job.robot_json, job.payloads[index], carry
                    )
                except BrokenProcessPool as exc:
                    self._abandon(job, error=f"worker pool broken: {_describe(exc)}")
                    self._restart_pool()
                    return
                job.in_flight[future] = index
                in_flight += 1
                progressed = True

    def _collect(self, future: Future[str]) -> None:
        job = next((j for j in self._active.values() if future in j.in_flight), None)
        if job is None:
            return
        index = job.in_flight.pop(future)
        if future.cancelled():
            return
        exc = future.exception()
        if exc is not None:
            if isinstance(exc, BrokenProcessPool):
                self._restart_pool()
            self._abandon(job, error=f"chunk {index}: {_describe(exc)}")
            return
        job.results[index] = future.result()
        if not self.store.save_chunk(job.id, index, job.results[index]):
            self._abandon(job, error=None)  # cancelled meanwhile

    def _finish(self, job: _ActiveJob) -> None:
        kind = job.kind
        try:
            texts = [job.results[i] for i in range(len(job.payloads))]
            if kind.combine_json is not None:
                text = kind.combine_json(texts)
                result = json.loads(text) if kind.render_png is not None else None
            else:
                result = kind.combine(job.robot, job.params, [json.loads(t) for t in texts])
                text = encode_json(result)
            artifacts = {}
            if kind.render_png is not None:
                assert result is not None
                artifacts["png"] = ("image/png", kind.render_png(result))
        except Exception as exc:
            self._abandon(job, error=f"combining results: {_describe(exc)}")
            return
        self.store.finish(job.id, text, artifacts)
        self._active.pop(job.id, None)

    def _drop_cancelled(self) -> None:
        self._last_cancel_check = time.monotonic()
        statuses = self.store.statuses(list(self._active))
        for job_id, status in statuses.items():
            if status != "running":
                self._abandon(self._active[job_id], error=None)

    def _abandon(self, job: _ActiveJob, *, error: str | None) -> None:
        for future in job.in_flight:
            future.cancel()
        self._active.pop(job.id, None)
        if error is not None:
            self.store.fail(job.id, error)

    def _restart_pool(self) -> None:
        if self.dask_scheduler is not None or self._stop.is_set():
            return
        old = self._executor
        self._executor = self._make_executor()
        if old is not None:
            old.shutdown(wait=False, cancel_futures=True)
        for job in list(self._active.values()):
            if job.in_flight:
                self._abandon(job, error="a worker process died")
