"""Shared fixtures."""

from __future__ import annotations

import pytest

from core.robot import Robot


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The default seed robot (Table 1)."""
    return Robot()
