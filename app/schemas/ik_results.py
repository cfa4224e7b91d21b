"""IK targets, options and results between the contract's plain JSON-able dicts and the core's
objects (SI units), for the REST API and the batch jobs.

An ``ik_batch`` result row (:func:`dicts_of_ik_arrays`) is what ``/api/v1/ik`` answers for the
same solution (:meth:`app.schemas.ik.IKResponse.from_solution`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core import (
    BatchSolution,
    IKOptions,
    IKSolution,
    Robot,
    Target,
)
from core.errors import InvalidInput
from core.kinematics import arc_parameters_unchecked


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


def _finite_or_none_list(values: NDArray[np.float64]) -> list[float | None]:
    """:func:`finite_or_none` of every value, as one list (non-finite values are rare)."""
    out: list[float | None] = values.tolist()
    if not np.isfinite(values).all():
        for i in np.flatnonzero(~np.isfinite(values)).tolist():
            out[i] = None
    return out


def batch_arrays(robot: Robot, batch: BatchSolution) -> dict[str, NDArray[Any]]:
    """A batch solve as named arrays, one row per target (read by :func:`dicts_of_ik_arrays`).

    ``tendons`` and ``arcs`` (B, N, 3) (m; length m, theta and phi rad), ``T_base_tip``
    (B, 4, 4), ``position_error`` (m) and ``orientation_error`` (rad) (B,), ``iterations``
    (B,), ``solve_time`` (B,) (s; the batch time per target), ``status`` (B,) strings and
    ``method`` (0-d string).
    """
    count = len(batch.statuses)
    return {
        "tendons": batch.tendons,
        "arcs": arc_parameters_unchecked(robot, batch.tendons),
        "T_base_tip": batch.tip_transforms,
        "position_error": batch.position_errors,
        "orientation_error": batch.orientation_errors,
        "iterations": np.asarray(batch.iterations, dtype=np.int64),
        "solve_time": np.full(count, batch.solve_time / max(count, 1)),
        "status": np.array(batch.statuses, dtype=str),
        "method": np.array(batch.method),
    }


def solutions_arrays(solutions: Sequence[IKSolution]) -> dict[str, NDArray[Any]]:
    """Solutions of one method as the arrays of :func:`batch_arrays` (each its own time)."""
    return {
        "tendons": np.stack([s.tendons for s in solutions]),
        "arcs": np.stack([s.arcs for s in solutions]),
        "T_base_tip": np.stack([s.T_base_tip for s in solutions]),
        "position_error": np.array([s.position_error for s in solutions], dtype=float),
        "orientation_error": np.array([s.orientation_error for s in solutions], dtype=float),
        "iterations": np.array([s.iterations for s in solutions], dtype=np.int64),
        "solve_time": np.array([s.solve_time for s in solutions], dtype=float),
        "status": np.array([s.status for s in solutions], dtype=str),
        "method": np.array(solutions[0].method),
    }


def dicts_of_ik_arrays(arrays: Mapping[str, NDArray[Any]]) -> list[dict[str, Any]]:
    """The ``/ik`` response body of every row of :func:`batch_arrays`-shaped arrays."""
    T = arrays["T_base_tip"]
    method = str(arrays["method"])
    rows = zip(
        arrays["tendons"].tolist(),
        arrays["status"].tolist(),
        _finite_or_none_list(arrays["position_error"]),
        _finite_or_none_list(arrays["orientation_error"]),
        arrays["iterations"].tolist(),
        arrays["solve_time"].tolist(),
        T[:, :3, 3].tolist(),
        T[:, :3, :3].tolist(),
        arrays["arcs"].tolist(),
        strict=True,
    )
    return [
        {
            "tendons": tendons,
            "status": status,
            "position_error": pe,
            "orientation_error": oe,
            "iterations": iterations,
            "solve_time": solve_time,
            "method": method,
            "tip": {"position": position, "rotation": rotation},
            "arcs": [{"length": s, "theta": t, "phi": p} for s, t, p in arcs],
        }
        for tendons, status, pe, oe, iterations, solve_time, position, rotation, arcs in rows
    ]


def target_arrays(targets: Sequence[Mapping[str, Any]]) -> dict[str, NDArray[np.float64]] | None:
    """The :class:`~core.TargetBatch` fields of target dicts (base frame, m): ``positions``
    (B, 3), then ``axes`` (B, 3) or ``rotations`` (B, 3, 3) by their kind; None if they are
    not all of one kind. Shapes are checked; values are checked by the TargetBatch."""
    has_rotation = {t.get("rotation") is not None for t in targets}
    has_axis = {t.get("axis") is not None for t in targets}
    if len(has_rotation) > 1 or (True not in has_rotation and len(has_axis) > 1):
        return None
    arrays = {"positions": _stacked(targets, "position", (3,))}
    if True in has_rotation:
        arrays["rotations"] = _stacked(targets, "rotation", (3, 3))
    elif True in has_axis:
        arrays["axes"] = _stacked(targets, "axis", (3,))
    return arrays


def _stacked(
    targets: Sequence[Mapping[str, Any]], key: str, shape: tuple[int, ...]
) -> NDArray[np.float64]:
    try:
        stacked = np.array([t[key] for t in targets], dtype=float)
    except ValueError as exc:  # ragged
        raise InvalidInput(f"targets.{key}", f"every {key} must be {shape}: {exc}") from None
    if stacked.shape[1:] != shape:
        raise InvalidInput(
            f"targets.{key}", f"every {key} must be {shape}, got {stacked.shape[1:]}"
        )
    return stacked
