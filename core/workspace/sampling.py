"""Tendon configurations drawn uniformly within the tendon bounds (paper A1.3)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.robot import Robot

MAX_SAMPLES = 10_000_000
"""Most configurations one call draws."""


def sample_tendons(
    robot: Robot, *, count: int, seed: int | tuple[int, ...] = 0
) -> NDArray[np.float64]:
    """``count`` tendon configurations, each tendon uniform in [0, Lmax - L0].

    Args:
        robot: The robot.
        count: Number of configurations, in [1, 10,000,000].
        seed: RNG seed (an int or a tuple, e.g. (seed, chunk index)); same seed, same samples.

    Returns:
        Tendon extensions (count, N, 3) (m), every one within the robot's bounds.
    """
    if isinstance(count, bool) or not isinstance(count, int | np.integer):
        raise InvalidInput("samples", f"must be an integer, got {count!r}")
    if not 1 <= count <= MAX_SAMPLES:
        raise InvalidInput("samples", f"must be in [1, {MAX_SAMPLES}], got {count}")
    rng = np.random.default_rng(seed)
    lower, upper = robot.tendon_lower, robot.tendon_upper
    unit = rng.random((int(count), robot.n_modules, 3))
    return lower + unit * (upper - lower)
