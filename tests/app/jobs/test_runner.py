"""The job runner on the local process pool and on a real Dask cluster (LocalCluster on
loopback, worker processes): same results, failures reported, unknown kinds refused."""

from __future__ import annotations

import json
import multiprocessing
import sqlite3
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from dask_processes import local_dask_cluster
from job_testing import job_record, job_result, pick_and_place_target_dicts
from origami_testing import fill_filesystem, wait_for

from app.jobs import executors as executors_module
from app.jobs.kinds import SweepParams
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from core import Robot, robot_to_dict

pytestmark = pytest.mark.processes

ROBOT = Robot()


def _wait(store: JobStore, job_id: str, timeout: float = 120.0) -> str:
    deadline = time.monotonic() + timeout
    while True:
        record = store.get(job_id)
        assert record is not None
        if record.status in ("done", "failed", "cancelled"):
            return record.status
        assert time.monotonic() < deadline, f"job still {record.status}"
        time.sleep(0.05)


def _sweep_params() -> dict[str, Any]:
    return SweepParams.model_validate(
        {
            "preset_steps": 10,
            "methods": ["cost3"],
            "grid": {"trust_radius": [0.005, 0.01, 0.03], "tolerance": [0.01, 0.001]},
        }
    ).model_dump(mode="json")


def _without_timing(result: dict[str, Any]) -> list[dict[str, Any]]:
    return [{k: v for k, v in p.items() if k != "solve_time_per_step"} for p in result["points"]]


def _run_sweep(store: JobStore, runner: JobRunner) -> dict[str, Any]:
    job_id = store.submit("sweep", _sweep_params(), robot_to_dict(ROBOT))
    with runner:
        runner.wake()
        assert _wait(store, job_id) == "done", store.get(job_id)
    result = json.loads(store.result_json(job_id) or "null")
    assert store.artifact(job_id, "png") is not None
    return result


def test_a_sweep_on_dask_equals_the_local_pool(tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    store = JobStore(tmp_path / "jobs.db")
    local = _run_sweep(store, JobRunner(store, robot=ROBOT, max_workers=1))
    with local_dask_cluster() as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        on_dask = _run_sweep(
            store, JobRunner(store, robot=ROBOT, dask_scheduler=cluster.scheduler_address)
        )
        with distributed.Client(cluster.scheduler_address) as client:
            assert len(client.scheduler_info()["workers"]) == 2
        prefix = cluster.scheduler.task_prefixes["run_interruptible"]  # the chunks ran on Dask
        assert sum(prefix.state_counts.values()) >= 6
    assert len(local["points"]) == 6
    assert _without_timing(on_dask) == _without_timing(local)


def test_a_finished_job_reaches_the_database_file_itself(tmp_path: Path) -> None:
    # The store's commits leave checkpoints to the runner: a copy of the .db file alone, as a
    # backup that skips the -wal file would make, must still hold the finished job.
    store = JobStore(tmp_path / "jobs.db")
    params = {"targets": [{"position": [0.0, 0.0, 0.3]}], "method": "cost3"}
    job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, in_process=True) as runner:
        runner.wake()
        assert _wait(store, job_id) == "done"

        def copied_status() -> str | None:
            copy = tmp_path / "copy.db"
            copy.write_bytes((tmp_path / "jobs.db").read_bytes())
            try:
                with sqlite3.connect(copy) as db:
                    row = db.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            except sqlite3.DatabaseError:  # not there yet (or copied mid-checkpoint)
                row = None
            copy.unlink()
            return None if row is None else row[0]

        wait_for(lambda: copied_status() == "done", timeout=20, what="a checkpoint")


