"""The runner lock of a job database: refused through any path that names the same file."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from job_testing import job_record

from app.jobs.db_lock import DatabaseInUseError, DatabaseLock, check_database_free
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from core import Robot

pytestmark = pytest.mark.processes

ROBOT = Robot()


def _another_path(tmp_path: Path, how: str) -> Path:
    """Another path to ``tmp_path / "data" / "jobs.db"``."""
    if how == "symlink":
        link = tmp_path / "link.db"
        link.symlink_to(tmp_path / "data" / "jobs.db")
        return link
    if how == "dot-dot":
        (tmp_path / "x").mkdir()
        return tmp_path / "x" / ".." / "data" / "jobs.db"
    # A symlinked directory, then "..": its target's parent, not the link's (as the kernel says).
    (tmp_path / "data" / "sub").mkdir()
    (tmp_path / "sub-link").symlink_to(tmp_path / "data" / "sub")
    return tmp_path / "sub-link" / ".." / "jobs.db"


@pytest.mark.parametrize("how", ["symlink", "dot-dot", "symlinked directory and dot-dot"])
def test_a_second_runner_through_another_path_to_the_database_is_refused(
    tmp_path: Path, how: str
) -> None:
    store = JobStore(tmp_path / "data" / "jobs.db")
    job_id = store.submit("ik_batch", {"targets": [{"position": [0.0, 0.0, 0.3]}]}, {})
    lock = DatabaseLock(store.path)  # as the first server's runner holds it
    lock.acquire()
    try:
        store.claim_next()  # the first server's running job
        other = _another_path(tmp_path, how)
        refusal = f"job database {re.escape(str(other))} is in use by another server " + (
            rf"\(pid {os.getpid()}\)"
        )
        with pytest.raises(DatabaseInUseError, match=refusal):
            check_database_free(other)  # what `serve` asks before it starts
        second = JobRunner(JobStore(other), robot=ROBOT, in_process=True)
        with pytest.raises(DatabaseInUseError, match=refusal):
            second.start()
        record = job_record(store, job_id)
        assert record.status == "running" and record.attempts == 1  # not taken over
    finally:
        lock.release()
    check_database_free(other)  # free once the first one stops
