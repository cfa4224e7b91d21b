"""Cancelling a job on a real Dask cluster stops its chunk while the worker runs it: the worker
is free for the next job at once instead of computing the cancelled chunk to its end."""

from __future__ import annotations

import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from job_testing import job_record, pick_and_place_target_dicts, slow_ik_batch
from origami_testing import wait_for

from app.jobs import dask_chunks
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from core import Robot, robot_to_dict

pytestmark = pytest.mark.processes

distributed = pytest.importorskip("distributed")

ROBOT = Robot()


def test_cancel_stops_the_chunk_a_dask_worker_is_running(
    tmp_path: Path, dask_cluster: tuple[str, list[subprocess.Popen[bytes]]]
) -> None:
    cluster, _ = dask_cluster
    store = JobStore(tmp_path / "jobs.db")
    # One chunk (1000 targets) in one Dask task, about 150 s of work on an idle machine: far
    # longer than the wait for the worker to be free below.
    long = slow_ik_batch(1000, stall_iterations=4000)
    job_id = store.submit("ik_batch", long, robot_to_dict(ROBOT))
    with (
        distributed.Client(cluster, timeout="60s", set_as_default=False) as client,
        JobRunner(store, robot=ROBOT, dask_scheduler=cluster) as runner,
    ):
        client.wait_for_workers(1, timeout=120)

        def on_worker(function: Callable[[], list[str]]) -> list[str]:
            (answer,) = client.run(function).values()
            return answer

        runner.wake()
        wait_for(
            lambda: job_id in on_worker(dask_chunks.running_jobs),
            timeout=180,
            what="the job's chunk to run on the Dask worker",
        )
        assert store.cancel(job_id)
        runner.wake()
        wait_for(
            lambda: job_id in on_worker(dask_chunks.interrupted_jobs),
            timeout=60,
            what="the running chunk to be interrupted",
        )
        # The exception lands when the solve in flight returns (one compiled call, a fraction
        # of a second), not when the chunk would have ended.
        wait_for(
            lambda: on_worker(dask_chunks.running_jobs) == [],
            timeout=60,
            what="the worker to be free of the cancelled chunk",
        )
        assert job_record(store, job_id).status == "cancelled"

        short = {"targets": pick_and_place_target_dicts(ROBOT, steps=6), "method": "cost3"}
        next_id = store.submit("ik_batch", short, robot_to_dict(ROBOT))
        runner.wake()
        wait_for(lambda: job_record(store, next_id).status == "done", timeout=120, what="next job")
    assert job_record(store, job_id).chunks_done == 0
