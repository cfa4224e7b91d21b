"""Tendon extensions (m) <-> spool encoder counts (paper: LS7366R quadrature counters).

Count 0 is the homed position, tendon extension 0 (straight, fully compressed module); one
count is ``2 pi spool_radius / counts_per_revolution`` metres of tendon.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.robot import Robot

COUNT_LIMIT = 2**31 - 1
"""Largest magnitude an int32 count field carries."""


def tendons_to_counts(robot: Robot, tendons: ArrayLike) -> NDArray[np.int64]:
    """Nearest encoder counts (N, 3) for tendon extensions (N, 3) or (3N,) (m).

    Raises:
        ValueError: wrong shape, non-finite or out-of-bound extensions.
    """
    arr = robot.check_tendons(tendons)
    counts = np.rint(arr / robot.actuation.metres_per_count)
    if np.any(np.abs(counts) > COUNT_LIMIT):
        raise InvalidInput("tendon counts", "extension does not fit an int32 encoder count")
    return counts.astype(np.int64)


def counts_to_tendons(robot: Robot, counts: ArrayLike) -> NDArray[np.float64]:
    """Tendon extensions (N, 3) (m) for encoder counts (N, 3) or (3N,); not clamped.

    Raises:
        ValueError: wrong shape or non-integer values.
    """
    arr = np.asarray(counts)
    n = robot.n_modules
    if arr.shape == (3 * n,):
        arr = arr.reshape(n, 3)
    if arr.shape != (n, 3):
        raise InvalidInput("counts", f"expected shape ({n}, 3) or ({3 * n},), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        raise InvalidInput("counts", f"expected integers, got dtype {arr.dtype}")
    return arr.astype(np.float64) * robot.actuation.metres_per_count
