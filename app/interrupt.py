"""Ctrl-C that is never lost: remembered even when library code swallows the interrupt.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the main thread happens to be.
While a command still imports and builds, that can be inside a finalizer run by the garbage
collector or an optional import guarded by a bare ``except``: the exception is printed as
"ignored" or dropped, and the command carries on as if the user had not pressed Ctrl-C (seen
as a server that kept serving after one Ctrl-C at start-up). :func:`remember_ctrl_c` installs a
handler that records the signal before raising, so start-up can check
:func:`ctrl_c_received` at its milestones and stop (an interrupt that Python could only report
as "ignored" is not printed), and :func:`leave_interrupted` then exits.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from types import FrameType
from typing import NoReturn

_received = threading.Event()
_reported_by = sys.unraisablehook  # the hook errors Python cannot raise go to otherwise


def remember_ctrl_c() -> None:
    """Handle SIGINT by recording it, then raising ``KeyboardInterrupt`` as Python does.

    Call from the main thread, first thing in a command.
    """
    global _reported_by
    _received.clear()
    signal.signal(signal.SIGINT, _on_sigint)
    if sys.unraisablehook is not _report_unraisable:
        _reported_by = sys.unraisablehook
        sys.unraisablehook = _report_unraisable


def ctrl_c_received() -> bool:
    """Whether SIGINT reached this process since :func:`remember_ctrl_c`."""
    return _received.is_set()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _received.set()
    raise KeyboardInterrupt


def _report_unraisable(unraisable: sys.UnraisableHookArgs) -> None:
    # A Ctrl-C raised inside a finalizer or weakref callback (importlib's module locks) is
    # remembered: the command stops at its next milestone, so no traceback is printed.
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and _received.is_set():
        return
    _reported_by(unraisable)


def leave_interrupted() -> NoReturn:
    """Say "interrupted" and exit with 130 at once, for a Ctrl-C that stopped a command (its
    ``with`` blocks and ``finally`` clauses ran on the way here).

    The interpreter's own exit would stop the daemon threads that may still be loading compiled
    kernels, and one stopped inside casadi's C++ code aborts the process ("FATAL: exception not
    rethrown") instead of exiting 130. Exit handlers are skipped: worker processes die with
    their parent.
    """
    print("interrupted", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(130)
