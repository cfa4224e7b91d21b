import contextlib
import signal
from collections.abc import Iterator

import pytest

from app.interrupt import ctrl_c_received, remember_ctrl_c


@pytest.fixture
def remembering() -> Iterator[None]:
    previous = signal.getsignal(signal.SIGINT)
    remember_ctrl_c()
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def test_ctrl_c_raises_keyboard_interrupt_as_python_does(remembering: None) -> None:
    assert not ctrl_c_received()
    with pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
    assert ctrl_c_received()


def test_a_ctrl_c_swallowed_by_library_code_is_still_seen(remembering: None) -> None:
    with contextlib.suppress(BaseException):  # what a bare ``except:`` in library code does
        signal.raise_signal(signal.SIGINT)
    assert ctrl_c_received()


def test_remembering_again_forgets_an_earlier_ctrl_c(remembering: None) -> None:
    with pytest.raises(KeyboardInterrupt):
        signal.raise_signal(signal.SIGINT)
    remember_ctrl_c()
    assert not ctrl_c_received()
