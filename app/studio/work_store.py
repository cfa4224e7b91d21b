"""The file a studio keeps its work in: written atomically, read back at start.

A write goes to a temporary file beside the target, is flushed to the disk and then renamed
over it, so a crash or a full disk leaves the previous work whole. A file that cannot be read
(damaged, or written by a newer studio) is renamed aside, never deleted, and said once.
"""

from __future__ import annotations

import contextlib
import logging
import os
import tempfile
import threading
import time
from pathlib import Path

from app.schemas.studio_work import NewerWork, StudioWork, parse_work, work_to_json
from core.errors import InvalidInput

_log = logging.getLogger(__name__)


class WorkStore:
    """One work file.

    Args:
        path: The file (its folder is made on the first write).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._lock = threading.Lock()
        self._failure = ""

    def load(self) -> tuple[StudioWork | None, str]:
        """The kept work (None if there is none or it cannot be read) and a notice ("" when
        all is well). An unreadable file is renamed aside (``*.damaged-<time>.json``, or
        ``*.newer-<time>.json`` for a newer studio's) and the notice says where."""
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return None, ""
        except OSError as exc:
            return None, self.set_aside(f"cannot be read ({exc.strerror or exc})", kind=None)
        try:
            return parse_work(data), ""
        except NewerWork as exc:
            return None, self.set_aside(f"is from a newer studio ({exc})", kind="newer")
        except (InvalidInput, RecursionError) as exc:  # RecursionError: absurdly nested JSON
            return None, self.set_aside(f"is damaged ({exc})", kind="damaged")

    def set_aside(self, problem: str, *, kind: str | None) -> str:
        """Rename the file to ``<stem>.<kind>-<time>.json`` (None: leave it) and say why
        (``problem``, e.g. "is damaged (...)") in the log; returns the notice."""
        moved = ""
        if kind is not None:
            stamp = time.strftime("%Y%m%dT%H%M%S")
            target = self.path.with_name(f"{self.path.stem}.{kind}-{stamp}{self.path.suffix}")
            try:
                os.replace(self.path, target)
                moved = f"; it was set aside as {target}"
            except OSError as exc:
                moved = f"; it could not be set aside ({exc.strerror or exc})"
        notice = f"The saved studio work {self.path} {problem}{moved}. The studio starts afresh."
        _log.warning("%s", notice)
        return notice

    def write(self, work: StudioWork) -> str:
        """Write ``work`` in place of the file's; returns "" or why it failed (logged once
        per new reason; the previous file is left whole)."""
        data = work_to_json(work)
        with self._lock:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                fd, temp = tempfile.mkstemp(
                    dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp"
                )
                try:
                    with os.fdopen(fd, "wb") as out:
                        out.write(data)
                        out.flush()
                        os.fsync(out.fileno())
                    os.replace(temp, self.path)
                except BaseException:
                    with contextlib.suppress(OSError):
                        os.unlink(temp)
                    raise
                with contextlib.suppress(OSError):  # the rename itself on the disk
                    directory = os.open(self.path.parent, os.O_RDONLY)
                    try:
                        os.fsync(directory)
                    finally:
                        os.close(directory)
            except OSError as exc:
                reason = exc.strerror or str(exc)
                failure = f"The studio work could not be saved to {self.path}: {reason}"
                if failure != self._failure:
                    _log.warning("%s", failure)
                self._failure = failure
                return failure
            self._failure = ""
            return ""
