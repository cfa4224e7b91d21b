"""The growth schedule of grow-to-shape: which length each module has at each growth step.

The arm grows from the base to the tip (paper "Grow-to-shape algorithm"): an optional base
linear stage first inserts the whole compressed arm along the path's leading straight part,
then module 1 extends from its minimum to its final length, then module 2, and so on. At every
step module m occupies the path interval [d + sum_{k<m} s_k, d + sum_{k<=m} s_k] (d = stage
insertion), and its M backbone points are matched to the path at equal arc length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.grow.arc_path import STRAIGHT_CURVATURE, ArcPath
from core.robot import Robot

_LENGTH_SLACK = 1e-9


@dataclass(frozen=True, eq=False)
class GrowthSchedule:
    """Stage insertion and module lengths per growth step.

    Attributes:
        stage: Base stage insertion d per step (m), shape (K,).
        lengths: Module arc lengths per step (m), shape (K, N).
    """

    stage: NDArray[np.float64]
    lengths: NDArray[np.float64]

    @property
    def n_steps(self) -> int:
        """Number of growth steps K (including the start and the final shape)."""
        return int(self.stage.size)

    @property
    def tip_arc_length(self) -> NDArray[np.float64]:
        """Path arc length the tip should be at, per step (m), shape (K,)."""
        return self.stage + self.lengths.sum(axis=1)


def leading_straight_length(path: ArcPath) -> float:
    """Length of the path's leading straight arcs (m): where a base stage can insert."""
    total = 0.0
    for S, K in zip(path.lengths, path.curvatures, strict=True):
        if K > STRAIGHT_CURVATURE:
            break
        total += float(S)
    return total


def final_configuration(
    robot: Robot, path: ArcPath, *, base_stage: float | None = None
) -> tuple[float, NDArray[np.float64]]:
    """Stage insertion (m) and module lengths (N,) (m) of the final shape along ``path``.

    The stage takes as much of the leading straight part as it may (at most ``base_stage``)
    while leaving the modules at least their minimum lengths. Modules take the remaining arcs
    one to one when there are N of them within the length limits, else equal shares.

    Raises:
        ValueError: the path is shorter than the compressed arm or longer than the extended
            arm plus the stage.
    """
    L0 = robot.min_lengths
    Lmax = np.array([m.max_length for m in robot.modules])
    total = path.total_length
    stage = 0.0
    if base_stage is not None:
        if not np.isfinite(base_stage) or base_stage < 0.0:
            raise InvalidInput("base_stage", f"must be a finite insertion >= 0 m, got {base_stage}")
        stage = max(0.0, min(base_stage, leading_straight_length(path), total - L0.sum()))
    rest = total - stage
    if rest < L0.sum() - _LENGTH_SLACK:
        raise InvalidInput(
            "path",
            f"total length {total:.4g} m is shorter than the compressed arm ({L0.sum():.4g} m)",
        )
    if rest > Lmax.sum() + _LENGTH_SLACK:
        reach = Lmax.sum() + stage
        raise InvalidInput(
            "path",
            f"total length {total:.4g} m exceeds what the arm can cover "
            f"({reach:.4g} m: modules fully extended"
            + (f" plus {stage:.4g} m of stage insertion)" if base_stage is not None else ")"),
        )
    bounds = path.boundaries
    cuts = bounds[(bounds > stage + _LENGTH_SLACK) & (bounds < total - _LENGTH_SLACK)]
    pieces = np.diff(np.concatenate([[stage], cuts, [total]]))
    if (
        pieces.size == robot.n_modules
        and np.all(pieces >= L0 - _LENGTH_SLACK)
        and np.all(pieces <= Lmax + _LENGTH_SLACK)
    ):
        return stage, np.clip(pieces, L0, Lmax)
    share = rest / robot.n_modules
    lengths = np.clip(np.full(robot.n_modules, share), L0, Lmax)
    # Unequal module limits: hand the remainder to modules that still have room.
    for i in range(robot.n_modules):
        missing = rest - lengths.sum()
        lengths[i] = np.clip(lengths[i] + missing, L0[i], Lmax[i])
    return stage, lengths


def growth_schedule(
    robot: Robot, path: ArcPath, *, steps: int, base_stage: float | None = None
) -> GrowthSchedule:
    """Evenly spaced growth steps from the compressed arm (step 0) to the final shape.

    Args:
        robot: The robot (its module minimum lengths are where growth starts).
        path: The desired path.
        steps: Number of states K >= 2, including the start and the final shape.
        base_stage: Largest stage insertion (m); None for an arm without a stage.
    """
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 2:
        raise InvalidInput("steps", f"must be an integer >= 2, got {steps!r}")
    stage_final, final = final_configuration(robot, path, base_stage=base_stage)
    L0 = robot.min_lengths
    amounts = np.concatenate([[stage_final], final - L0])
    starts = np.concatenate([[0.0], np.cumsum(amounts)[:-1]])
    growth = np.linspace(0.0, amounts.sum(), int(steps))
    done = np.clip(growth[:, None] - starts[None, :], 0.0, amounts[None, :])
    return GrowthSchedule(stage=done[:, 0], lengths=L0[None, :] + done[:, 1:])


def desired_backbone(
    path: ArcPath, stage: float, lengths: NDArray[np.float64], *, points_per_module: int
) -> NDArray[np.float64]:
    """Path points matched to the backbone at equal arc length, shape (N*M + 1, 3).

    Point 0 is the module-1 base on the path (at arc length ``stage``); then M points per
    module at fractions 1/M .. 1 of its length, in the path frame.
    """
    M = int(points_per_module)
    fractions = np.arange(1, M + 1) / M
    starts = stage + np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
    s = np.concatenate([[stage], (starts[:, None] + lengths[:, None] * fractions).ravel()])
    return path.points_at(np.minimum(s, path.total_length))
