"""The job runner on a real Dask scheduler that is killed in the middle of a job and started
again on the same port: the job shows it waits for the scheduler, then finishes with the result
of an undisturbed run. (Dask workers exit when their scheduler goes away; a supervisor starts
them again, as this test does.)"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from dask_processes import start_dask_scheduler, start_dask_worker
from job_testing import job_record, job_result, slow_ik_batch
from origami_testing import wait_for

from app.jobs.runner import WAITING_FOR_DASK, JobRunner
from app.jobs.store import JobStore
from core import Robot, robot_to_dict

pytestmark = pytest.mark.processes

pytest.importorskip("distributed")

ROBOT = Robot()


def test_a_job_survives_a_scheduler_restart(
    tmp_path: Path, dask_cluster: tuple[str, list[subprocess.Popen[bytes]]]
) -> None:
    address, processes = dask_cluster
    port = int(address.rsplit(":", 1)[1])
    store = JobStore(tmp_path / "jobs.db")
    params = slow_ik_batch(2000, stall_iterations=100)  # two chunks of seconds each
    job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, dask_scheduler=address) as runner:
        runner.wake()
        wait_for(lambda: job_record(store, job_id).chunks_done >= 1, timeout=120, what="a chunk")
        processes[0].kill()
        processes[0].wait(timeout=30)
        waiting = lambda: job_record(store, job_id).note == WAITING_FOR_DASK  # noqa: E731
        wait_for(waiting, timeout=60, what="note")
        record = job_record(store, job_id)
        assert record.status == "running" and record.error is None and record.progress < 1
        processes[1].wait(timeout=60)  # the worker leaves with its scheduler
        processes[0], _ = start_dask_scheduler(tmp_path / "restarted.json", port=port)
        processes[1] = start_dask_worker(address)
        wait_for(lambda: job_record(store, job_id).status != "running", timeout=240, what="the end")
    record = job_record(store, job_id)
    assert record.status == "done", record
    assert record.note is None
    on_dask = job_result(store, job_id)

    reference = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, max_workers=1) as runner:
        runner.wake()
        wait_for(lambda: job_record(store, reference).status == "done", timeout=240, what="the end")
    local = job_result(store, reference)
    assert len(on_dask["results"]) == len(params["targets"])
    assert [r["tendons"] for r in on_dask["results"]] == [r["tendons"] for r in local["results"]]
