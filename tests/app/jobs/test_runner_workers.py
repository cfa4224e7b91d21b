"""The local worker processes: they die with the server (even by SIGKILL), a cancelled job's
running chunk is stopped, a job that outgrows the memory cap fails saying so, and a second
runner on the same database is refused."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from job_testing import job_record, slow_ik_batch
from origami_testing import wait_for

from app.jobs.db_lock import DatabaseInUseError
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from app.schemas.base import validated
from app.schemas.workspace import CHUNK_SAMPLES, WorkspaceJobParams
from core import Robot, pick_and_place_targets, robot_to_dict

pytestmark = pytest.mark.processes

ROBOT = Robot()
QUICK = {
    "targets": [{"position": t.position.tolist()} for t in pick_and_place_targets(ROBOT, steps=6)],
    "method": "cost3",
}
REPO = Path(__file__).resolve().parents[3]


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (from /proc)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.add(int(entry.name))
    return found


def _pool_workers(pid: int) -> set[int]:
    """The process-pool workers among ``pid``'s children."""
    return {c for c in _children(pid) if b"spawn_main" in _cmdline(c)}


def _cmdline(pid: int) -> bytes:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return b""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_workers_die_when_the_server_is_killed(tmp_path: Path) -> None:
    script = textwrap.dedent(
        f"""
        import sys, time
        from app.jobs.runner import JobRunner
        from app.jobs.store import JobStore
        from core import Robot
        runner = JobRunner(JobStore({str(tmp_path / "jobs.db")!r}), robot=Robot(), max_workers=2)
        runner.start()
        print("started", flush=True)
        time.sleep(600)
        """
    )
    server = subprocess.Popen(
        [sys.executable, "-c", script], cwd=REPO, stdout=subprocess.PIPE, text=True
    )
    try:
        assert server.stdout is not None and server.stdout.readline().strip() == "started"
        wait_for(lambda: len(_pool_workers(server.pid)) == 2, what="the workers")
        workers = _children(server.pid)  # the workers and multiprocessing's resource tracker
        server.send_signal(signal.SIGKILL)
        server.wait(timeout=30)
        wait_for(lambda: not any(_alive(p) for p in workers), timeout=30, what="orphans to exit")
    finally:
        server.kill()
        server.wait(timeout=30)


def test_cancelling_stops_the_running_chunk(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    slow = slow_ik_batch(1000)  # one chunk: tens of seconds of work in one worker
    with JobRunner(store, robot=ROBOT, max_workers=1) as runner:
        workers = wait_for(lambda: _pool_workers(os.getpid()), what="the worker")
        job_id = store.submit("ik_batch", slow, robot_to_dict(ROBOT))
        runner.wake()
        wait_for(lambda: job_record(store, job_id).status == "running")
        assert store.cancel(job_id)
        runner.wake()
        # The worker computing the chunk is stopped, not left to finish it.
        wait_for(lambda: not any(_alive(p) for p in workers), timeout=30, what="the worker")
        quick = store.submit("ik_batch", QUICK, robot_to_dict(ROBOT))
        runner.wake()
        wait_for(lambda: job_record(store, quick).status == "done", timeout=120, what="a new job")
    assert job_record(store, job_id).status == "cancelled"


def test_a_job_over_the_memory_cap_fails_saying_so(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    # A chunk of 100,000 sampled configurations holds 7 MB of tendon lengths alone.
    big = validated(WorkspaceJobParams, {"samples": CHUNK_SAMPLES}).model_dump(mode="json")
    with JobRunner(store, robot=ROBOT, max_workers=1, memory_limit_mb=4) as runner:
        job_id = store.submit("workspace", big, robot_to_dict(ROBOT))
        runner.wake()
        wait_for(lambda: job_record(store, job_id).status == "failed", timeout=120, what="failure")
    error = job_record(store, job_id).error or ""
    assert "memory limit of 4 MiB" in error, error


def test_a_second_runner_on_one_database_is_refused(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    running = store.submit("ik_batch", QUICK, robot_to_dict(ROBOT))
    with JobRunner(store, robot=ROBOT, max_workers=1):
        second = JobRunner(JobStore(tmp_path / "jobs.db"), robot=ROBOT, max_workers=1)
        with pytest.raises(DatabaseInUseError, match=f"pid {os.getpid()}"):
            second.start()
    assert job_record(store, running).attempts <= 1  # the second never picked it up
    with JobRunner(store, robot=ROBOT, max_workers=1) as runner:  # free again after stop
        runner.wake()
        wait_for(lambda: job_record(store, running).status == "done", timeout=120)
