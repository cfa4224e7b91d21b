"""Job kind ``ik_batch``: many independent IK problems (each result is what ``/ik`` returns)."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from app.jobs._csv import csv_text, solve_header
from app.jobs.kind import (
    CHUNK_TARGETS,
    ChunkResult,
    JobKind,
    Payload,
    split_chunks,
)
from app.schemas import (
    MAX_TARGETS,
    METHOD_DESCRIPTION,
    IKOptionsIn,
    IKResponse,
    Method,
    StrictModel,
    TargetIn,
    Tendons,
)
from app.schemas.ik_results import (
    batch_to_dicts,
    check_initial_tendons,
    options_from_dict,
    solution_to_dict,
    target_batch,
    target_from_dict,
)
from core import (
    IKMethod,
    Robot,
    solve_ik,
    solve_ik_batch,
)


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
    common = {k: params.get(k) for k in ("method", "initial_tendons", "options", "warm_start")}
    return [{**common, "targets": c} for c in split_chunks(params["targets"], CHUNK_TARGETS)]


def _run_ik_batch(robot: Robot, payload: Payload, carry: ChunkResult | None) -> ChunkResult:
    options = options_from_dict(payload.get("options"))
    method: IKMethod = payload["method"]
    initial = payload.get("initial_tendons")
    chained = payload.get("warm_start", "initial") == "previous"
    batch = None if chained else target_batch(payload["targets"])
    if batch is None:  # chained, or mixed target kinds (the lockstep batch needs one kind)
        targets = [target_from_dict(t) for t in payload["targets"]]
        q = None if initial is None else robot.check_tendons(initial, name="initial_tendons")
        results = []
        for target in targets:
            solution = solve_ik(robot, target, method=method, initial=q, options=options)
            results.append(solution_to_dict(solution))
            if chained and solution.status != "failed":
                q = solution.tendons
        return {"results": results}
    solution = solve_ik_batch(robot, batch, method=method, initial=initial, options=options)
    return {"results": batch_to_dicts(robot, solution)}


def _combine_ik_batch(
    robot: Robot, params: dict[str, Any], chunks: list[ChunkResult]
) -> dict[str, Any]:
    return {"results": [r for c in chunks for r in c["results"]]}


def _combine_ik_batch_json(chunks: list[str]) -> str:
    # Each chunk is {"results":[...]} as encoded by encode_json: splice the arrays.
    head = '{"results":['
    inner = [c[len(head) : -2] for c in chunks]
    assert all(c.startswith(head) and c.endswith("]}") for c in chunks)
    return head + ",".join(part for part in inner if part) + "]}"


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


IK_BATCH = JobKind(
    name="ik_batch",
    description="Many IK problems; result {'results': [<what /ik returns>, ...]}.",
    params_model=IkBatchParams,
    result_model=IkBatchResult,
    plan=_plan_ik_batch,
    run_chunk=_run_ik_batch,
    combine=_combine_ik_batch,
    to_csv=_ik_batch_csv,
    check=check_initial_tendons,
    combine_json=_combine_ik_batch_json,
    light=True,
)
