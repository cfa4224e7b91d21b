"""A worker's memory cap and its SIGTERM exit, in a process of their own."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from app.process.worker_life import exit_on_sigterm

pytestmark = pytest.mark.processes

CAPPED = """
from app.process.worker_life import limit_memory, memory_cap_mb
limit_memory(64)
print(memory_cap_mb(), flush=True)
try:
    block = bytearray(256 * 1024 * 1024)
except MemoryError:
    print("refused", flush=True)
"""


def test_a_capped_worker_is_refused_more_than_its_cap_and_says_the_cap() -> None:
    done = subprocess.run(
        [sys.executable, "-c", CAPPED], capture_output=True, text=True, timeout=120, check=True
    )
    assert done.stdout.split() == ["64", "refused"]


def test_sigterm_ends_a_worker_by_unwinding() -> None:
    with pytest.raises(SystemExit) as info:
        exit_on_sigterm(signal.SIGTERM, None)
    assert info.value.code == 128 + signal.SIGTERM
