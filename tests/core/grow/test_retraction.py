"""The retraction: from a shape back to the straight, compressed arm, tip module first."""

from __future__ import annotations

import numpy as np
import pytest

from core import Robot
from core.errors import InvalidInput
from core.grow import retraction

BENT = np.array([[0.058, 0.054, 0.057], [0.082, 0.099, 0.089], [0.072, 0.027, 0.048]])
"""Three bent modules (m): the arm through wall_one_hole's hole."""


def test_it_starts_at_the_shape_and_ends_at_the_compressed_arm_within_the_bounds() -> None:
    robot = Robot()
    way = retraction(robot, BENT)
    assert way.shape == (30, 3, 3)
    np.testing.assert_array_equal(way[0], BENT)
    np.testing.assert_allclose(way[-1], robot.straight_tendons(), atol=1e-12)
    assert (way >= robot.tendon_lower - 1e-12).all() and (way <= robot.tendon_upper + 1e-12).all()


def test_the_tip_module_goes_first_and_the_base_module_last() -> None:
    robot = Robot()
    way = retraction(robot, BENT)
    moved = np.abs(way - BENT).max(axis=2) > 1e-9  # (K, N): has module i left its shape?
    first_move = [int(np.argmax(moved[:, i])) for i in range(robot.n_modules)]
    assert first_move[2] < first_move[1] < first_move[0]
    # While the tip module retracts, the two behind it keep their arcs.
    assert not moved[: first_move[1], :2].any()
    # A straight line in tendon space would move all three from the first step on.
    line = np.linspace(BENT, robot.straight_tendons(), 30)
    assert (np.abs(line[1] - BENT).max(axis=1) > 1e-9).all()


def test_bad_input_names_the_field() -> None:
    robot = Robot()
    with pytest.raises(InvalidInput, match="steps"):
        retraction(robot, BENT, steps=1)
    with pytest.raises(InvalidInput, match=r"tendons\[0\]\[0\]"):
        retraction(robot, np.full((3, 3), 0.5))
