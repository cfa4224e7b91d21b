"""Job kind ``ik_batch``: many independent IK problems (each result is what ``/ik`` returns).

Chunks return the solutions as arrays (:func:`app.schemas.ik_results.batch_arrays`), so a job
of 10,000 targets moves and stores 2 MB of NPZ instead of fifty times that in JSON; the JSON
result, one ``/ik`` body per target, is made from them when asked for. A chunk leaves out what
the robot and its tendons give back exactly (arcs, the tip transforms' constant bottom row) and
stores statuses as codes: 201 bytes a target instead of 340 (:func:`stored_arrays`).
"""

from __future__ import annotations

from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field

from app.ik.checks import check_initial_tendons
from app.jobs._csv import csv_text, solve_header
from app.jobs.kind import (
    CHUNK_TARGETS,
    ArrayJobKind,
    ChunkResult,
    Payload,
    split_chunks,
)
from app.schemas.base import MAX_TARGETS, METHOD_DESCRIPTION, Method, StrictModel, Tendons
from app.schemas.ik import IKOptionsIn, IKResponse, TargetIn
from app.schemas.ik_results import (
    batch_arrays,
    dicts_of_ik_arrays,
    options_from_dict,
    solutions_arrays,
    target_arrays,
    target_from_dict,
)
from core import (
    IKMethod,
    IKStatus,
    Robot,
    TargetBatch,
    solve_ik,
    solve_ik_batch,
)
from core.kinematics import arc_parameters_unchecked


class IkBatchParams(StrictModel):
    """Params of an ``ik_batch`` job: many independent IK problems."""

    targets: list[TargetIn] = Field(
        min_length=1, max_length=MAX_TARGETS, description=f"Targets (at most {MAX_TARGETS})."
    )
    method: Method = Field(default="cost3", description=METHOD_DESCRIPTION)
    initial_tendons: Tendons | None = Field(
        default=None, description="Start tendons (N, 3) (m); default a straight arm."
    )
    options: IKOptionsIn | None = Field(default=None, description="Solver settings.")
    warm_start: Literal["initial", "previous"] = Field(
        default="initial",
        description="'initial': every target starts from initial_tendons, exactly as /ik "
        "would (solved in lockstep batches; fastest with an initial_tendons near the "
        "targets); 'previous': each target starts from the solution of the one before it in "
        f"its chunk of {CHUNK_TARGETS} (the first from initial_tendons).",
    )


class IkBatchResult(BaseModel):
    """Result of an ``ik_batch`` job."""

    results: list[IKResponse] = Field(description="What /ik returns, per target, in order.")


def _plan_ik_batch(robot: Robot, params: dict[str, Any]) -> list[Payload]:
    """Chunks of the targets: as arrays (``target_arrays``, cheap to ship and to solve in
    lockstep) when they are all of one kind and independent, else as target dicts."""
    common = {k: params.get(k) for k in ("method", "initial_tendons", "options", "warm_start")}
    targets = params["targets"]
    arrays = None if params.get("warm_start") == "previous" else target_arrays(targets)
    if arrays is None:
        return [{**common, "targets": c} for c in split_chunks(targets, CHUNK_TARGETS)]
    return [
        {**common, "target_arrays": {k: v[i : i + CHUNK_TARGETS] for k, v in arrays.items()}}
        for i in range(0, len(targets), CHUNK_TARGETS)
    ]


def _run_ik_batch(robot: Robot, payload: Payload, carry: ChunkResult | None) -> ChunkResult:
    options = options_from_dict(payload.get("options"))
    method: IKMethod = payload["method"]
    initial = payload.get("initial_tendons")
    chained = payload.get("warm_start", "initial") == "previous"
    arrays = payload.get("target_arrays")
    batch = None if arrays is None else TargetBatch(**arrays)
    if batch is None:  # chained, or mixed target kinds (the lockstep batch needs one kind)
        targets = [target_from_dict(t) for t in payload["targets"]]
        q = None if initial is None else robot.check_tendons(initial, name="initial_tendons")
        solutions = []
        for target in targets:
            solution = solve_ik(robot, target, method=method, initial=q, options=options)
            solutions.append(solution)
            if chained and solution.status != "failed":
                q = solution.tendons
        return stored_arrays(solutions_arrays(solutions))
    solution = solve_ik_batch(robot, batch, method=method, initial=initial, options=options)
    return stored_arrays(batch_arrays(robot, solution))


_STATUSES: tuple[IKStatus, ...] = get_args(IKStatus)
_STATUS_CODES = {status: code for code, status in enumerate(_STATUSES)}


def stored_arrays(arrays: dict[str, NDArray[Any]]) -> ChunkResult:
    """A chunk's solution arrays (:func:`~app.schemas.ik_results.batch_arrays`) as stored:
    without ``arcs``, ``T_base_tip`` (B, 3, 4) and ``status`` as uint8 codes (the order of
    :data:`core.IKStatus`); :func:`result_arrays` gives the rest back, bit for bit."""
    stored = {name: value for name, value in arrays.items() if name != "arcs"}
    stored["T_base_tip"] = arrays["T_base_tip"][:, :3, :]
    statuses = arrays["status"].tolist()
    stored["status"] = np.array([_STATUS_CODES[s] for s in statuses], dtype=np.uint8)
    return stored


def result_arrays(robot: Robot, stored: dict[str, NDArray[Any]]) -> dict[str, NDArray[Any]]:
    """The solution arrays of a stored chunk (:func:`stored_arrays`)."""
    T = np.zeros((len(stored["T_base_tip"]), 4, 4))
    T[:, :3, :] = stored["T_base_tip"]
    T[:, 3, 3] = 1.0
    tendons = stored["tendons"]
    shown = {"tendons": tendons, "arcs": arc_parameters_unchecked(robot, tendons)}
    # The names in batch_arrays' order, so the NPZ export lists them as it always did.
    shown |= {name: value for name, value in stored.items() if name not in shown}
    shown["T_base_tip"] = T
    shown["status"] = np.array(_STATUSES)[stored["status"]]
    return shown


def _ik_batch_json(arrays: dict[str, Any]) -> dict[str, Any]:
    return {"results": dicts_of_ik_arrays(arrays)}


def _ik_batch_csv(result: dict[str, Any]) -> str:
    rows = result["results"]
    n = len(rows[0]["tendons"]) if rows else 0
    header = solve_header("index", n)
    table = [
        [
            i,
            r["status"],
            r["position_error"],
            r["orientation_error"],
            r["iterations"],
            r["solve_time"],
            *r["tip"]["position"],
            *[v for row in r["tendons"] for v in row],
        ]
        for i, r in enumerate(rows)
    ]
    return csv_text(header, table)


IK_BATCH = ArrayJobKind(
    name="ik_batch",
    description="Many IK problems; result {'results': [<what /ik returns>, ...]}, also as "
    "arrays at /result?format=npz.",
    params_model=IkBatchParams,
    result_model=IkBatchResult,
    plan=_plan_ik_batch,
    run_chunk=_run_ik_batch,
    to_csv=_ik_batch_csv,
    check=check_initial_tendons,
    light=True,
    json_of_arrays=_ik_batch_json,
    result_arrays=result_arrays,
)
