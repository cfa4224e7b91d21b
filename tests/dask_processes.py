"""A real Dask scheduler and worker, each a process of its own (the job tests' clusters)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

DASK = str(Path(sys.executable).with_name("dask"))
REPO = Path(__file__).resolve().parents[3]


def start_dask_scheduler(port: int) -> subprocess.Popen[bytes]:
    """A Dask scheduler process on 127.0.0.1:``port``."""
    return subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def start_dask_worker(address: str) -> subprocess.Popen[bytes]:
    """One single-threaded Dask worker process of the scheduler at ``address``."""
    options = ["--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"]
    return subprocess.Popen(
        [DASK, "worker", address, *options],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(REPO)},  # the worker runs this checkout's code
    )
