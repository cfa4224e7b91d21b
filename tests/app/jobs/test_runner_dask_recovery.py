"""The job runner on a real Dask scheduler that is killed in the middle of a job and started
again on the same port: the job shows it waits for the scheduler, then finishes with the result
of an undisturbed run. (Dask workers exit when their scheduler goes away; a supervisor starts
them again, as this test does.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from origami_testing import wait_for

from app.jobs.runner import WAITING_FOR_DASK, JobRunner
from app.jobs.store import JobRecord, JobStore
from core import Robot, pick_and_place_targets, robot_to_dict

pytest.importorskip("distributed")

ROBOT = Robot()
DASK = str(Path(sys.executable).with_name("dask"))
REPO = Path(__file__).resolve().parents[3]


def _scheduler(port: int) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def _worker(address: str) -> subprocess.Popen[bytes]:
    options = ["--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"]
    return subprocess.Popen(
        [DASK, "worker", address, *options],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "PYTHONPATH": str(REPO)},  # the worker runs this checkout's code
    )


@pytest.fixture
def cluster(
    free_port: Callable[[], int],
) -> Iterator[tuple[str, list[subprocess.Popen[bytes]]]]:
    """A scheduler process and one worker process; the test may replace them."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    processes = [_scheduler(port), _worker(address)]
    try:
        yield address, processes
    finally:
        for process in processes:
            process.kill()
            process.wait(timeout=30)


def _targets(steps: int) -> list[dict[str, list[float]]]:
    return [
        {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
        for t in pick_and_place_targets(ROBOT, steps=steps)
    ]


def _record(store: JobStore, job_id: str) -> JobRecord:
    record = store.get(job_id)
    assert record is not None
    return record


def test_a_job_survives_a_scheduler_restart(
    tmp_path: Path, cluster: tuple[str, list[subprocess.Popen[bytes]]]
) -> None:
    address, processes = cluster
    port = int(address.rsplit(":", 1)[1])
    store = JobStore(tmp_path / "jobs.db")
    params = {"targets": _targets(4000), "method": "cost3", "warm_start": "previous"}
    job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, dask_scheduler=address) as runner:
        runner.wake()
        wait_for(lambda: _record(store, job_id).chunks_done >= 1, timeout=120, what="a chunk")
        processes[0].kill()
        processes[0].wait(timeout=30)
        wait_for(lambda: _record(store, job_id).note == WAITING_FOR_DASK, timeout=60, what="note")
        record = _record(store, job_id)
        assert record.status == "running" and record.error is None and record.progress < 1
        processes[1].wait(timeout=60)  # the worker leaves with its scheduler
        processes[0] = _scheduler(port)
        processes[1] = _worker(address)
        wait_for(lambda: _record(store, job_id).status != "running", timeout=240, what="the end")
    record = _record(store, job_id)
    assert record.status == "done", record
    assert record.note is None
    on_dask = json.loads(store.result_json(job_id) or "null")

    reference = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, max_workers=1) as runner:
        runner.wake()
        wait_for(lambda: _record(store, reference).status == "done", timeout=240, what="the end")
    local = json.loads(store.result_json(reference) or "null")
    assert len(on_dask["results"]) == len(params["targets"])
    assert [r["tendons"] for r in on_dask["results"]] == [r["tendons"] for r in local["results"]]
