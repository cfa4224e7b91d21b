"""Ctrl-C remembered: raised as Python does, seen even when swallowed, and not printed as an
"ignored" traceback when it lands in a weakref callback or finalizer (other errors there are)."""

import contextlib
import gc
import signal
import sys
import weakref
from collections.abc import Iterator
from typing import Any

import pytest

from app.process.interrupt import ctrl_c_received, remember_ctrl_c


@pytest.fixture
def remembering(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[Any]]:
    """Ctrl-C remembered; yields what would be reported as "Exception ignored in ..."."""
    reported: list[Any] = []
    monkeypatch.setattr(sys, "unraisablehook", reported.append)
    previous = signal.getsignal(signal.SIGINT)
    remember_ctrl_c()
    try:
        yield reported
    finally:
        signal.signal(signal.SIGINT, previous)


def test_ctrl_c_raises_keyboard_interrupt_as_python_does(remembering: list[Any]) -> None:
    assert not ctrl_c_received()
    with pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
    assert ctrl_c_received()


def test_a_ctrl_c_swallowed_by_library_code_is_still_seen(remembering: list[Any]) -> None:
    with contextlib.suppress(BaseException):  # what a bare ``except:`` in library code does
        signal.raise_signal(signal.SIGINT)
    assert ctrl_c_received()


def test_remembering_again_forgets_an_earlier_ctrl_c(remembering: list[Any]) -> None:
    with pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
    remember_ctrl_c()
    assert not ctrl_c_received()


class _Thing:
    pass


def _drop_with_callback_raising(error: BaseException) -> None:
    """Drop an object whose weakref callback raises ``error``: Python can only report it."""

    def callback(ref: object) -> None:
        raise error

    thing = _Thing()
    ref = weakref.ref(thing, callback)
    del thing
    gc.collect()
    assert ref() is None


def test_a_ctrl_c_inside_a_weakref_callback_is_remembered_not_printed(
    remembering: list[Any],
) -> None:
    with contextlib.suppress(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
    _drop_with_callback_raising(KeyboardInterrupt())
    assert remembering == [] and ctrl_c_received()


def test_other_errors_inside_callbacks_are_still_reported(remembering: list[Any]) -> None:
    _drop_with_callback_raising(ValueError("broken finalizer"))
    assert [type(r.exc_value) for r in remembering] == [ValueError]
