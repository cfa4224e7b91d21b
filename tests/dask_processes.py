"""Real Dask clusters of the job tests: a scheduler and a worker each a process of its own, or
an in-process scheduler with worker processes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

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


def local_dask_cluster() -> Any:
    """An in-process Dask scheduler with two single-threaded worker processes on 127.0.0.1, no
    dashboard (a ``distributed.LocalCluster``; use it as a context manager)."""
    import distributed

    return distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,  # pyright: ignore[reportArgumentType] (None: no dashboard)
        silence_logs=40,
    )
