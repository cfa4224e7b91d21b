"""Ctrl-C that is never lost: remembered even when library code swallows the interrupt.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the main thread happens to be.
While a command still imports and builds, that can be inside a finalizer run by the garbage
collector or an optional import guarded by a bare ``except``: the exception is printed as
"ignored" or dropped, and the command carries on as if the user had not pressed Ctrl-C (seen
as a server that kept serving after one Ctrl-C at start-up). :func:`remember_ctrl_c` installs a
handler that records the signal before raising, so start-up can check
:func:`ctrl_c_received` at its milestones and stop (an interrupt that Python could only report
as "ignored" is not printed), and :func:`leave_interrupted` then exits.

A server has nothing to wind down while it starts: :func:`exit_on_ctrl_c` makes SIGINT leave at
once instead (no exception is raised into whatever code is running, so none can swallow it or
turn it into another error), until the server hands the signal to its graceful shutdown.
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


def exit_on_ctrl_c() -> None:
    """Handle SIGINT by saying "interrupted" and exiting with 130 at once
    (:func:`leave_interrupted`).

    Call from the main thread, first thing in a command that has nothing to wind down yet.
    """
    signal.signal(signal.SIGINT, _leave_on_signal)


def ctrl_c_received() -> bool:
    """Whether SIGINT reached this process since :func:`remember_ctrl_c`."""
    return _received.is_set()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _received.set()
    raise KeyboardInterrupt


def _leave_on_signal(signum: int, frame: FrameType | None) -> None:
    leave_interrupted(signum)


def _report_unraisable(unraisable: sys.UnraisableHookArgs) -> None:
    # A Ctrl-C raised inside a finalizer or weakref callback (importlib's module locks) is
    # remembered: the command stops at its next milestone, so no traceback is printed.
    if isinstance(unraisable.exc_value, KeyboardInterrupt) and _received.is_set():
        return
    _reported_by(unraisable)


def leave_interrupted(signum: int = signal.SIGINT) -> NoReturn:
    """Say "interrupted" and exit with 128 + ``signum`` (130 for Ctrl-C) at once, for a signal
    that stopped a command (its ``with`` blocks and ``finally`` clauses ran on the way here, or
    it had nothing to wind down).

    The interpreter's own exit would stop the daemon threads that may still be loading compiled
    kernels, and one stopped inside casadi's C++ code aborts the process ("FATAL: exception not
    rethrown") instead of exiting 130. Exit handlers are skipped: worker processes die with
    their parent.
    """
    print("interrupted" if signum == signal.SIGINT else "terminated", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(128 + signum)
