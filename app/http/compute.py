"""The bounded process pool that runs the API's CPU-heavy work (IK, trajectories, FK batches,
growth, insertion planning, SVG parsing, LED plans) away from the server's interpreter.

Processes, not threads: request work spends much of its time in Python loops that hold the
interpreter lock, so on threads it slowed every other route (the event loop waited for the
lock). Each worker is a spawned process (:mod:`app.http.compute_worker`) with the server's
IK kernels warm, a memory cap, and a parent-death signal so it dies with the server.
``benchmarks/api_soak.py`` measures the latency of cheap routes while the pool is busy.

A task waits for a worker at most while ``max_waiting`` others wait (else 503 "busy"), and a
request answers 503 after ``timeout`` seconds from its arrival. A task that is still running
then is stopped: its worker is killed and a fresh one spawned in its place, so abandoned work
never keeps a core. Functions and arguments must pickle (module-level functions, plain data,
robots); results come back by pickle, or as JSON encoded in the worker (:meth:`run_json`).

Until the first worker is ready (a second or so after the server starts), and while the kernel
cache is on, a task that finds no worker runs in the server process instead, on a dispatcher
thread (never the event loop), one at a time: the kernels load from the persistent cache in
milliseconds, so a fresh server answers its first ``/ik`` without waiting for a worker to
spawn. It is the same function with the same arguments, so the answer and its errors are the
same bytes; the differences are what a thread cannot have: past the timeout the request
answers 503 but the work finishes in the background (holding the one in-server slot, so
nothing else runs there meanwhile), and no memory cap. Once a worker is up, every task goes to
the workers. With the cache off the server would compile the kernels itself, which is no
faster than waiting for a worker. :meth:`ComputePool.warm_up_in_server` runs the warm-up the
API passes (one ``/ik``, which loads the robot's IK kernels and its models) on a thread as it
starts (the compiler's version and the kernel files, about 10 ms alone but several times that
while the studio is being built), so the first ``/ik`` only solves. ``serve`` spawns the
workers only once its studio is up (:meth:`ComputePool.defer_workers`): on two cores, workers
importing and warming up at the same time made the studio take seconds longer to appear.
"""

from __future__ import annotations

import asyncio
import json
import logging
import multiprocessing
import os
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from typing import Any, TypeVar

from fastapi import HTTPException
from fastapi.responses import Response
from pydantic import BaseModel

from app.http.compute_worker import (
    DEFAULT_MEMORY_LIMIT_MB,
    READY,
    HttpError,
    encode_json,
    serve_requests,
)
from app.process.startup import WORKERS_AFTER_LIMIT
from app.process.threads import hold_sigint_for_children
from core import Robot, robot_to_dict
from core.kernel_cache import cache_directory

T = TypeVar("T")

log = logging.getLogger(__name__)

DEFAULT_TIMEOUT = 30.0
"""Seconds a heavy request may take before it answers 503."""

DEFAULT_MAX_WAITING = 64
"""Heavy requests that may wait for a worker before new ones answer 503."""

SPAWN_TIMEOUT = 180.0
"""Seconds a new worker may take to import and warm up before it counts as failed."""

IN_SERVER_GRACE = 0.5
"""Seconds past a request's timeout before it answers 503 while its work runs in the server
(a worker's task is timed out by its dispatcher first; this only bounds work run in the
server process before the first worker is ready)."""

_WAIT_STEP = 0.05
"""Seconds between looks at the in-server slot while no worker has been ready yet."""


class ComputeTimeout(Exception):
    """The task did not finish within the pool's timeout (its worker was replaced)."""


class WorkerDied(Exception):
    """The worker running the task exited (crash or out of memory); it was replaced."""


class _Worker:
    """One worker process and the server's end of its pipe."""

    def __init__(self, process: BaseProcess, connection: Connection, pid: int) -> None:
        self.process = process
        self.connection = connection
        self.pid = pid

    def kill(self) -> None:
        self.connection.close()
        self.process.kill()
        self.process.join(timeout=10.0)


