"""Ctrl-C that is never lost: remembered even when library code swallows the interrupt.

Python turns SIGINT into a ``KeyboardInterrupt`` raised wherever the main thread happens to be.
While a command still imports and builds, that can be inside a finalizer run by the garbage
collector or an optional import guarded by a bare ``except``: the exception is printed as
"ignored" or dropped, and the command carries on as if the user had not pressed Ctrl-C (seen
as a server that kept serving after one Ctrl-C at start-up). :func:`remember_ctrl_c` installs a
handler that records the signal before raising, so start-up can check
:func:`ctrl_c_received` at its milestones and stop.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

_received = threading.Event()


def remember_ctrl_c() -> None:
    """Handle SIGINT by recording it, then raising ``KeyboardInterrupt`` as Python does.

    Call from the main thread, first thing in a command.
    """
    _received.clear()
    signal.signal(signal.SIGINT, _on_sigint)


def ctrl_c_received() -> bool:
    """Whether SIGINT reached this process since :func:`remember_ctrl_c`."""
    return _received.is_set()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _received.set()
    raise KeyboardInterrupt
