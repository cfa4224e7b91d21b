"""The job store: batch jobs, their finished chunks and results in one SQLite file (WAL).

Every state change is a committed transaction, so a job accepted by :meth:`JobStore.submit` is
never lost; finished chunks are kept so a job interrupted by a shutdown resumes where it stopped
(:meth:`JobStore.requeue_interrupted`). Connections are per thread; writers from several threads
or processes serialize on SQLite's lock (``busy_timeout``). A job's failure that a full disk has
no room for is reported by this store object until it can be written (:meth:`JobStore.fail`).
An older database is upgraded once when a store opens it (:mod:`app.jobs.schema_versions`).
"""

from __future__ import annotations

import os
import sqlite3
import threading
import time
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Literal

import orjson

from app.jobs.schema_versions import SCHEMA_VERSION, SchemaTooNewError, upgrade

JobStatus = Literal["queued", "running", "done", "failed", "cancelled"]
JOB_STATUSES: tuple[JobStatus, ...] = ("queued", "running", "done", "failed", "cancelled")
ACTIVE_STATUSES: tuple[JobStatus, ...] = ("queued", "running")

# A job's inputs (10,000 targets are a megabyte of JSON) live in their own table, written once:
# SQLite rewrites a whole row, overflow pages and all, whenever an update changes the size of
# one of its values, and a running job's row changes with every chunk.
_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    id TEXT PRIMARY KEY,
    kind TEXT NOT NULL,
    status TEXT NOT NULL,
    progress REAL NOT NULL DEFAULT 0,
    chunks_done INTEGER NOT NULL DEFAULT 0,
    chunks_total INTEGER,
    attempts INTEGER NOT NULL DEFAULT 0,
    created_at REAL NOT NULL,
    started_at REAL,
    finished_at REAL,
    error TEXT,
    result TEXT,
    note TEXT
);
CREATE INDEX IF NOT EXISTS jobs_status ON jobs (status, created_at);
CREATE TABLE IF NOT EXISTS job_inputs (
    job_id TEXT PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    params TEXT NOT NULL,
    robot TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS chunks (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    idx INTEGER NOT NULL,
    result TEXT NOT NULL,
    PRIMARY KEY (job_id, idx)
);
CREATE TABLE IF NOT EXISTS artifacts (
    job_id TEXT NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    media_type TEXT NOT NULL,
    data BLOB NOT NULL,
    PRIMARY KEY (job_id, name)
);
"""


def _json_text(value: Any) -> str:
    """Compact JSON text of params or a robot (orjson: ~5x faster than json on 10,000 targets)."""
    return orjson.dumps(value, option=orjson.OPT_NON_STR_KEYS).decode()


_AUTOCHECKPOINT_PAGES = 16384
"""Write-ahead log pages (4 KiB) past which a commit checkpoints by itself."""

_SUBMITTED_KEPT = 4
"""Params of the jobs submitted last through a store object that it keeps for its runner."""

_QUEUED_SQL = "SELECT id FROM jobs WHERE status = 'queued' ORDER BY created_at, rowid LIMIT 1"

_INFO_COLUMNS = (
    "id, kind, status, progress, chunks_done, chunks_total, attempts, created_at, started_at, "
    "finished_at, error, note"
)


@dataclass(frozen=True)
class JobRecord:
    """A job's bookkeeping (without params and result).

    Attributes:
        id: Job id (hex).
        kind: Job kind ("ik_batch", "sweep", ...).
        status: queued, running, done, failed or cancelled.
        progress: Fraction of chunks finished, 0..1.
        chunks_done: Chunks finished. chunks_total: Chunks planned (None before planning).
        attempts: How many times a runner picked the job up (> 1 after a restart).
        created_at, started_at, finished_at: Unix times (s); None until reached.
        error: Error message of a failed job.
        note: What a running job waits for ("waiting for the Dask scheduler"), else None.
    """

    id: str
    kind: str
    status: JobStatus
    progress: float
    chunks_done: int
    chunks_total: int | None
    attempts: int
    created_at: float
    started_at: float | None
    finished_at: float | None
    error: str | None
    note: str | None = None


@dataclass(frozen=True)
class ClaimedJob:
    """A job a runner took from the queue, with its inputs and finished chunks."""

    record: JobRecord
    params: dict[str, Any]
    robot: dict[str, Any]
    chunks: dict[int, str | bytes]


def database_error_text(exc: BaseException) -> str:
    """The message of a database error, with the likely cause where SQLite's is vague."""
    text = str(exc) or type(exc).__name__
    if getattr(exc, "sqlite_errorname", None) == "SQLITE_IOERR_SHMSIZE":
        text += " (its -shm file cannot grow: the disk is likely full)"
    return text


class JobStoreError(RuntimeError):
    """The job database cannot be opened or written (read-only, not a database, no space)."""

    def __init__(self, path: Path, cause: BaseException) -> None:
        self.path = path
        super().__init__(f"cannot use the job database {path}: {database_error_text(cause)}")


class ChunksMissingError(RuntimeError):
    """A job cannot be marked done: some of its planned chunks are not stored."""

    def __init__(self, job_id: str, *, stored: int, total: int) -> None:
        self.job_id = job_id
        self.stored = stored
        self.total = total
        super().__init__(f"only {stored} of {total} chunks are stored")


def _create_database(path: Path) -> None:
    """Create the job database ``path`` whole or not at all.

    It is made under a temporary name beside ``path`` and linked into place, so a failure (a
    full disk) leaves neither an empty nor a half-made database at ``path``.
    """
    temporary = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.new")
    try:
        db = sqlite3.connect(temporary, isolation_level=None)
        try:
            db.executescript(
                f"BEGIN IMMEDIATE; {_SCHEMA} PRAGMA user_version = {SCHEMA_VERSION}; COMMIT;"
            )
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("SELECT COUNT(*) FROM jobs").fetchone()  # room for the WAL's files too
        finally:
            db.close()
        try:
            os.link(temporary, path)
        except FileExistsError:
            pass  # another process created it meanwhile: that one is used
        except OSError:  # a filesystem without hard links
            if not path.exists():
                os.rename(temporary, path)
    finally:
        for suffix in ("", "-journal", "-wal", "-shm"):
            temporary.with_name(temporary.name + suffix).unlink(missing_ok=True)


class JobStore:
    """Jobs persisted in a SQLite database file.

    Args:
        path: Database file; created (with its directory) if missing, and then only whole.

    Raises:
        JobStoreError: the file cannot be created, read or written as a job database.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._local = threading.local()
        self._submitted: dict[str, dict[str, Any]] = {}  # params of the last jobs submitted here
        self._submitted_lock = threading.Lock()
        self._unstored_failures: dict[str, tuple[str, float]] = {}  # id -> (error, finished_at)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if not self.path.exists():  # (a symlink to nothing yet: its target is made)
                _create_database(Path(os.path.realpath(self.path)))
            upgrade(self._connection(), _SCHEMA)  # an older database, once
        except (sqlite3.Error, OSError, SchemaTooNewError) as exc:
            self.close()
            raise JobStoreError(self.path, exc) from None

    def _connection(self) -> sqlite3.Connection:
        db: sqlite3.Connection | None = getattr(self._local, "db", None)
        if db is None:
            db = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            db.row_factory = sqlite3.Row
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")
            db.execute("PRAGMA foreign_keys=ON")
            db.execute("PRAGMA busy_timeout=30000")
            # Deleted chunk texts and rewritten rows are zeroed only where that costs no extra
            # writes: a finished 10,000-target job would otherwise write its 10 MB twice more.
            db.execute("PRAGMA secure_delete=FAST")
            # A commit that finds the write-ahead log over this many pages copies it into the
            # database first (with two fsyncs). A runner's checkpoint thread does that between
            # commits (checkpoint()); this bound (64 MiB) is only for stores without a runner.
            db.execute(f"PRAGMA wal_autocheckpoint={_AUTOCHECKPOINT_PAGES}")
            self._local.db = db
        return db

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        db = self._connection()
        db.execute("BEGIN IMMEDIATE")
        try:
            yield db
            db.execute("COMMIT")
        except BaseException:
            # On a full disk SQLite may have rolled back by itself (a second ROLLBACK would
            # hide the error), or not (left open, it would refuse every later BEGIN here).
            if db.in_transaction:
                db.execute("ROLLBACK")
            raise

    def close(self) -> None:
        """Close this thread's connection (others close when their threads end)."""
        db = getattr(self._local, "db", None)
        if db is not None:
            db.close()
            self._local.db = None

    # --- submitting and reading -------------------------------------------------------

    def submit(self, kind: str, params: dict[str, Any], robot: dict[str, Any]) -> str:
        """Queue a job; returns its id once it is committed to disk.

        ``params`` is also kept by reference (do not change it afterwards) for a runner of this
        store object to claim without parsing it back: 10,000 targets take ~15 ms to parse.
        """
        job_id = uuid.uuid4().hex
        with self._transaction() as db:
            db.execute(
                "INSERT INTO jobs (id, kind, status, created_at) VALUES (?, ?, 'queued', ?)",
                (job_id, kind, time.time()),
            )
            db.execute(
                "INSERT INTO job_inputs (job_id, params, robot) VALUES (?, ?, ?)",
                (job_id, _json_text(params), _json_text(robot)),
            )
        with self._submitted_lock:
            self._submitted[job_id] = params
            while len(self._submitted) > _SUBMITTED_KEPT:
                del self._submitted[next(iter(self._submitted))]
        return job_id

    def get(self, job_id: str) -> JobRecord | None:
        """The job's bookkeeping, or None if there is no such job."""
        row = (
            self._connection()
            .execute(f"SELECT {_INFO_COLUMNS} FROM jobs WHERE id = ?", (job_id,))
            .fetchone()
        )
        return None if row is None else self._reported(JobRecord(**dict(row)))

    def _reported(self, record: JobRecord) -> JobRecord:
        """``record`` as this store reports it: failed if :meth:`fail` could not store that."""
        failure = self._unstored_failures.get(record.id)
        if failure is None or record.status != "running":
            return record
        error, finished_at = failure
        return replace(record, status="failed", error=error, finished_at=finished_at, note=None)

    def list_jobs(
        self,
        *,
        statuses: Sequence[JobStatus] | None = None,
        kind: str | None = None,
        limit: int = 100,
        offset: int = 0,
    ) -> list[JobRecord]:
        """Jobs, newest first, optionally filtered by status (as stored) and kind."""
        where, args = [], []
        if statuses:
            where.append(f"status IN ({', '.join('?' * len(statuses))})")
            args.extend(statuses)
        if kind is not None:
            where.append("kind = ?")
            args.append(kind)
        sql = f"SELECT {_INFO_COLUMNS} FROM jobs"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY created_at DESC, rowid DESC LIMIT ? OFFSET ?"
        rows = self._connection().execute(sql, (*args, limit, offset)).fetchall()
        return [self._reported(JobRecord(**dict(r))) for r in rows]

    def result_json(self, job_id: str) -> str | None:
        """The stored result of a done job as JSON text, or None."""
        row = (
            self._connection().execute("SELECT result FROM jobs WHERE id = ?", (job_id,)).fetchone()
        )
        return None if row is None else row["result"]

    def robot_json(self, job_id: str) -> str | None:
        """The robot a job was submitted for, as JSON text, or None if there is no such job."""
        row = (
            self._connection()
            .execute("SELECT robot FROM job_inputs WHERE job_id = ?", (job_id,))
            .fetchone()
        )
        return None if row is None else row["robot"]

    def artifact(self, job_id: str, name: str) -> tuple[str, bytes] | None:
        """(media type, bytes) of a stored artifact (e.g. the sweep's PNG), or None."""
        row = (
            self._connection()
            .execute(
                "SELECT media_type, data FROM artifacts WHERE job_id = ? AND name = ?",
                (job_id, name),
            )
            .fetchone()
        )
        return None if row is None else (row["media_type"], bytes(row["data"]))

    def cancel(self, job_id: str) -> bool:
        """Cancel a queued or running job; False if it had already finished."""
        with self._transaction() as db:
            cur = db.execute(
                "UPDATE jobs SET status = 'cancelled', note = NULL, finished_at = ? "
                "WHERE id = ? AND status IN ('queued', 'running')",
                (time.time(), job_id),
            )
            if cur.rowcount:
                db.execute("DELETE FROM chunks WHERE job_id = ?", (job_id,))
        return cur.rowcount > 0

    # --- used by the runner -----------------------------------------------------------

    def requeue_interrupted(self) -> int:
        """Put jobs left 'running' by a stopped runner back in the queue (chunks kept); a
        failure :meth:`fail` could not store is dropped: that job runs again."""
        with self._transaction() as db:
            requeued = db.execute(
                "UPDATE jobs SET status = 'queued', note = NULL WHERE status = 'running'"
            ).rowcount
        self._unstored_failures.clear()
        return requeued

    def checkpoint(self) -> None:
        """Copy the committed write-ahead log into the database file, without waiting for
        readers or writers (a passive checkpoint; run off the threads that commit)."""
        self._connection().execute("PRAGMA wal_checkpoint(PASSIVE)").fetchall()

    def claim_next(self) -> ClaimedJob | None:
        """Take the oldest queued job and mark it running; None if the queue is empty."""
        if self._connection().execute(_QUEUED_SQL).fetchone() is None:
            return None  # seen without taking the write lock (the runner asks every step)
        with self._transaction() as db:
            row = db.execute(_QUEUED_SQL).fetchone()
            if row is None:
                return None
            job_id = row["id"]
            db.execute(
                "UPDATE jobs SET status = 'running', attempts = attempts + 1, "
                "started_at = COALESCE(started_at, ?) WHERE id = ?",
                (time.time(), job_id),
            )
            with self._submitted_lock:
                params = self._submitted.pop(job_id, None)
            info = db.execute(f"SELECT {_INFO_COLUMNS} FROM jobs WHERE id = ?", (job_id,))
            record = JobRecord(**dict(info.fetchone()))
            columns = "robot" if params is not None else "params, robot"
            inputs = db.execute(
                f"SELECT {columns} FROM job_inputs WHERE job_id = ?", (job_id,)
            ).fetchone()
            chunks = {
                int(c["idx"]): c["result"]
                for c in db.execute("SELECT idx, result FROM chunks WHERE job_id = ?", (job_id,))
            }
        return ClaimedJob(
            record=record,
            params=orjson.loads(inputs["params"]) if params is None else params,
            robot=orjson.loads(inputs["robot"]),
            chunks=chunks,
        )

    def set_plan(self, job_id: str, chunks_total: int) -> None:
        """Record how many chunks the running job has."""
        with self._transaction() as db:
            db.execute(
                "UPDATE jobs SET chunks_total = ?, "
                "progress = CAST(chunks_done AS REAL) / MAX(?, 1) WHERE id = ?",
                (chunks_total, chunks_total, job_id),
            )

    def save_chunk(self, job_id: str, index: int, result: str | bytes) -> bool:
        """Store a finished chunk (JSON text, or NPZ bytes for kinds with array results) and
        update progress; False if the job is no longer running."""
        with self._transaction() as db:
            row = db.execute(
                "SELECT status, chunks_total FROM jobs WHERE id = ?", (job_id,)
            ).fetchone()
            if row is None or row["status"] != "running":
                return False
            db.execute(
                "INSERT OR REPLACE INTO chunks (job_id, idx, result) VALUES (?, ?, ?)",
                (job_id, index, result),
            )
            done = db.execute("SELECT COUNT(*) FROM chunks WHERE job_id = ?", (job_id,)).fetchone()[
                0
            ]
            total = row["chunks_total"] or done
            # Progress stays below 1 until the combined result is stored.
            db.execute(
                "UPDATE jobs SET chunks_done = ?, progress = ? WHERE id = ?",
                (done, min(done / max(total, 1), 0.999), job_id),
            )
        return True

    def finish(
        self,
        job_id: str,
        result_json: str | None,
        artifacts: dict[str, tuple[str, bytes]] | None = None,
        *,
        keep_chunks: bool = False,
    ) -> bool:
        """Mark the job done with its result; False if the job is not running.

        The chunks stored are counted in the same transaction: a job is done only with every
        planned chunk stored (a job never planned has none to count).

        Args:
            job_id: The job.
            result_json: The result as JSON text; None for a result kept as its chunks.
            artifacts: Files made from the result, by name: (media type, bytes).
            keep_chunks: The finished chunks are the result (read by :meth:`chunk_results`),
                so they are kept instead of deleted.

        Raises:
            ChunksMissingError: fewer chunks are stored than were planned (nothing changes).
        """
        with self._transaction() as db:
            row = db.execute(
                "SELECT status, chunks_total FROM jobs WHERE id = ?", (job_id,)
            ).fetchone()
            if row is None or row["status"] != "running":
                return False
            total = row["chunks_total"] or 0
            stored = db.execute(
                "SELECT COUNT(*) FROM chunks WHERE job_id = ? AND idx < ?", (job_id, total)
            ).fetchone()[0]
            if stored < total:
                raise ChunksMissingError(job_id, stored=stored, total=total)
            db.execute(
                "UPDATE jobs SET status = 'done', progress = 1, result = ?, note = NULL, "
                "finished_at = ? WHERE id = ?",
                (result_json, time.time(), job_id),
            )
            for name, (media_type, data) in (artifacts or {}).items():
                db.execute(
                    "INSERT OR REPLACE INTO artifacts (job_id, name, media_type, data) "
                    "VALUES (?, ?, ?, ?)",
                    (job_id, name, media_type, data),
                )
            if not keep_chunks:
                db.execute("DELETE FROM chunks WHERE job_id = ?", (job_id,))
        return True

    def chunk_results(self, job_id: str) -> list[str | bytes]:
        """The stored chunk results of a job, in chunk order (a done job's only if it kept them)."""
        rows = self._connection().execute(
            "SELECT result FROM chunks WHERE job_id = ? ORDER BY idx", (job_id,)
        )
        return [row["result"] for row in rows]

    def fail(self, job_id: str, error: str) -> None:
        """Mark a running job failed with ``error``.

        If the database cannot take even that (a full disk), this store object reports the job
        failed all the same (:meth:`get`, :meth:`list_jobs`, :meth:`statuses`) until
        :meth:`store_failures` writes it.

        Raises:
            sqlite3.Error: the failure is not stored (yet).
        """
        finished_at = time.time()
        try:
            self._store_failure(job_id, error, finished_at)
        except sqlite3.Error:
            self._unstored_failures[job_id] = (error, finished_at)
            raise

    def store_failures(self) -> None:
        """Write the failures :meth:`fail` could not store before.

        Raises:
            sqlite3.Error: the database still cannot take them.
        """
        for job_id, (error, finished_at) in list(self._unstored_failures.items()):
            self._store_failure(job_id, error, finished_at)

    def _store_failure(self, job_id: str, error: str, finished_at: float) -> None:
        with self._transaction() as db:
            db.execute(
                "UPDATE jobs SET status = 'failed', error = ?, note = NULL, finished_at = ? "
                "WHERE id = ? AND status = 'running'",
                (error, finished_at, job_id),
            )
            db.execute("DELETE FROM chunks WHERE job_id = ?", (job_id,))
        self._unstored_failures.pop(job_id, None)

    def set_note(self, job_ids: Sequence[str], note: str | None) -> None:
        """Show ``note`` (None: nothing) on the running jobs among ``job_ids``."""
        if not job_ids:
            return
        with self._transaction() as db:
            db.execute(
                f"UPDATE jobs SET note = ? WHERE status = 'running' "
                f"AND id IN ({', '.join('?' * len(job_ids))})",
                (note, *job_ids),
            )

    def statuses(self, job_ids: Sequence[str]) -> dict[str, JobStatus]:
        """Current status of each of ``job_ids`` (missing ids are left out)."""
        if not job_ids:
            return {}
        rows = (
            self._connection()
            .execute(
                f"SELECT id, status FROM jobs WHERE id IN ({', '.join('?' * len(job_ids))})",
                tuple(job_ids),
            )
            .fetchall()
        )
        failed = self._unstored_failures
        return {
            r["id"]: "failed" if r["status"] == "running" and r["id"] in failed else r["status"]
            for r in rows
        }
