"""The SQLite job store: lifecycle, resume after a restart, cancellation, concurrent writers."""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
from job_testing import job_record
from origami_testing import fill_filesystem

from app.jobs.schema_versions import SCHEMA_VERSION
from app.jobs.store import ChunksMissingError, JobStore, JobStoreError

ROBOT = {"name": "r"}


def test_a_job_goes_from_queued_to_done(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "d" / "jobs.db")
    job_id = store.submit("ik_batch", {"targets": [1, 2]}, ROBOT)
    assert store.get(job_id).status == "queued"  # type: ignore[union-attr]
    claimed = store.claim_next()
    assert claimed is not None and claimed.record.id == job_id
    assert claimed.params == {"targets": [1, 2]} and claimed.robot == ROBOT
    assert store.claim_next() is None
    store.set_plan(job_id, 2)
    assert store.save_chunk(job_id, 0, '{"r": 0}')
    record = store.get(job_id)
    assert record is not None and record.status == "running"
    assert record.progress == 0.5 and record.chunks_done == 1 and record.attempts == 1
    assert store.save_chunk(job_id, 1, '{"r": 1}')
    assert store.get(job_id).progress < 1  # type: ignore[union-attr]
    assert store.finish(job_id, '{"ok": true}', {"png": ("image/png", b"\x89PNG")})
    record = store.get(job_id)
    assert record is not None and record.status == "done" and record.progress == 1.0
    assert record.finished_at is not None and record.started_at is not None
    assert store.result_json(job_id) == '{"ok": true}'
    assert store.artifact(job_id, "png") == ("image/png", b"\x89PNG")
    assert store.artifact(job_id, "svg") is None


def test_interrupted_jobs_resume_with_their_finished_chunks(tmp_path: Path) -> None:
    path = tmp_path / "jobs.db"
    first = JobStore(path)
    job_id = first.submit("sweep", {}, ROBOT)
    first.claim_next()
    first.set_plan(job_id, 3)
    first.save_chunk(job_id, 0, '{"point": 0}')
    first.save_chunk(job_id, 2, '{"point": 2}')
    first.close()

    second = JobStore(path)  # a new server on the same file
    assert second.requeue_interrupted() == 1
    claimed = second.claim_next()
    assert claimed is not None
    assert claimed.chunks == {0: '{"point": 0}', 2: '{"point": 2}'}
    assert claimed.record.attempts == 2


def test_binary_chunks_come_back_as_bytes_and_can_be_the_result(tmp_path: Path) -> None:
    path = tmp_path / "jobs.db"
    first = JobStore(path)
    job_id = first.submit("ik_batch", {}, ROBOT)
    first.claim_next()
    first.set_plan(job_id, 2)
    first.save_chunk(job_id, 1, b"PK\x03\x04 second")
    first.close()

    second = JobStore(path)
    second.requeue_interrupted()
    claimed = second.claim_next()
    assert claimed is not None and claimed.chunks == {1: b"PK\x03\x04 second"}
    second.save_chunk(job_id, 0, b"PK\x03\x04 first")
    assert second.finish(job_id, None, keep_chunks=True)
    assert second.get(job_id).status == "done"  # type: ignore[union-attr]
    assert second.result_json(job_id) is None
    assert second.chunk_results(job_id) == [b"PK\x03\x04 first", b"PK\x03\x04 second"]

    other = second.submit("sweep", {}, ROBOT)  # a result of its own: its chunks go
    second.claim_next()
    second.save_chunk(other, 0, '{"point": 0}')
    assert second.finish(other, '{"points": []}')
    assert second.chunk_results(other) == []


