"""How a local job-worker process lives: it dies with the server, ignores Ctrl-C (the server
stops it), leaves no build directories behind when terminated, and has a memory cap.

:func:`prepare_worker` is the process pool's initializer (before the kernel warm-up);
:func:`run_chunk` wraps :func:`app.jobs.worker.execute_chunk` so that hitting the cap fails the
chunk with a message that says so.
"""

from __future__ import annotations

import gc
import signal
from collections.abc import Sequence

from app.jobs.kind import Payload
from app.jobs.worker import execute_chunk
from app.process.parent_death import die_with_parent
from app.process.warm_up import DEFAULT_WARM_UP, warm_up
from app.process.worker_life import exit_on_sigterm, limit_memory, memory_cap_mb
from core import IKMethod

DEFAULT_MEMORY_LIMIT_MB = 2048
"""Default memory a job's chunk may use in a worker on top of the warmed-up worker, MiB."""


class WorkerMemoryLimitError(MemoryError):
    """A chunk needed more memory than a worker may use."""


def prepare_worker(
    robot_json: str,
    combos: Sequence[tuple[str, IKMethod]] = DEFAULT_WARM_UP,
    *,
    parent_pid: int,
    memory_limit_mb: int | None = DEFAULT_MEMORY_LIMIT_MB,
) -> None:
    """Initializer of a local worker process: tie it to the server, then warm up the kernels
    and cap its memory.

    Args:
        robot_json: The server's robot (robot-file JSON).
        combos: (target kind, method) pairs to warm up.
        parent_pid: The server's process id.
        memory_limit_mb: Data-segment cap (MiB); None for none.
    """
    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the server, which stops us
    signal.signal(signal.SIGTERM, exit_on_sigterm)
    warm_up(robot_json, combos)
    limit_memory(memory_limit_mb)


def run_chunk(kind: str, robot_json: str, payload: Payload, carry_json: str | None) -> str | bytes:
    """:func:`app.jobs.worker.execute_chunk`, with the memory cap reported by name.

    Raises:
        WorkerMemoryLimitError: the chunk needed more than the worker's cap.
    """
    try:
        return execute_chunk(kind, robot_json, payload, carry_json)
    except MemoryError:
        gc.collect()
        cap = memory_cap_mb()
        limit = "" if cap is None else f" of {cap} MiB"
        raise WorkerMemoryLimitError(
            f"the job needed more than a worker's memory limit{limit}: "
            "ask for less (fewer modules, steps or targets)"
        ) from None
