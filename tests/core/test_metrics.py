"""Smoothness metric (paper Fig. 4C)."""

from __future__ import annotations

import numpy as np
import pytest

from core.metrics import smoothness


def test_smoothness_sums_absolute_tendon_changes() -> None:
    q = np.zeros((3, 2, 3))
    q[1, 0, 0] = 0.01
    q[2, 0, 0] = -0.02  # back down: |0.01| + |-0.03|
    assert smoothness(q) == pytest.approx(0.04)
    assert smoothness(q, initial=np.full((2, 3), 0.001)) == pytest.approx(0.04 + 6 * 0.001)


def test_smoothness_rejects_flat_input() -> None:
    with pytest.raises(ValueError, match="shape"):
        smoothness(np.zeros(3))
