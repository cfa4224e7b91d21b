"""Helpers the tests share (importable as ``origami_testing``; fixtures live in conftest.py)."""

from __future__ import annotations

import time
from collections.abc import Callable
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.studio import Studio

RunningStudio = Callable[..., AbstractContextManager["Studio"]]
"""The type of the ``running_studio`` fixture (a context-manager factory)."""


def wait_for(
    condition: Callable[[], Any],
    *,
    timeout: float = 20.0,
    what: str = "the condition",
    poll: float = 0.02,
) -> Any:
    """Poll ``condition`` until it returns something truthy and return that.

    Raises:
        AssertionError: still falsy after ``timeout`` seconds (the message names ``what``).
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)
