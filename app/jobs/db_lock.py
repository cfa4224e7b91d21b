"""One job runner per job database: an exclusive lock on ``<db>.lock`` held while it runs.

A second server (or in-process batch run) on the same database would re-run the first one's
running jobs; with the lock it refuses with :class:`DatabaseInUseError` instead. The lock is an
``flock`` on an open file, so the kernel drops it when its holder dies (even by SIGKILL) and a
restart is never blocked by a stale lock. The lock file is found through the database's fully
resolved path, so every path naming the same database (a symlink, ``x/../jobs.db``) shares it.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path


class DatabaseInUseError(RuntimeError):
    """Another process runs the jobs of this database."""

    def __init__(self, db_path: Path, holder: str) -> None:
        self.db_path = db_path
        super().__init__(
            f"job database {db_path} is in use by another server ({holder}); stop it or "
            "give this one another --db"
        )


def lock_path(db_path: Path) -> Path:
    """The lock file of a job database: beside the file ``db_path`` names (symlinks followed)."""
    resolved = Path(os.path.realpath(db_path))
    return resolved.with_name(resolved.name + ".lock")


class DatabaseLock:
    """The exclusive runner lock of a job database.

    Args:
        db_path: The job database (its directory must exist).
    """

    def __init__(self, db_path: str | Path) -> None:
        self.db_path = Path(db_path)
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> None:
        """Take the lock without waiting.

        Raises:
            DatabaseInUseError: another process holds it.
        """
        if self._fd is not None:
            return
        path = lock_path(self.db_path)
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip()
            os.close(fd)
            raise DatabaseInUseError(self.db_path, holder or "process unknown") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()}\n".encode(), 0)
        self._fd = fd

    def release(self) -> None:
        """Drop the lock (the file stays; it is only a handle)."""
        fd, self._fd = self._fd, None
        if fd is not None:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)


def check_database_free(db_path: str | Path) -> None:
    """Raise :class:`DatabaseInUseError` if another process runs this database's jobs."""
    lock = DatabaseLock(db_path)
    lock.acquire()
    lock.release()
