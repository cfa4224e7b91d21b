"""Tendon extensions <-> arc parameters against the paper's closed forms (A1.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.kinematics import arc_parameters, arcs_within_bounds, tendons_from_arcs
from core.robot import Robot

ROBOT = Robot()
extension = st.floats(min_value=0.0, max_value=0.1, allow_nan=False)


def seed_arc(l1: float, l2: float, l3: float, *, L0: float, r: float) -> tuple[float, float, float]:
    """Paper A1.3 as printed (with its l1²+l1²+l1² typo corrected to l1²+l2²+l3²)."""
    S = (3 * L0 + l1 + l2 + l3) / 3
    theta = 2 * math.sqrt(max(l1**2 + l2**2 + l3**2 - l1 * l2 - l1 * l3 - l2 * l3, 0.0)) / (3 * r)
    phi = math.atan2(math.sqrt(3) * (l3 - l2), l2 + l3 - 2 * l1)
    return S, theta, phi


@settings(max_examples=200, deadline=None)
@given(st.lists(extension, min_size=9, max_size=9))
def test_arc_parameters_match_seed_closed_form(values: list[float]) -> None:
    tendons = np.array(values).reshape(3, 3)
    arcs = arc_parameters(ROBOT, tendons)
    for i, (l1, l2, l3) in enumerate(tendons):
        S, theta, phi = seed_arc(l1, l2, l3, L0=0.08, r=0.04)
        assert arcs[i, 0] == pytest.approx(S, abs=1e-12)
        # The closed form loses ~1e-8 rad to cancellation under its square root near straight.
        assert arcs[i, 1] == pytest.approx(theta, abs=1e-7)
        if arcs[i, 1] > 1e-6:
            assert math.cos(arcs[i, 2] - phi) == pytest.approx(1.0, abs=1e-9)


@settings(max_examples=200, deadline=None)
@given(st.lists(extension, min_size=9, max_size=9))
def test_round_trip_tendons_arcs_tendons(values: list[float]) -> None:
    tendons = np.array(values).reshape(3, 3)
    back = tendons_from_arcs(ROBOT, arc_parameters(ROBOT, tendons))
    np.testing.assert_allclose(back, tendons, atol=1e-12)


def test_straight_module_has_zero_bend_and_no_nan() -> None:
    arcs = arc_parameters(ROBOT, np.full((3, 3), 0.05))
    np.testing.assert_allclose(arcs[:, 1], 0.0, atol=1e-15)
    np.testing.assert_allclose(arcs[:, 0], 0.13)
    assert np.all(np.isfinite(arcs))


def test_tendon_pulled_bends_towards_it() -> None:
    # Shortening tendon 1 (sigma = 0) relative to the others bends the module towards +x.
    arcs = arc_parameters(ROBOT, [[0.0, 0.05, 0.05], [0, 0, 0], [0, 0, 0]])
    assert arcs[0, 2] == pytest.approx(0.0)
    assert arcs[0, 1] > 0


def test_bounds_check_on_arcs() -> None:
    assert arcs_within_bounds(ROBOT, [[0.13, 0.5, 0.3]] * 3)
    assert not arcs_within_bounds(ROBOT, [[0.13, 3.0, 0.3]] * 3)
    with pytest.raises(ValueError, match="shape"):
        tendons_from_arcs(ROBOT, np.zeros((2, 3)))
