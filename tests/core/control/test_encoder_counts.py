"""Tendon metres <-> encoder counts from the robot's spool radius and encoder resolution."""

import math

import numpy as np
import pytest

from core.control import counts_to_tendons, tendons_to_counts
from core.robot import Actuation, Robot


def test_one_spool_revolution_is_counts_per_revolution() -> None:
    robot = Robot(actuation=Actuation(spool_radius=0.006, counts_per_revolution=2048))
    circumference = 2 * math.pi * 0.006
    counts = tendons_to_counts(robot, np.full((3, 3), circumference))
    assert np.all(counts == 2048)
    assert counts.dtype == np.int64


def test_round_trip_is_within_half_a_count() -> None:
    robot = Robot()
    rng = np.random.default_rng(1)
    tendons = rng.uniform(0, 0.1, (3, 3))
    back = counts_to_tendons(robot, tendons_to_counts(robot, tendons))
    assert np.abs(back - tendons).max() <= robot.actuation.metres_per_count / 2 + 1e-15


def test_flat_counts_are_accepted_and_bad_input_refused() -> None:
    robot = Robot()
    assert counts_to_tendons(robot, np.arange(9)).shape == (3, 3)
    with pytest.raises(ValueError, match="integers"):
        counts_to_tendons(robot, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape"):
        counts_to_tendons(robot, np.zeros((2, 3), dtype=int))
    with pytest.raises(ValueError, match="outside"):
        tendons_to_counts(robot, np.full((3, 3), 0.5))