def test_a_job_resumed_from_json_chunks_of_an_older_server_computes_them_again(
    tmp_path: Path,
) -> None:
    targets = pick_and_place_target_dicts(ROBOT, steps=1003)  # two chunks
    store = JobStore(tmp_path / "jobs.db")
    job_id = store.submit("ik_batch", {"targets": targets, "method": "cost3"}, robot_to_dict(ROBOT))
    store.claim_next()
    store.set_plan(job_id, 2)
    store.save_chunk(job_id, 0, '{"results":[]}')  # as servers that stored JSON chunks did
    store.requeue_interrupted()
    with JobRunner(store, robot=ROBOT, in_process=True) as runner:
        runner.wake()
        assert _wait(store, job_id) == "done", store.get(job_id)
    results = job_result(store, job_id)["results"]
    assert len(results) == 1003 and {r["status"] for r in results} == {"converged"}


def test_a_job_whose_chunks_do_not_fit_on_the_disk_fails_saying_so_and_runs_once_there_is_room(
    small_filesystem: Callable[[int], Path],
) -> None:
    directory = small_filesystem(8 * 1024)
    store = JobStore(directory / "jobs.db")
    # 4 chunks: 0.5 MB of params and 0.8 MB of stored chunks, more than the 1 MiB left.
    params = {"targets": pick_and_place_target_dicts(ROBOT, steps=4000), "method": "cost3"}
    ballast = fill_filesystem(directory, leave_bytes=1024 * 1024)
    with JobRunner(store, robot=ROBOT, in_process=True) as runner:
        job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
        runner.wake()
        assert _wait(store, job_id) == "failed"
        record = job_record(store, job_id)
        assert record.error is not None
        assert "could not be stored: database or disk is full" in record.error
        assert record.chunks_total == 4 and record.progress < 1
        assert store.result_json(job_id) is None and store.chunk_results(job_id) == []
        ballast.unlink()  # space is back: the same runner runs the same job, whole
        again = store.submit("ik_batch", params, robot_to_dict(ROBOT))
        runner.wake()
        assert _wait(store, again) == "done", store.get(again)
    results = job_result(store, again)["results"]
    assert len(results) == 4000 and {r["status"] for r in results} == {"converged"}


def test_a_failing_chunk_fails_the_job_with_its_error(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    robot = robot_to_dict(ROBOT)
    # Params that bypassed validation (as from an older server): the error names the field.
    broken = store.submit("ik_batch", {"targets": [{"position": [0, 0]}], "method": "cost3"}, robot)
    unknown = store.submit("teleport", {}, robot)
    good = store.submit(
        "ik_batch", {"targets": [{"position": [0.0, 0.0, 0.3]}], "method": "cost3"}, robot
    )
    with JobRunner(store, robot=ROBOT, max_workers=1) as runner:
        runner.wake()
        assert _wait(store, broken) == "failed"
        assert _wait(store, unknown) == "failed"
        assert _wait(store, good) == "done", store.get(good)
    error = store.get(broken).error  # type: ignore[union-attr]
    assert error is not None and error.startswith("InvalidInput: targets.position: ")
    assert "(3,)" in error
    assert "unknown job kind 'teleport'" in (store.get(unknown).error or "")  # type: ignore[union-attr]


def test_an_in_process_runner_runs_a_job_without_worker_processes(tmp_path: Path) -> None:
    import multiprocessing

    from app.jobs.kinds import IkBatchParams
    from core import pick_and_place_targets

    targets = [
        {"position": t.position.tolist(), "axis": list(t.axis if t.axis is not None else ())}
        for t in pick_and_place_targets(ROBOT, steps=40)
    ]
    params = IkBatchParams.model_validate({"targets": targets}).model_dump(mode="json")
    store = JobStore(tmp_path / "jobs.db")
    job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, in_process=True) as runner:
        assert multiprocessing.active_children() == []
        runner.wake()
        assert _wait(store, job_id) == "done"
        assert multiprocessing.active_children() == []
    result = job_result(store, job_id)
    assert len(result["results"]) == 40
    assert all(r["status"] == "converged" for r in result["results"])