def test_cancel_stops_a_job_and_keeps_finished_ones(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    running = store.submit("ik_batch", {}, ROBOT)
    store.claim_next()
    assert store.cancel(running)
    assert not store.save_chunk(running, 0, "{}")  # chunks arriving later are dropped
    assert not store.finish(running, "{}")
    assert store.get(running).status == "cancelled"  # type: ignore[union-attr]
    done = store.submit("ik_batch", {}, ROBOT)
    store.claim_next()
    store.finish(done, "{}")
    assert not store.cancel(done)
    assert store.get(done).status == "done"  # type: ignore[union-attr]
    assert store.statuses([running, done, "missing"]) == {running: "cancelled", done: "done"}


def test_failed_jobs_keep_their_error(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    job_id = store.submit("ik_batch", {}, ROBOT)
    store.claim_next()
    store.fail(job_id, "chunk 0: ValueError: target.position: expected 3 numbers")
    record = store.get(job_id)
    assert record is not None and record.status == "failed"
    assert record.error is not None and "target.position" in record.error


def test_list_filters_newest_first(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    a = store.submit("ik_batch", {}, ROBOT)
    b = store.submit("sweep", {}, ROBOT)
    c = store.submit("sweep", {}, ROBOT)
    store.claim_next()  # a
    assert [r.id for r in store.list_jobs()] == [c, b, a]
    assert [r.id for r in store.list_jobs(statuses=["queued"])] == [c, b]
    assert [r.id for r in store.list_jobs(kind="sweep", limit=1)] == [c]
    assert [r.id for r in store.list_jobs(kind="sweep", offset=1)] == [b]


def test_concurrent_submissions_from_threads_and_connections(tmp_path: Path) -> None:
    path = tmp_path / "jobs.db"
    stores = [JobStore(path), JobStore(path)]  # two "servers" on one file
    ids: list[str] = []
    lock = threading.Lock()

    def submit(k: int) -> None:
        store = stores[k % 2]
        for i in range(25):
            job_id = store.submit("ik_batch", {"k": k, "i": i}, ROBOT)
            with lock:
                ids.append(job_id)

    threads = [threading.Thread(target=submit, args=(k,)) for k in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(ids) == len(set(ids)) == 200
    with sqlite3.connect(path) as con:
        assert con.execute("SELECT COUNT(*) FROM jobs").fetchone()[0] == 200
        assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    claimed = set()
    while (job := stores[0].claim_next()) is not None:
        claimed.add(job.record.id)
    assert claimed == set(ids)


def test_claimed_params_are_the_same_from_this_store_or_another(tmp_path: Path) -> None:
    params = {"targets": [{"position": [0.1, -0.2, 0.3], "axis": [0.0, 0.0, 1.0]}], "n": 7}
    here = JobStore(tmp_path / "jobs.db")
    elsewhere = JobStore(tmp_path / "jobs.db")  # another server process on the file
    first = here.submit("ik_batch", params, ROBOT)
    second = here.submit("ik_batch", params, ROBOT)
    claimed_here = here.claim_next()
    claimed_elsewhere = elsewhere.claim_next()
    assert claimed_here is not None and claimed_here.record.id == first
    assert claimed_elsewhere is not None and claimed_elsewhere.record.id == second
    assert claimed_here.params == claimed_elsewhere.params == params
    assert claimed_here.robot == claimed_elsewhere.robot == ROBOT


def test_a_database_of_the_older_layout_keeps_its_jobs(tmp_path: Path) -> None:
    # An older server kept each job's params and robot in its row of `jobs`.
    path = tmp_path / "jobs.db"
    with sqlite3.connect(path) as con:
        con.executescript(
            """
            CREATE TABLE jobs (
                id TEXT PRIMARY KEY, kind TEXT NOT NULL, params TEXT NOT NULL,
                robot TEXT NOT NULL, status TEXT NOT NULL, progress REAL NOT NULL DEFAULT 0,
                chunks_done INTEGER NOT NULL DEFAULT 0, chunks_total INTEGER,
                attempts INTEGER NOT NULL DEFAULT 0, created_at REAL NOT NULL,
                started_at REAL, finished_at REAL, error TEXT, result TEXT
            );
            INSERT INTO jobs (id, kind, params, robot, status, created_at, result)
                VALUES ('done1', 'ik_batch', '{"targets": [1]}', '{"name": "r"}', 'done', 1.0,
                        '{"ok": true}');
            INSERT INTO jobs (id, kind, params, robot, status, created_at)
                VALUES ('queued1', 'ik_batch', '{"targets": [2, 3]}', '{"name": "r"}',
                        'queued', 2.0);
            """
        )
    stores = [JobStore(path), JobStore(path)]  # the second opens the file already moved
    assert stores[0].result_json("done1") == '{"ok": true}'
    claimed = stores[1].claim_next()
    assert claimed is not None and claimed.record.id == "queued1"
    assert claimed.params == {"targets": [2, 3]} and claimed.robot == ROBOT
    with sqlite3.connect(path) as con:
        columns = {row[1] for row in con.execute("PRAGMA table_info(jobs)")}
    assert "params" not in columns and "robot" not in columns and "note" in columns
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    stores[0].submit("ik_batch", {"targets": [4]}, ROBOT)
    assert JobStore(path).claim_next().params == {"targets": [4]}  # type: ignore[union-attr]


def test_a_job_is_done_only_once_every_planned_chunk_is_stored(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    job_id = store.submit("ik_batch", {}, ROBOT)
    store.claim_next()
    store.set_plan(job_id, 3)
    store.save_chunk(job_id, 0, b"PK first")
    store.save_chunk(job_id, 2, b"PK third")
    with pytest.raises(ChunksMissingError, match="only 2 of 3 chunks are stored") as missing:
        store.finish(job_id, None, keep_chunks=True)
    assert (missing.value.job_id, missing.value.stored, missing.value.total) == (job_id, 2, 3)
    record = job_record(store, job_id)
    assert record.status == "running" and record.progress < 1
    assert store.chunk_results(job_id) == [b"PK first", b"PK third"]
    store.save_chunk(job_id, 1, b"PK second")
    assert store.finish(job_id, None, keep_chunks=True)
    assert job_record(store, job_id).status == "done"
    assert store.chunk_results(job_id) == [b"PK first", b"PK second", b"PK third"]


def test_a_full_disk_fails_a_chunk_and_the_store_writes_again_once_space_is_back(
    small_filesystem: Callable[[int], Path],
) -> None:
    directory = small_filesystem(1024)
    store = JobStore(directory / "jobs.db")
    job_id = store.submit("ik_batch", {}, ROBOT)
    store.claim_next()
    store.set_plan(job_id, 2)
    ballast = fill_filesystem(directory, leave_bytes=64 * 1024)
    with pytest.raises(sqlite3.OperationalError, match="database or disk is full"):
        store.save_chunk(job_id, 0, bytes(256 * 1024))
    assert store.chunk_results(job_id) == []
    assert job_record(store, job_id).chunks_done == 0
    ballast.unlink()
    assert store.save_chunk(job_id, 0, bytes(256 * 1024))  # the same connection, no restart
    assert job_record(store, job_id).chunks_done == 1


@pytest.mark.parametrize(
    "leave_bytes",
    [0, 16 * 1024, 48 * 1024],  # the last holds the tables but not the WAL's index (-shm)
    ids=["no space", "a few pages", "no room for the WAL"],
)
def test_a_database_that_cannot_be_created_on_a_full_disk_leaves_no_file(
    small_filesystem: Callable[[int], Path], leave_bytes: int
) -> None:
    directory = small_filesystem(256)
    ballast = fill_filesystem(directory, leave_bytes=leave_bytes)
    with pytest.raises(JobStoreError, match=r"disk is (likely )?full") as refused:
        JobStore(directory / "jobs.db")
    assert refused.value.path == directory / "jobs.db"
    assert sorted(p.name for p in directory.iterdir()) == ["ballast"]
    ballast.unlink()
    store = JobStore(directory / "jobs.db")  # created whole once there is space
    job_id = store.submit("ik_batch", {"targets": [1]}, ROBOT)
    assert job_record(store, job_id).status == "queued"


def test_a_failure_the_full_disk_cannot_take_is_reported_and_stored_once_there_is_room(
    small_filesystem: Callable[[int], Path],
) -> None:
    directory = small_filesystem(1024)
    store = JobStore(directory / "jobs.db")
    job_id = store.submit("ik_batch", {"targets": list(range(20_000))}, ROBOT)
    store.claim_next()
    ballast = fill_filesystem(directory)
    with pytest.raises(sqlite3.OperationalError, match="database or disk is full"):
        store.fail(job_id, "chunk 0 could not be stored: database or disk is full")
    record = job_record(store, job_id)  # what this server reports (its routes read this store)
    assert record.status == "failed" and record.error is not None
    assert record.error.startswith("chunk 0 could not be stored") and record.finished_at
    assert [r.status for r in store.list_jobs()] == ["failed"]
    assert store.statuses([job_id]) == {job_id: "failed"}
    assert job_record(JobStore(directory / "jobs.db"), job_id).status == "running"  # on disk
    ballast.unlink()
    store.store_failures()
    stored = job_record(JobStore(directory / "jobs.db"), job_id)
    assert (stored.status, stored.error) == ("failed", record.error)


def test_a_new_database_is_of_the_current_schema_and_a_newer_one_is_refused(
    tmp_path: Path,
) -> None:
    path = tmp_path / "jobs.db"
    JobStore(path).close()
    with sqlite3.connect(path) as con:
        assert con.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        con.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    with pytest.raises(JobStoreError, match=f"schema version {SCHEMA_VERSION + 1}"):
        JobStore(path)