class ComputePool:
    """A bounded pool of worker processes for CPU-heavy request work.

    Args:
        workers: Worker processes; default the number of cores (at least 2).
        max_waiting: Tasks allowed to wait for a worker; beyond that requests answer 503.
        timeout: Seconds from a request's arrival to 503; its work is stopped then.
        memory_limit_mb: Memory each worker may use above its warmed-up size (MiB); None: none.
        robot: The robot whose kernels workers load at start (``create_api`` sets the API's).
        in_server_until_ready: Run tasks in the server process until the first worker is
            ready; default: while the kernel cache is on.
    """

    def __init__(
        self,
        *,
        workers: int | None = None,
        max_waiting: int = DEFAULT_MAX_WAITING,
        timeout: float = DEFAULT_TIMEOUT,
        memory_limit_mb: int | None = DEFAULT_MEMORY_LIMIT_MB,
        robot: Robot | None = None,
        in_server_until_ready: bool | None = None,
    ) -> None:
        self.workers = workers or max(2, os.cpu_count() or 1)
        self.max_waiting = max_waiting
        self.timeout = timeout
        self.memory_limit_mb = memory_limit_mb
        self.robot = robot
        self._lock = threading.Lock()
        self._pending = 0  # submitted and not finished (running + waiting)
        self._idle: queue.Queue[_Worker] = queue.Queue()
        self._busy: set[_Worker] = set()
        self._spawn_requests: queue.Queue[int | None] = queue.Queue()
        self._spawner: threading.Thread | None = None
        self._starting: BaseProcess | None = None  # the worker being spawned, not yet ready
        self._dispatch: ThreadPoolExecutor | None = None
        self._closed = False
        if in_server_until_ready is None:
            in_server_until_ready = cache_directory() is not None
        self._worker_was_ready = not in_server_until_ready
        self.workers_after: threading.Event | None = None
        """Set: the workers may spawn (see :meth:`defer_workers`); None: at start."""
        self._worker_wanted = threading.Event()
        self._in_server = threading.Lock()  # held while a task runs in the server process
        self._warming: threading.Thread | None = None
        self.replaced = 0
        """Workers killed and replaced because their task timed out or they died."""
        self.ran_in_server = 0
        """Tasks run in the server process because no worker was ready yet."""
        self.spawns_held = 0
        """Times the spawner looked whether the deferred workers may spawn yet, and held them."""

    @property
    def pending(self) -> int:
        """Tasks submitted and not yet finished (running or waiting)."""
        return self._pending

    def worker_pids(self) -> list[int]:
        """Process ids of the workers that are up (idle or busy)."""
        with self._lock:
            busy = [w.pid for w in self._busy]
        return sorted(busy + [w.pid for w in list(self._idle.queue)])

    def start(self, *, wait: bool = False) -> None:
        """Spawn the workers (idempotent); ``wait``: return when they are all ready.

        Workers are spawned by one long-lived thread: the parent-death signal of a process is
        tied to the thread that started it.
        """
        with self._lock:
            if self._closed:
                raise RuntimeError("the compute pool is shut down")
            if self._spawner is None:
                self._dispatch = ThreadPoolExecutor(self.workers, thread_name_prefix="compute")
                self._spawner = threading.Thread(
                    target=self._spawn_loop, name="compute-spawner", daemon=True
                )
                self._spawner.start()
                for _ in range(self.workers):
                    self._spawn_requests.put(1)
        if wait:
            deadline = time.monotonic() + SPAWN_TIMEOUT
            while len(self.worker_pids()) < self.workers and time.monotonic() < deadline:
                time.sleep(0.05)

    def defer_workers(self, until: threading.Event) -> None:
        """Spawn the workers once ``until`` is set (``serve``: once the studio is up, whose
        building they would slow on a machine of few cores), a task waits for one, or
        :data:`~app.process.startup.WORKERS_AFTER_LIMIT` s after :meth:`start`; tasks run in the
        server meanwhile. Only a pool whose tasks may run in the server defers. Call it before
        :meth:`start`."""
        if not self._worker_was_ready:
            self.workers_after = until

    def warm_up_in_server(self, warm_up: Callable[[Robot], None]) -> None:
        """Run ``warm_up(robot)`` in this process now, on a thread, if tasks may run here (no
        worker ready yet), e.g. one request as a route answers it, to load its kernels and
        models; a task that runs here first waits for it. Idempotent; nothing without a
        robot. A failing warm-up is logged: the first task then loads what it needs itself."""
        robot = self.robot
        with self._lock:
            if self._warming is not None or self._worker_was_ready or robot is None:
                return
            self._warming = threading.Thread(
                target=_logged_warm_up, args=(warm_up, robot), name="compute-warm-up", daemon=True
            )
        self._warming.start()

    async def run(self, function: Callable[..., T], /, *args: Any, **kwargs: Any) -> T:
        """``function(*args, **kwargs)`` in a worker process; its exceptions propagate.

        Raises:
            HTTPException: 503 when too many tasks wait, when the result takes longer than
                ``timeout`` (the task is stopped) or when the worker died under it.
        """
        with self._lock:
            if self._pending >= self.workers + self.max_waiting:
                raise HTTPException(
                    status_code=503,
                    detail=f"server busy: {self._pending} heavy requests in progress; retry later",
                    headers={"Retry-After": "1"},
                )
            self._pending += 1
        try:
            self.start()
            assert self._dispatch is not None
            deadline = time.monotonic() + self.timeout
            may_run_here = not self._worker_was_ready  # it only ever turns True
            future: Future[T] = self._dispatch.submit(self._call, function, args, kwargs, deadline)
            if not may_run_here:  # a worker's task times out in its dispatcher
                return await asyncio.wrap_future(future)
            return await asyncio.wait_for(
                asyncio.wrap_future(future), timeout=self.timeout + IN_SERVER_GRACE
            )
        except TimeoutError:  # work in the server process: it cannot be stopped, only left
            raise HTTPException(
                status_code=503,
                detail=f"the computation took longer than {self.timeout:g} s; ask for less "
                "(fewer targets, steps or iterations) or submit a batch job",
            ) from None
        except ComputeTimeout:
            raise HTTPException(
                status_code=503,
                detail=f"the computation took longer than {self.timeout:g} s and was stopped; "
                "ask for less (fewer targets, steps or iterations) or submit a batch job",
            ) from None
        except WorkerDied as exc:
            raise HTTPException(status_code=503, detail=str(exc)) from None
        finally:
            with self._lock:
                self._pending -= 1

    async def run_json(
        self, model: type[BaseModel], function: Callable[..., Any], /, *args: Any, **kwargs: Any
    ) -> Response:
        """:meth:`run`, its result validated against ``model`` and encoded as the JSON answer
        in the worker; the route returns the response as it is (its ``response_model`` still
        documents it).

        Raises:
            HTTPException: As :meth:`run`.
        """
        body = await self.run(encode_json, model, function, args, kwargs)
        return Response(body, media_type="application/json")

    def shutdown(self) -> None:
        """Stop taking tasks and kill the workers (running tasks are abandoned)."""
        with self._lock:
            self._closed = True
            busy = list(self._busy)
            starting = self._starting
        if starting is not None:
            starting.kill()  # a worker still warming up: the spawner sees it gone at once
        self._spawn_requests.put(None)
        if self._dispatch is not None:
            self._dispatch.shutdown(wait=False, cancel_futures=True)
        while True:
            try:
                worker = self._idle.get_nowait()
            except queue.Empty:
                break
            worker.kill()
        for worker in busy:
            worker.kill()
        if self._spawner is not None:
            self._spawner.join(timeout=10.0)

    # --- dispatcher threads ---------------------------------------------------------------

    def _call(
        self,
        function: Callable[..., T],
        args: tuple[Any, ...],
        kwargs: dict[str, Any],
        deadline: float,
    ) -> T:
        if time.monotonic() >= deadline:  # waited in the queue past its time
            raise ComputeTimeout
        worker = self._wait_for_worker(deadline)
        if worker is None:
            try:
                if self._warming is not None:
                    self._warming.join()  # what it loads, this task would load itself
                with self._lock:
                    self.ran_in_server += 1
                return function(*args, **kwargs)
            finally:
                self._in_server.release()
        with self._lock:
            self._busy.add(worker)
        try:
            worker.connection.send((function, args, kwargs))
            if not worker.connection.poll(max(0.0, deadline - time.monotonic())):
                self._replace(worker)
                raise ComputeTimeout
            outcome, value = worker.connection.recv()
        except (EOFError, OSError):
            code = worker.process.exitcode
            self._replace(worker)
            how = "" if code is None else f" (exit code {code})"
            raise WorkerDied(
                f"the worker computing this request died{how}; most likely it needed more "
                "memory than a worker may use: ask for less"
            ) from None
        with self._lock:
            self._busy.discard(worker)
        self._idle.put(worker)
        if outcome == "ok":
            return value
        if isinstance(value, HttpError):
            raise value.to_exception()
        raise value

    def _wait_for_worker(self, deadline: float) -> _Worker | None:
        """An idle worker, or None (with the in-server slot held) when no worker has been
        ready yet and the task may run in the server process.

        Raises:
            ComputeTimeout: Neither came before ``deadline`` (``time.monotonic()``).
        """
        while True:
            if not self._worker_was_ready:
                if self._in_server.acquire(blocking=False):
                    return None
                self._worker_wanted.set()  # deferred workers: this task needs one now
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise ComputeTimeout
            step = remaining if self._worker_was_ready else min(remaining, _WAIT_STEP)
            try:
                return self._idle.get(timeout=step)
            except queue.Empty:
                continue

    def _wait_until_workers_may_spawn(self) -> None:
        """Return once ``workers_after`` is set, a task waits because the in-server slot is
        taken, the pool closes, or :data:`WORKERS_AFTER_LIMIT` s have passed."""
        after = self.workers_after
        if after is None:
            return
        latest = time.monotonic() + WORKERS_AFTER_LIMIT
        while not (after.is_set() or self._worker_wanted.is_set() or self._closed):
            if time.monotonic() >= latest:
                return
            self.spawns_held += 1
            self._worker_wanted.wait(_WAIT_STEP)

    def _replace(self, worker: _Worker) -> None:
        with self._lock:
            self._busy.discard(worker)
            self.replaced += 1
        worker.kill()
        self._spawn_requests.put(1)

    # --- the spawner thread ---------------------------------------------------------------

    def _spawn_loop(self) -> None:
        self._wait_until_workers_may_spawn()
        hold_sigint_for_children()
        context = multiprocessing.get_context("spawn")
        robot_json = None if self.robot is None else json.dumps(robot_to_dict(self.robot))
        while self._spawn_requests.get() is not None:
            if self._closed:
                return
            ours, theirs = context.Pipe()
            process = context.Process(
                target=serve_requests,
                args=(theirs,),
                kwargs={
                    "parent_pid": os.getpid(),
                    "robot_json": robot_json,
                    "memory_limit_mb": self.memory_limit_mb,
                },
                name="compute-worker",
                daemon=True,
            )
            try:
                process.start()
            except Exception:
                log.exception("could not start a compute worker; trying again in 1 s")
                ours.close()
                theirs.close()
                time.sleep(1.0)
                self._spawn_requests.put(1)
                continue
            theirs.close()
            worker = _Worker(process, ours, process.pid or 0)
            with self._lock:
                closed = self._closed
                if not closed:
                    self._starting = process  # shutdown kills it rather than wait for it
            if closed:
                worker.kill()
                return
            try:
                ready = ours.poll(SPAWN_TIMEOUT) and ours.recv()[0] == READY
            except (EOFError, OSError):
                ready = False
            with self._lock:
                self._starting = None
            if not ready or self._closed:
                worker.kill()
                if not self._closed:
                    log.warning("a compute worker did not start (exit code %s)", process.exitcode)
                    time.sleep(1.0)
                    self._spawn_requests.put(1)  # try again
                continue
            self._idle.put(worker)
            self._worker_was_ready = True  # from now on every task goes to a worker


def _logged_warm_up(warm_up: Callable[[Robot], None], robot: Robot) -> None:
    try:
        warm_up(robot)
    except Exception:
        log.exception("warming up the server's compute tasks failed")