def test_a_job_submitted_before_any_worker_is_warm_runs_in_the_server_with_the_same_result(
    tmp_path: Path,
) -> None:
    from app.jobs.kinds import IkBatchParams
    from core import pick_and_place_targets

    targets = [
        {"position": t.position.tolist(), "axis": list(t.axis if t.axis is not None else ())}
        for t in pick_and_place_targets(ROBOT, steps=30)
    ]
    params = IkBatchParams.model_validate({"targets": targets}).model_dump(mode="json")
    store = JobStore(tmp_path / "jobs.db")
    results = {}
    for in_server in (True, False):
        job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
        runner = JobRunner(store, robot=ROBOT, max_workers=1, in_server_until_ready=in_server)
        with runner:  # the job is queued as the runner starts: its worker is not up yet
            runner.wake()
            assert _wait(store, job_id) == "done", store.get(job_id)
            assert runner.ran_in_server == (1 if in_server else 0)
            if in_server:  # once the worker is warm, chunks go to it
                wait_for(lambda r=runner: r.worker_ready, timeout=120, what="a warm worker")
                later = store.submit("ik_batch", params, robot_to_dict(ROBOT))
                runner.wake()
                assert _wait(store, later) == "done"
                assert runner.ran_in_server == 1
        result = job_result(store, job_id)["results"]
        results[in_server] = [{k: v for k, v in r.items() if k != "solve_time"} for r in result]
    assert len(results[True]) == 30
    assert results[True] == results[False]


def _workers() -> set[int]:
    """Process ids of this process's live child processes (a spawned one shows at once)."""
    return {p.pid or 0 for p in multiprocessing.active_children()}


def test_deferred_workers_spawn_once_allowed_and_light_jobs_run_here_meanwhile(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from app.jobs.kinds import IkBatchParams
    from core import pick_and_place_targets

    monkeypatch.setattr(executors_module, "WORKERS_AFTER_LIMIT", 1e6)  # only the event counts
    targets = [
        {"position": t.position.tolist(), "axis": list(t.axis if t.axis is not None else ())}
        for t in pick_and_place_targets(ROBOT, steps=20)
    ]
    params = IkBatchParams.model_validate({"targets": targets}).model_dump(mode="json")
    store = JobStore(tmp_path / "jobs.db")
    allowed = threading.Event()
    runner = JobRunner(
        store, robot=ROBOT, max_workers=1, in_server_until_ready=True, workers_after=allowed
    )
    others = _workers()
    with runner:
        job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
        runner.wake()
        assert _wait(store, job_id) == "done"
        assert runner.ran_in_server == 1
        rounds = runner.rounds
        wait_for(lambda: runner.rounds >= rounds + 5, timeout=60, what="five dispatcher rounds")
        assert _workers() - others == set()  # each round could have spawned them; none did
        allowed.set()
        wait_for(lambda: runner.worker_ready, timeout=120, what="a warm worker")


def test_a_job_that_needs_a_worker_spawns_deferred_workers_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(executors_module, "WORKERS_AFTER_LIMIT", 1e6)  # never by the clock
    store = JobStore(tmp_path / "jobs.db")
    never = threading.Event()
    runner = JobRunner(
        store, robot=ROBOT, max_workers=1, in_server_until_ready=True, workers_after=never
    )
    result = _run_sweep(store, runner)  # a heavy kind: it would wait forever for a worker
    assert runner.ran_in_server == 0 and len(result["points"]) == 6


def test_a_job_of_a_heavy_kind_waits_for_a_worker_even_before_one_is_warm(
    tmp_path: Path,
) -> None:
    store = JobStore(tmp_path / "jobs.db")
    runner = JobRunner(store, robot=ROBOT, max_workers=1, in_server_until_ready=True)
    result = _run_sweep(store, runner)  # queued as the runner starts, like the test above
    assert runner.ran_in_server == 0  # a sweep is not light: no chunk ran in this process
    assert len(result["points"]) == 6
