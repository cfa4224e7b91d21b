"""The reachable workspace for a target kind: tips of sampled in-bound configurations.

For target "position" every sampled tip is reachable by construction (forward kinematics of
in-bound tendons). For target "axis" (position + tip axis, the 5-DOF "end plate" target) the
samples whose tip axis lies within a tolerance of the axis are candidates; each is verified
by the IK (Cost 3, position + axis) started from its own configuration, and only those that
converge (tip on the sampled position with the axis exactly, within the IK tolerance) are kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.ik import IKOptions, TargetBatch, solve_ik_batch
from core.kinematics.tip_batch import tip_batch
from core.robot import Robot
from core.workspace.sampling import sample_tendons

WorkspaceTarget = Literal["position", "axis"]

DEFAULT_AXIS = (0.0, 0.0, 1.0)
"""The paper's pick-and-place condition, end plate parallel to the ground: the tip axis along
the base z axis (as :func:`core.presets.pick_and_place_targets` asks)."""

DEFAULT_AXIS_TOLERANCE = 10.0
"""Largest angle (deg) between a sample's tip axis and the asked axis for it to be verified."""

VERIFY_OPTIONS = IKOptions(max_iterations=40, restarts=0)
"""IK of the axis check: lockstep iterations only, no restarts (unconverged ones are dropped)."""

_VERIFY_BATCH = 20_000


@dataclass(frozen=True, eq=False)
class WorkspaceSamples:
    """Reachable tip positions for one target kind (base frame).

    Attributes:
        target: "position" or "axis".
        axis: The asked unit tip axis (3,) for "axis", else None.
        positions: (K, 3) reachable tip positions (m).
        tendons: (K, N, 3) in-bound tendon extensions reaching them (m).
        dexterity: (K,) smallest singular value of the position Jacobian there (m/m).
        samples: How many configurations were drawn.
        candidates: For "axis", how many had their axis within the tolerance (verified by
            IK); for "position", equal to ``samples``.
    """

    target: WorkspaceTarget
    axis: NDArray[np.float64] | None
    positions: NDArray[np.float64]
    tendons: NDArray[np.float64]
    dexterity: NDArray[np.float64]
    samples: int
    candidates: int


def unit_axis(axis: ArrayLike, *, field: str = "axis") -> NDArray[np.float64]:
    """``axis`` as a unit vector (3,); raises :class:`InvalidInput` naming ``field``."""
    a = np.asarray(axis, dtype=float)
    if a.shape != (3,):
        raise InvalidInput(field, f"expected 3 numbers, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInput(field, "values must be finite (got NaN or inf)")
    scale = float(np.abs(a).max())
    if scale < 1e-12:
        raise InvalidInput(field, "must be a non-zero vector")
    a = a / scale
    return a / float(np.linalg.norm(a))


def sample_workspace(
    robot: Robot,
    *,
    target: WorkspaceTarget = "position",
    samples: int,
    axis: ArrayLike | None = None,
    axis_tolerance: float = DEFAULT_AXIS_TOLERANCE,
    seed: int | tuple[int, ...] = 0,
) -> WorkspaceSamples:
    """Sample the reachable workspace of ``robot`` for a target kind.

    Args:
        robot: The robot.
        target: "position" (any tip axis) or "axis" (tip axis along ``axis``).
        samples: Configurations to draw, uniform within the tendon bounds.
        axis: Tip axis for "axis" (any non-zero length); default :data:`DEFAULT_AXIS`.
        axis_tolerance: For "axis": samples whose tip axis is within this angle (deg, in
            (0, 90]) are verified by IK; larger finds more points and costs more IK solves.
        seed: RNG seed.

    Returns:
        The reachable points; for "axis" only IK-verified ones.
    """
    if target not in ("position", "axis"):
        raise InvalidInput("target", f"must be 'position' or 'axis', got {target!r}")
    if target == "position" and axis is not None:
        raise InvalidInput("axis", "applies to target 'axis' only")
    tolerance = float(axis_tolerance)
    if not (math.isfinite(tolerance) and 0.0 < tolerance <= 90.0):
        raise InvalidInput("axis_tolerance", f"must be in (0, 90] deg, got {axis_tolerance!r}")
    tendons = sample_tendons(robot, count=samples, seed=seed)
    tips = tip_batch(robot, tendons)
    if target == "position":
        return WorkspaceSamples(
            target="position",
            axis=None,
            positions=tips.positions,
            tendons=tendons,
            dexterity=tips.dexterity,
            samples=int(samples),
            candidates=int(samples),
        )
    a = unit_axis(DEFAULT_AXIS if axis is None else axis)
    near = tips.axes @ a >= math.cos(math.radians(tolerance))
    candidates = np.flatnonzero(near)
    kept_positions, kept_tendons = [], []
    for start in range(0, candidates.size, _VERIFY_BATCH):
        rows = candidates[start : start + _VERIFY_BATCH]
        P = tips.positions[rows]
        batch = TargetBatch(positions=P, axes=np.tile(a, (rows.size, 1)))
        solution = solve_ik_batch(
            robot,
            batch,
            method="cost3",
            initial=tendons[rows],
            options=VERIFY_OPTIONS,
            finish_unconverged=False,
        )
        ok = np.array([s == "converged" for s in solution.statuses], dtype=bool)
        kept_positions.append(P[ok])
        kept_tendons.append(solution.tendons[ok])
    n = robot.n_modules
    positions = np.concatenate(kept_positions) if kept_positions else np.zeros((0, 3))
    solved = np.concatenate(kept_tendons) if kept_tendons else np.zeros((0, n, 3))
    dexterity = tip_batch(robot, solved).dexterity if len(solved) else np.zeros(0)
    return WorkspaceSamples(
        target="axis",
        axis=a,
        positions=positions,
        tendons=solved,
        dexterity=dexterity,
        samples=int(samples),
        candidates=int(candidates.size),
    )
