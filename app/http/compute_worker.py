"""The process side of the compute pool: one spawned worker that runs request work it is sent.

A worker ties itself to the server (parent-death signal), ignores Ctrl-C, sets its CPU
priority (:data:`NICENESS`), warms up the IK kernels of the server's robot, caps its memory,
says it is ready, then runs ``(function, args, kwargs)`` messages one at a time and answers
``("ok", result)`` or ``("error", exception)``. Exceptions that do not pickle
(``HTTPException``) travel as :class:`HttpError` and are raised again as what they were in the
server.
:func:`encode_json` runs request work and encodes its result as the JSON answer here, so the
server's event loop only relays bytes (a large answer took it tens of milliseconds to
unpickle, validate and encode).
"""

from __future__ import annotations

import functools
import gc
import os
import pickle
import signal
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

from fastapi import HTTPException
from pydantic import BaseModel, TypeAdapter, ValidationError

from app.process.parent_death import die_with_parent
from app.process.warm_up import warm_up
from app.process.worker_life import exit_on_sigterm, limit_memory

DEFAULT_MEMORY_LIMIT_MB = 1024
"""Default memory one request may use in a worker on top of the warmed-up worker, MiB."""

NICENESS = 0
"""How much lower a worker's CPU priority is than the server's (``nice`` increment).

0, the server's own: ``benchmarks/api_soak.py`` measures ``/ik`` requests/s and the
``/robot`` probe with the workers at +5 and at +0 in alternating phases of one run. At +5 the
workers give way to every other process of a shared machine (over five runs on 2 shared cores,
6% fewer ``/ik`` per s), and ``/robot`` answered no faster (its p99 was lower at +0 in 7 of 10
phase pairs): the event loop mostly sleeps, and the kernel runs a waking task soon at either
priority."""

READY = "ready"


@dataclass(frozen=True)
class HttpError:
    """An ``HTTPException`` raised by request work, in a form that pickles."""

    status_code: int
    detail: Any
    headers: Mapping[str, str] | None

    def to_exception(self) -> HTTPException:
        """The exception to raise in the server."""
        headers = None if self.headers is None else dict(self.headers)
        return HTTPException(self.status_code, detail=self.detail, headers=headers)


class RequestMemoryLimitError(MemoryError):
    """Request work needed more memory than a compute worker may use."""


class ResponseModelError(RuntimeError):
    """Request work returned something its response model refuses (a server bug)."""


@functools.cache
def _adapter(model: type[BaseModel]) -> TypeAdapter[Any]:
    return TypeAdapter(model)


def encode_json(
    model: type[BaseModel],
    function: Callable[..., Any],
    args: tuple[Any, ...],
    kwargs: dict[str, Any],
) -> bytes:
    """``function(*args, **kwargs)`` validated against ``model`` (unless it is a ``model``
    already) and encoded as JSON the way FastAPI encodes a ``response_model`` (by alias); its
    exceptions propagate.

    Raises:
        ResponseModelError: The result does not fit ``model`` (not a ``ValueError``: routes
            turn those into 422 answers blaming the request).
    """
    result = function(*args, **kwargs)
    if type(result) is model:  # built and validated by its constructor already
        return result.model_dump_json(by_alias=True).encode()
    adapter = _adapter(model)
    try:
        return adapter.dump_json(adapter.validate_python(result), by_alias=True)
    except ValidationError as exc:
        raise ResponseModelError(f"{model.__name__} refuses the result: {exc}") from None


def serve_requests(
    connection: Connection,
    *,
    parent_pid: int,
    robot_json: str | None,
    memory_limit_mb: int | None,
) -> None:
    """A compute worker's main function (the spawned process's target).

    Args:
        connection: Its end of the pipe to the server.
        parent_pid: The server's process id.
        robot_json: The server's robot (robot-file JSON) to warm the kernels up for; None: none.
        memory_limit_mb: Data-segment cap above the warmed-up worker (MiB); None for none.
    """
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the server, which stops us
    signal.signal(signal.SIGTERM, exit_on_sigterm)
    os.nice(NICENESS)
    if robot_json is not None:
        warm_up(robot_json)
    # Every route's work unpickles at once; the LED plans' sparse solver takes ~0.2 s to import.
    import svgelements  # noqa: F401  (SVG strokes import it on first use)

    import app.http
    import app.paths.regions
    import app.scenes.collision  # noqa: F401  (python-fcl, for /plan)

    limit_memory(memory_limit_mb)
    connection.send((READY, os.getpid()))
    while True:
        try:
            function, args, kwargs = connection.recv()
        except EOFError:  # the server closed the pipe: it is done with us
            return
        connection.send(_run(function, args, kwargs, memory_limit_mb))


def _run(
    function: Callable[..., Any],
    args: tuple[Any, ...],
    kwargs: dict[str, Any],
    memory_limit_mb: int | None,
) -> tuple[str, Any]:
    try:
        result = function(*args, **kwargs)
    except HTTPException as exc:
        return "error", HttpError(exc.status_code, exc.detail, exc.headers)
    except MemoryError:
        gc.collect()
        limit = "" if memory_limit_mb is None else f" of {memory_limit_mb} MiB"
        return "error", RequestMemoryLimitError(
            f"the request needed more than a compute worker's memory limit{limit}: ask for less"
        )
    except Exception as exc:
        return "error", _picklable(exc)
    return "ok", result


def _picklable(exc: Exception) -> Exception:
    """``exc`` if it survives pickling, else a RuntimeError carrying its text and traceback."""
    try:
        pickle.loads(pickle.dumps(exc))
    except Exception:
        text = "".join(traceback.format_exception(exc)).strip()
        return RuntimeError(f"{type(exc).__name__}: {exc}\n{text}")
    return exc
