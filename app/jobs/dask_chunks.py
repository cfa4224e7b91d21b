"""Chunks on Dask workers that a cancel stops while they run.

Dask cannot stop a task that has started: cancelling its future only drops the result, and the
worker's thread computes on to the chunk's end. So the runner ships :func:`run_interruptible`,
which records which thread runs which job's chunk in that worker process, and on a cancel runs
:func:`interrupt_job` on every worker (``Client.run``): it raises :class:`ChunkCancelled` in
those threads (``PyThreadState_SetAsyncExc``). The exception lands at the next Python
instruction of the chunk: chunks loop in Python between compiled kernels (one IK solve, one
growth step), so the thread is free within one step. A chunk blocked inside one long compiled
call stops when that call returns.
"""

from __future__ import annotations

import ctypes
import threading

from app.jobs.kind import Payload
from app.jobs.worker import execute_chunk


class ChunkCancelled(Exception):
    """The chunk's job was cancelled while the chunk ran."""


_lock = threading.Lock()
_running: dict[str, set[int]] = {}  # job id -> idents of the threads running its chunks
_interrupted: list[str] = []  # job ids whose running chunks were stopped, most recent last


def run_interruptible(
    job_id: str, kind: str, robot_json: str, payload: Payload, carry_json: str | None
) -> str | bytes:
    """:func:`app.jobs.worker.execute_chunk`, stoppable by :func:`interrupt_job` of ``job_id``.

    Raises:
        ChunkCancelled: the job was cancelled while this chunk ran.
    """
    ident = threading.get_ident()
    with _lock:
        _running.setdefault(job_id, set()).add(ident)
    try:
        return execute_chunk(kind, robot_json, payload, carry_json)
    finally:
        _unregister(job_id, ident)


def _unregister(job_id: str, ident: int) -> None:
    # interrupt_job sets the exception only while the thread is registered, holding the lock,
    # so one set just before this runs is raised here at the latest (still inside the chunk's
    # call): retry until the entry is gone, then let the exception propagate.
    cancelled = False
    while True:
        try:
            with _lock:
                threads = _running.get(job_id, set())
                threads.discard(ident)
                if not threads:
                    _running.pop(job_id, None)
            break
        except ChunkCancelled:
            cancelled = True
    if cancelled:
        raise ChunkCancelled


def interrupt_job(job_id: str) -> int:
    """Stop the chunks of ``job_id`` running in this process (run on each Dask worker).

    Returns:
        How many running chunks were interrupted.
    """
    with _lock:
        threads = list(_running.get(job_id, ()))
        for ident in threads:
            ctypes.pythonapi.PyThreadState_SetAsyncExc(
                ctypes.c_ulong(ident), ctypes.py_object(ChunkCancelled)
            )
        if threads:
            _interrupted.append(job_id)
            del _interrupted[:-100]
    return len(threads)


def running_jobs() -> list[str]:
    """Job ids with a chunk running in this process now."""
    with _lock:
        return sorted(_running)


def interrupted_jobs() -> list[str]:
    """Job ids whose running chunks this process stopped (the last 100, most recent last)."""
    with _lock:
        return list(_interrupted)
