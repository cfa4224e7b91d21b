"""Tip position, tip axis and position-Jacobian Gram matrix of many configurations in one
compiled, mapped kernel call per chunk (the constant-curvature model of paper A1.4)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledBatchFunction
from core._symbolic import kinematic_model
from core.errors import InvalidInput
from core.kinematics.dexterity import smallest_singular_values
from core.robot import Robot

KERNEL_CHUNK = 256
"""Configurations per call of the mapped kernel."""


def _tip_function(robot: Robot) -> ca.Function:
    model = kinematic_model(robot)
    Jv = model.J[:3, :]
    G = Jv @ Jv.T
    out = ca.vertcat(model.p, model.R[:, 2], G[0, 0], G[0, 1], G[0, 2], G[1, 1], G[1, 2], G[2, 2])
    return ca.Function("workspace_tip", [model.q], [out], {"cse": True})


@functools.lru_cache(maxsize=16)
def compiled_tip_batch(robot: Robot) -> CompiledBatchFunction:
    """q (3N) -> [tip p (3), tip z axis (3), J_v J_v^T upper entries (6)], mapped (cached)."""
    spec = {
        "modules": [
            [float(m.min_length), float(m.max_length), float(m.radius)] for m in robot.modules
        ]
    }
    return CompiledBatchFunction.cached(
        "workspace_tip", spec, lambda: _tip_function(robot), chunk=KERNEL_CHUNK
    )


@dataclass(frozen=True, eq=False)
class TipBatch:
    """Tips of K configurations (base frame).

    Attributes:
        positions: (K, 3) tip positions (m).
        axes: (K, 3) unit tip z axes.
        dexterity: (K,) smallest singular value of the position Jacobian (m/m).
    """

    positions: NDArray[np.float64]
    axes: NDArray[np.float64]
    dexterity: NDArray[np.float64]


def tip_batch(robot: Robot, tendons: NDArray[np.float64]) -> TipBatch:
    """Forward kinematics and dexterity of many configurations.

    Args:
        robot: The robot.
        tendons: (K, N, 3) or (K, 3N) tendon extensions (m), assumed within bounds.
    """
    q = np.asarray(tendons, dtype=float)
    if q.ndim == 3:
        q = q.reshape(q.shape[0], q.shape[1] * q.shape[2])
    if q.ndim != 2 or q.shape[1] != robot.n_tendons or q.shape[0] == 0:
        raise InvalidInput(
            "tendons", f"expected shape (K, {robot.n_modules}, 3) with K >= 1, got {q.shape}"
        )
    out = compiled_tip_batch(robot)(q)
    return TipBatch(
        positions=out[:, 0:3],
        axes=out[:, 3:6],
        dexterity=smallest_singular_values(out[:, 6:12]),
    )
