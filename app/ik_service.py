"""IK calls shared by the REST API and the batch jobs, in plain JSON-able dicts (SI units).

``/api/v1/ik`` and every ``ik_batch`` result row come from :func:`solution_to_dict`, so a batch
result is exactly a list of what ``/ik`` returns.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core import BatchSolution, IKOptions, IKSolution, Robot, Target, TargetBatch
from core.arcs import arc_parameters_unchecked


def target_from_dict(data: Mapping[str, Any]) -> Target:
    """A core Target from ``{"position": [3], "axis": [3] | None, "rotation": [[3x3]] | None}``."""
    return Target(
        position=np.asarray(data["position"], dtype=float),
        axis=None if data.get("axis") is None else np.asarray(data["axis"], dtype=float),
        rotation=None
        if data.get("rotation") is None
        else np.asarray(data["rotation"], dtype=float),
    )


def options_from_dict(data: Mapping[str, Any] | None) -> IKOptions:
    """IKOptions from the set fields of an ``options`` object (missing fields keep defaults)."""
    if not data:
        return IKOptions()
    return IKOptions(**{k: v for k, v in data.items() if v is not None})


def finite_or_none(value: float) -> float | None:
    """JSON has no inf/NaN: a non-finite error (numerical failure) is reported as null."""
    return float(value) if math.isfinite(value) else None


def ik_result(
    *,
    tendons: NDArray[np.float64],
    arcs: NDArray[np.float64],
    T_base_tip: NDArray[np.float64],
    position_error: float,
    orientation_error: float,
    iterations: int,
    solve_time: float,
    status: str,
    method: str,
) -> dict[str, Any]:
    """The ``/ik`` response body: tendons (N, 3) (m), arcs (N, 3), achieved T_base_tip (4, 4)."""
    return {
        "tendons": tendons.tolist(),
        "status": status,
        "position_error": finite_or_none(position_error),
        "orientation_error": finite_or_none(orientation_error),
        "iterations": int(iterations),
        "solve_time": float(solve_time),
        "method": method,
        "tip": {"position": T_base_tip[:3, 3].tolist(), "rotation": T_base_tip[:3, :3].tolist()},
        "arcs": [{"length": float(a[0]), "theta": float(a[1]), "phi": float(a[2])} for a in arcs],
    }


def batch_to_dicts(robot: Robot, batch: BatchSolution) -> list[dict[str, Any]]:
    """``/ik`` response bodies of a batch solve; solve_time is the batch time per target."""
    count = len(batch.statuses)
    per_target = batch.solve_time / max(count, 1)
    tips = batch.tip_transforms
    arcs = arc_parameters_unchecked(robot, batch.tendons)
    rows = zip(
        batch.tendons.tolist(),
        batch.statuses,
        batch.position_errors.tolist(),
        batch.orientation_errors.tolist(),
        batch.iterations.tolist(),
        tips[:, :3, 3].tolist(),
        tips[:, :3, :3].tolist(),
        arcs.tolist(),
        strict=True,
    )
    return [
        {
            "tendons": tendons,
            "status": status,
            "position_error": finite_or_none(pe),
            "orientation_error": finite_or_none(oe),
            "iterations": iterations,
            "solve_time": per_target,
            "method": batch.method,
            "tip": {"position": position, "rotation": rotation},
            "arcs": [{"length": a[0], "theta": a[1], "phi": a[2]} for a in module_arcs],
        }
        for tendons, status, pe, oe, iterations, position, rotation, module_arcs in rows
    ]


def target_batch(targets: Sequence[Mapping[str, Any]]) -> TargetBatch | None:
    """Target dicts packed as a core TargetBatch, or None if they are not all of one kind."""
    has_rotation = {t.get("rotation") is not None for t in targets}
    has_axis = {t.get("axis") is not None for t in targets}
    if len(has_rotation) > 1 or (True not in has_rotation and len(has_axis) > 1):
        return None
    positions = np.array([t["position"] for t in targets], dtype=float)
    if True in has_rotation:
        return TargetBatch(
            positions=positions, rotations=np.array([t["rotation"] for t in targets], dtype=float)
        )
    if True in has_axis:
        return TargetBatch(
            positions=positions, axes=np.array([t["axis"] for t in targets], dtype=float)
        )
    return TargetBatch(positions=positions)


def solution_to_dict(solution: IKSolution) -> dict[str, Any]:
    """The ``/ik`` response body of a solution."""
    return ik_result(
        tendons=solution.tendons,
        arcs=solution.arcs,
        T_base_tip=solution.T_base_tip,
        position_error=solution.position_error,
        orientation_error=solution.orientation_error,
        iterations=solution.iterations,
        solve_time=solution.solve_time,
        status=solution.status,
        method=solution.method,
    )
