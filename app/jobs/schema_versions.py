"""The job database's schema versions (SQLite's ``PRAGMA user_version``) and the upgrades
between them. A store that opens an older database upgrades it once, one version per
transaction; it refuses a database of a newer version than it knows.

Versions:
    0: before versioning. Jobs kept their params and robot in their row of ``jobs``, or
        lacked ``note``; ``ik_batch`` chunks held every array (arcs, the 4x4 tip transforms,
        statuses as text).
    1: params and robot in ``job_inputs``; ``jobs.note``.
    2: ``ik_batch`` chunks as that kind stores them (no arcs, 3x4 tip transforms, status
        codes: :func:`app.jobs.kinds.ik_batch.stored_arrays`).
"""

from __future__ import annotations

import sqlite3
import zipfile
from collections.abc import Callable

SCHEMA_VERSION = 2
"""The version this server writes and reads."""


class SchemaTooNewError(RuntimeError):
    """The database was written by a newer server: its schema version is above ours."""

    def __init__(self, version: int) -> None:
        self.version = version
        super().__init__(
            f"it was written by a newer Origami Studio (schema version {version}; this one "
            f"reads up to {SCHEMA_VERSION})"
        )


def schema_version(db: sqlite3.Connection) -> int:
    """The database's schema version."""
    return int(db.execute("PRAGMA user_version").fetchone()[0])


def upgrade(db: sqlite3.Connection, schema: str) -> None:
    """Bring the database of connection ``db`` (autocommit) to :data:`SCHEMA_VERSION`.

    Args:
        db: The connection (``isolation_level=None``).
        schema: The current tables' ``CREATE ... IF NOT EXISTS`` script.

    Raises:
        SchemaTooNewError: the database is of a newer version.
        sqlite3.Error: the database cannot be read or written.
    """
    version = schema_version(db)
    if version > SCHEMA_VERSION:
        raise SchemaTooNewError(version)
    steps: dict[int, Callable[[sqlite3.Connection], None]] = {
        1: lambda con: _to_version_1(con, schema),
        2: _to_version_2,
    }
    for target in range(version + 1, SCHEMA_VERSION + 1):
        db.execute("BEGIN IMMEDIATE")
        try:
            if schema_version(db) < target:  # another process may have upgraded meanwhile
                steps[target](db)
                db.execute(f"PRAGMA user_version = {target}")
        except BaseException:
            db.execute("ROLLBACK")
            raise
        db.execute("COMMIT")


def _to_version_1(db: sqlite3.Connection, schema: str) -> None:
    """The tables and columns of version 1; params and robot moved into ``job_inputs``."""
    for statement in schema.split(";"):
        if statement.strip():
            db.execute(statement)
    columns = {row[1] for row in db.execute("PRAGMA table_info(jobs)")}
    if "note" not in columns:
        db.execute("ALTER TABLE jobs ADD COLUMN note TEXT")
    if "params" in columns:
        db.execute(
            "INSERT OR IGNORE INTO job_inputs (job_id, params, robot) "
            "SELECT id, params, robot FROM jobs"
        )
        db.execute("ALTER TABLE jobs DROP COLUMN params")
        db.execute("ALTER TABLE jobs DROP COLUMN robot")


def _to_version_2(db: sqlite3.Connection) -> None:
    """``ik_batch`` chunks stored whole rewritten as the kind stores them."""
    # Imported here: only an old database needs the kind's encoding.
    from app.jobs.array_result import arrays_of_npz, npz_bytes
    from app.jobs.kinds.ik_batch import stored_arrays

    rows = db.execute(
        "SELECT chunks.rowid, chunks.result FROM chunks JOIN jobs ON jobs.id = chunks.job_id "
        "WHERE jobs.kind = 'ik_batch' AND typeof(chunks.result) = 'blob'"
    ).fetchall()
    for rowid, result in rows:
        try:
            arrays = arrays_of_npz(bytes(result))
        except (ValueError, OSError, zipfile.BadZipFile):
            continue  # not an array chunk: its job recomputes or refuses it as before
        if "arcs" in arrays:
            compact = npz_bytes(stored_arrays(arrays))
            db.execute("UPDATE chunks SET result = ? WHERE rowid = ?", (compact, rowid))
