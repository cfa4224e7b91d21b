"""A tabulated inverse for first guesses: a target's tip position (and tip axis) -> the
tendons of the nearest tip in a fixed table of sampled in-bound configurations.

The table holds :data:`TABLE_SIZE` tendon vectors drawn uniformly within the bounds (fixed
RNG seed, plus the straight arm) and their tips (base frame), searched with a k-d tree
(:class:`scipy.spatial.KDTree`). Position targets are matched on the tip position (m);
position + axis and pose targets on [position; :data:`AXIS_LENGTH_SCALE` · tip axis], i.e.
one unit of axis difference counts as that many metres. Opt in with
``IKOptions(first_guess="table")``.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from core.kinematics.tip_batch import compiled_tip_batch
from core.robot import Robot
from core.targets import TargetKind

if TYPE_CHECKING:  # scipy.spatial costs ~0.3 s to import: loaded with the first table
    from scipy.spatial import KDTree

TABLE_SIZE = 8192
"""Sampled configurations in the table."""

AXIS_LENGTH_SCALE = 0.1
"""Metres per unit of tip-axis difference when matching position + axis targets."""

_SEED = 20_261_215


class FirstGuessTable:
    """Sampled configurations and their tips, searchable by target.

    Attributes:
        tendons: (K, 3N) sampled tendon vectors (m).
        positions: (K, 3) their tip positions (m). axes: (K, 3) their unit tip axes.
    """

    def __init__(self, robot: Robot, *, size: int = TABLE_SIZE) -> None:
        from scipy.spatial import KDTree

        rng = np.random.default_rng(_SEED)
        upper = robot.tendon_upper.reshape(-1)
        tendons = rng.uniform(0.0, 1.0, (size, upper.size)) * upper
        tendons[0] = 0.0  # the straight arm
        out = compiled_tip_batch(robot)(tendons)
        self.tendons = tendons
        self.positions = out[:, 0:3].copy()
        self.axes = out[:, 3:6].copy()
        self._by_position: KDTree = KDTree(self.positions)
        self._by_pose: KDTree = KDTree(np.hstack([self.positions, AXIS_LENGTH_SCALE * self.axes]))

    def nearest(
        self,
        kind: TargetKind,
        positions: NDArray[np.float64],
        axes: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Tendons (B, 3N) of the nearest table tip to each target (positions (B, 3) (m),
        unit axes (B, 3) for position + axis and pose targets)."""
        if kind == "position" or axes is None:
            _, index = self._by_position.query(positions)
        else:
            _, index = self._by_pose.query(np.hstack([positions, AXIS_LENGTH_SCALE * axes]))
        return self.tendons[np.asarray(index)]


@functools.lru_cache(maxsize=8)
def first_guess_table(robot: Robot) -> FirstGuessTable:
    """The table of ``robot`` (built once per process, ~10 ms once the kernel is cached)."""
    return FirstGuessTable(robot)
