"""Shared fixtures of the job tests."""

from __future__ import annotations

import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest
from dask_processes import start_dask_scheduler, start_dask_worker


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    """``(address, processes)``: a scheduler process and one worker process; a test may
    replace them (the list is what is killed at the end)."""
    pytest.importorskip("distributed")
    scheduler, address = start_dask_scheduler(tmp_path / "scheduler.json")
    processes = [scheduler, start_dask_worker(address)]
    try:
        yield address, processes
    finally:
        for process in processes:
            process.kill()
            process.wait(timeout=30)
