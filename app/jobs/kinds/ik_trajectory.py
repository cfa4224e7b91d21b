"""Job kind ``ik_trajectory``: one trajectory IK in chunks (the result is what ``/ik/trajectory``
returns)."""

from __future__ import annotations

from typing import Any

from app.ik.checks import check_trajectory
from app.ik.trajectories import method_and_mode, trajectory_chunk, trajectory_result
from app.jobs._csv import csv_text, solve_header
from app.jobs.kind import (
    CHUNK_TARGETS,
    ChunkResult,
    JsonJobKind,
    Payload,
    split_chunks,
)
from app.schemas.ik import TrajectoryRequest, TrajectoryResponse
from app.schemas.ik_results import options_from_dict, target_from_dict
from core import (
    Robot,
)


def _plan_trajectory(robot: Robot, params: dict[str, Any]) -> list[Payload]:
    common = {k: params.get(k) for k in ("method", "mode", "options", "initial_tendons")}
    if method_and_mode(params)[1] == "whole":  # one optimization over all steps
        return [{**common, "targets": params["targets"]}]
    return [{**common, "targets": c} for c in split_chunks(params["targets"], CHUNK_TARGETS)]


def _run_trajectory(robot: Robot, payload: Payload, carry: ChunkResult | None) -> ChunkResult:
    initial = payload.get("initial_tendons") if carry is None else carry["tendons"][-1]
    method, mode = method_and_mode(payload)
    return trajectory_chunk(
        robot,
        [target_from_dict(t) for t in payload["targets"]],
        method=method,
        mode=mode,
        initial=initial,
        options=options_from_dict(payload.get("options")),
    )


def _combine_trajectory(
    robot: Robot, params: dict[str, Any], chunks: list[ChunkResult]
) -> dict[str, Any]:
    method, mode = method_and_mode(params)
    initial = params.get("initial_tendons")
    return trajectory_result(robot, chunks, initial=initial, method=method, mode=mode)


def _trajectory_csv(result: dict[str, Any]) -> str:
    n = len(result["tendons"][0]) if result["tendons"] else 0
    header = solve_header("step", n)
    table = [
        [
            k,
            result["statuses"][k],
            result["position_errors"][k],
            result["orientation_errors"][k],
            result["iterations"][k],
            result["solve_time_per_step"][k],
            *result["tip_positions"][k],
            *[v for row in result["tendons"][k] for v in row],
        ]
        for k in range(len(result["tendons"]))
    ]
    return csv_text(header, table)


IK_TRAJECTORY = JsonJobKind(
    name="ik_trajectory",
    description="A trajectory IK; result as /ik/trajectory returns.",
    params_model=TrajectoryRequest,
    result_model=TrajectoryResponse,
    plan=_plan_trajectory,
    run_chunk=_run_trajectory,
    combine=_combine_trajectory,
    to_csv=_trajectory_csv,
    check=check_trajectory,
    sequential=True,
    light=True,
)
