"""IK trajectories for the REST API and the batch jobs: one chunk of targets solved, the chunks
joined into the ``/ik/trajectory`` response (plain JSON-able dicts, as the jobs store them), a
whole request solved in this process (request model in, response model out; base frame, SI
units)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, Literal

import numpy as np

from app.ik.checks import check_targets_of_one_kind
from app.schemas.ik import TrajectoryRequest, TrajectoryResponse
from app.schemas.ik_results import finite_or_none
from core import IKMethod, IKOptions, Robot, Target, smoothness, solve_trajectory
from core.ik import TrajectoryMode

_FIELDS = TrajectoryRequest.model_fields


def method_and_mode(request: Mapping[str, Any]) -> tuple[IKMethod, TrajectoryMode]:
    """A trajectory request's IK method and mode, the contract's defaults where it has none."""
    return (
        request.get("method", _FIELDS["method"].default),
        request.get("mode", _FIELDS["mode"].default),
    )


def trajectory_chunk(
    robot: Robot,
    targets: list[Target],
    *,
    method: IKMethod,
    mode: Literal["stepwise", "whole"],
    initial: Any,
    options: IKOptions,
) -> dict[str, Any]:
    """Solve one chunk of a trajectory; per-step results as JSON-able lists."""
    solution = solve_trajectory(
        robot, targets, method=method, mode=mode, initial=initial, options=options
    )
    return {
        "tendons": solution.tendons.tolist(),
        "tip_positions": solution.tip_transforms[:, :3, 3].tolist(),
        "position_errors": [finite_or_none(v) for v in solution.position_errors],
        "orientation_errors": [finite_or_none(v) for v in solution.orientation_errors],
        "statuses": list(solution.statuses),
        "iterations": [int(v) for v in solution.iterations],
        "solve_time_per_step": [float(v) for v in solution.solve_times],
        "total_time": float(solution.total_time),
    }


def trajectory_result(
    robot: Robot,
    chunks: Sequence[dict[str, Any]],
    *,
    initial: Any,
    method: str,
    mode: str,
) -> dict[str, Any]:
    """The ``/ik/trajectory`` response from per-chunk results (in order)."""
    keys = (
        "tendons",
        "tip_positions",
        "position_errors",
        "orientation_errors",
        "statuses",
        "iterations",
        "solve_time_per_step",
    )
    out: dict[str, Any] = {k: [v for c in chunks for v in c[k]] for k in keys}
    q0 = robot.straight_tendons() if initial is None else np.asarray(initial, dtype=float)
    statuses = set(out["statuses"])
    out["status"] = (
        "converged"
        if statuses == {"converged"}
        else "failed"
        if "failed" in statuses
        else "unreachable"
    )
    out["smoothness"] = smoothness(np.asarray(out["tendons"]), initial=q0)
    out["total_time"] = float(sum(c["total_time"] for c in chunks))
    out["mode"], out["method"] = mode, method
    return out


def solve_trajectory_request(robot: Robot, request: TrajectoryRequest) -> TrajectoryResponse:
    """``request`` solved for ``robot`` in this process.

    Raises:
        InvalidInput: targets of more than one kind (``field`` "targets"), initial tendons
            that do not fit ``robot`` ("initial_tendons"), or input only the solver can judge.
    """
    initial = None
    if request.initial_tendons is not None:
        initial = robot.check_tendons(request.initial_tendons, name="initial_tendons")
    targets = [t.to_core() for t in request.targets]
    check_targets_of_one_kind(targets)
    options = request.options.to_core() if request.options is not None else IKOptions()
    method, mode = request.method, request.mode
    chunk = trajectory_chunk(
        robot, targets, method=method, mode=mode, initial=initial, options=options
    )
    result = trajectory_result(robot, [chunk], initial=initial, method=method, mode=mode)
    return TrajectoryResponse.model_validate(result)
