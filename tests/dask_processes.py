"""Real Dask clusters of the job tests: a scheduler and a worker each a process of its own, or
an in-process scheduler with worker processes."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

DASK = str(Path(sys.executable).with_name("dask"))
REPO = Path(__file__).resolve().parents[1]


def start_dask_scheduler(
    scheduler_file: Path, *, port: int = 0
) -> tuple[subprocess.Popen[bytes], str]:
    """A Dask scheduler process on 127.0.0.1:``port`` (0: a free port it picks) and its
    address, read from the ``scheduler_file`` it writes once it listens."""
    scheduler_file.unlink(missing_ok=True)
    options = ["--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    process = subprocess.Popen(
        [DASK, "scheduler", *options, "--scheduler-file", str(scheduler_file)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120.0
    while True:
        with contextlib.suppress(OSError, ValueError):  # not written, or half written
            return process, json.loads(scheduler_file.read_text())["address"]
        if process.poll() is not None or time.monotonic() > deadline:
            process.kill()
            raise RuntimeError(f"the Dask scheduler did not start (exit {process.poll()})")
        time.sleep(0.05)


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
