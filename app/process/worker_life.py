"""How a worker process of the server lives: SIGTERM ends it by unwinding (so ``finally``
blocks remove its build directories), and a cap on how much memory it may grow by."""

from __future__ import annotations

import resource
from types import FrameType

_memory_limit_mb: int | None = None


def exit_on_sigterm(signum: int, frame: FrameType | None) -> None:
    """SIGTERM handler of a worker: exit by unwinding (``finally`` blocks run)."""
    raise SystemExit(128 + signum)  # unwinds, so build directories are removed on the way out


def data_segment_bytes() -> int:
    """This process's data segment now (``VmData``: heap and anonymous mappings), bytes."""
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmData:"):
                return int(line.split()[1]) * 1024
    return 0


def limit_memory(limit_mb: int | None) -> None:
    """Let this process's data segment (``RLIMIT_DATA``) grow by at most ``limit_mb`` MiB
    beyond what it uses now (a warmed-up worker: ~300 MiB of libraries' heaps); None: no cap."""
    global _memory_limit_mb
    _memory_limit_mb = limit_mb
    if limit_mb is None:
        return
    limit = data_segment_bytes() + limit_mb * 1024 * 1024
    _, hard = resource.getrlimit(resource.RLIMIT_DATA)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_DATA, (limit, hard))


def memory_cap_mb() -> int | None:
    """The cap :func:`limit_memory` set in this process (MiB), or None."""
    return _memory_limit_mb
