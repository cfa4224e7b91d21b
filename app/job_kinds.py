"""Batch job kinds: how each kind validates its params, splits into chunks, runs a chunk (in a
worker process or on a Dask worker), combines the chunks and exports CSV/PNG.

A new kind is one :class:`JobKind` entry added to :data:`JOB_KINDS`. Chunks are planned from the
params alone (never from the executor), so a job gives the same result on the local pool, on
Dask, and after a restart that resumes it half-way.
"""

from __future__ import annotations

import csv
import functools
import io
import itertools
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import orjson
from pydantic import BaseModel, Field, RootModel, model_validator

from app.ik_service import (
    batch_to_dicts,
    finite_or_none,
    options_from_dict,
    solution_to_dict,
    target_batch,
    target_from_dict,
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
    TrajectoryRequest,
    TrajectoryResponse,
)
from core import (
    IKMethod,
    Robot,
    Target,
    forward_kinematics,
    pick_and_place_targets,
    robot_from_dict,
    robot_to_dict,
    smoothness,
    solve_ik,
    solve_ik_batch,
    solve_trajectory,
)

CHUNK_TARGETS = 1000
"""Targets per chunk of an ik_batch or ik_trajectory job (progress and cancel granularity)."""

Payload = dict[str, Any]
ChunkResult = dict[str, Any]


@dataclass(frozen=True)
class JobKind:
    """One kind of batch job.

    Attributes:
        name: The ``kind`` of ``POST /api/v1/jobs``.
        description: One line for the API docs.
        params_model: Pydantic model of ``params`` (validated at submission).
        result_model: Pydantic model of the result (documents ``/result``).
        plan: (robot, params) -> chunk payloads (JSON-able); deterministic in the params.
        run_chunk: (robot, payload, carry) -> chunk result; runs in a worker process. ``carry``
            is the previous chunk's result for sequential kinds, else None.
        combine: (robot, params, chunk results in order) -> the job result (JSON-able).
        to_csv: result -> CSV text, or None (no CSV export).
        check: (robot, params) -> None, raising ValueError("field: ...") for params that only
            the robot can judge (e.g. tendon bounds); runs at submission.
        render_png: result -> PNG bytes, for kinds with a plot (``/result?format=png``).
        sequential: Chunk i + 1 needs chunk i's result (run one at a time, in order).
        combine_json: Optional fast path for ``combine``: chunk results as JSON texts -> the
            result as JSON text (skips parsing and re-encoding large results).
    """

    name: str
    description: str
    params_model: type[BaseModel]
    result_model: type[BaseModel]
    plan: Callable[[Robot, dict[str, Any]], list[Payload]]
    run_chunk: Callable[[Robot, Payload, ChunkResult | None], ChunkResult]
    combine: Callable[[Robot, dict[str, Any], list[ChunkResult]], dict[str, Any]]
    to_csv: Callable[[dict[str, Any]], str] | None
    check: Callable[[Robot, dict[str, Any]], None] | None = None
    render_png: Callable[[dict[str, Any]], bytes] | None = None
    sequential: bool = False
    combine_json: Callable[[list[str]], str] | None = None


# --- shared helpers -------------------------------------------------------------------------


def _check_initial(robot: Robot, params: dict[str, Any]) -> None:
    if params.get("initial_tendons") is not None:
        robot.check_tendons(params["initial_tendons"], name="initial_tendons")


def _check_one_kind(targets: Sequence[Mapping[str, Any]], name: str = "targets") -> None:
    kinds = {target_from_dict(t).kind for t in targets}
    if len(kinds) > 1:
        raise ValueError(f"{name}: all targets must be of one kind, got {sorted(kinds)}")


def _chunks(items: Sequence[Any], size: int) -> list[list[Any]]:
    return [list(items[i : i + size]) for i in range(0, len(items), size)]


def _csv(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return out.getvalue()


def _solve_header(index_name: str, n_modules: int) -> list[str]:
    """CSV columns of per-target (or per-step) IK results: errors, timing, tip, tendons."""
    return [
        index_name,
        "status",
        "position_error",
        "orientation_error",
        "iterations",
        "solve_time",
        "tip_x",
        "tip_y",
        "tip_z",
        *_tendon_columns(n_modules),
    ]


def _tendon_columns(n_modules: int) -> list[str]:
    return [f"l{i + 1}_{j + 1}" for i in range(n_modules) for j in range(3)]


# --- ik_batch -------------------------------------------------------------------------------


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
    return [{**common, "targets": c} for c in _chunks(params["targets"], CHUNK_TARGETS)]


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
    header = _solve_header("index", n)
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
    return _csv(header, table)


IK_BATCH = JobKind(
    name="ik_batch",
    description="Many IK problems; result {'results': [<what /ik returns>, ...]}.",
    params_model=IkBatchParams,
    result_model=IkBatchResult,
    plan=_plan_ik_batch,
    run_chunk=_run_ik_batch,
    combine=_combine_ik_batch,
    to_csv=_ik_batch_csv,
    check=_check_initial,
    combine_json=_combine_ik_batch_json,
)


# --- ik_trajectory --------------------------------------------------------------------------


def _trajectory_chunk(
    robot: Robot,
    targets: list[Target],
    *,
    method: IKMethod,
    mode: Literal["stepwise", "whole"],
    initial: Any,
    options: dict[str, Any] | None,
) -> ChunkResult:
    solution = solve_trajectory(
        robot,
        targets,
        method=method,
        mode=mode,
        initial=initial,
        options=options_from_dict(options),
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
    chunks: Sequence[ChunkResult],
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


def solve_trajectory_dict(robot: Robot, request: Mapping[str, Any]) -> dict[str, Any]:
    """Solve a ``/ik/trajectory`` request (a validated dict) in this process."""
    targets = [target_from_dict(t) for t in request["targets"]]
    chunk = _trajectory_chunk(
        robot,
        targets,
        method=request.get("method", "cost3"),
        mode=request.get("mode", "stepwise"),
        initial=request.get("initial_tendons"),
        options=request.get("options"),
    )
    return trajectory_result(
        robot,
        [chunk],
        initial=request.get("initial_tendons"),
        method=request.get("method", "cost3"),
        mode=request.get("mode", "stepwise"),
    )


def check_trajectory(robot: Robot, params: dict[str, Any]) -> None:
    """Robot-dependent checks of a trajectory request (initial tendons, one target kind)."""
    _check_initial(robot, params)
    _check_one_kind(params["targets"])


def _plan_trajectory(robot: Robot, params: dict[str, Any]) -> list[Payload]:
    common = {k: params.get(k) for k in ("method", "mode", "options", "initial_tendons")}
    if params.get("mode", "stepwise") == "whole":  # one optimization over all steps
        return [{**common, "targets": params["targets"]}]
    return [{**common, "targets": c} for c in _chunks(params["targets"], CHUNK_TARGETS)]


def _run_trajectory(robot: Robot, payload: Payload, carry: ChunkResult | None) -> ChunkResult:
    initial = payload.get("initial_tendons") if carry is None else carry["tendons"][-1]
    return _trajectory_chunk(
        robot,
        [target_from_dict(t) for t in payload["targets"]],
        method=payload.get("method", "cost3"),
        mode=payload.get("mode", "stepwise"),
        initial=initial,
        options=payload.get("options"),
    )


def _trajectory_csv(result: dict[str, Any]) -> str:
    n = len(result["tendons"][0]) if result["tendons"] else 0
    header = _solve_header("step", n)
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
    return _csv(header, table)


IK_TRAJECTORY = JobKind(
    name="ik_trajectory",
    description="A trajectory IK; result as /ik/trajectory returns.",
    params_model=TrajectoryRequest,
    result_model=TrajectoryResponse,
    plan=_plan_trajectory,
    run_chunk=_run_trajectory,
    combine=lambda robot, params, chunks: trajectory_result(
        robot,
        chunks,
        initial=params.get("initial_tendons"),
        method=params.get("method", "cost3"),
        mode=params.get("mode", "stepwise"),
    ),
    to_csv=_trajectory_csv,
    check=check_trajectory,
    sequential=True,
)


# --- sweep ----------------------------------------------------------------------------------

MAX_SWEEP_POINTS = 256
MAX_SWEEP_WORK = 200_000
"""Most grid points x targets in one sweep."""


class SweepGrid(StrictModel):
    """Option values to sweep; every combination with every method is one grid point."""

    tolerance: list[float] | None = Field(
        default=None, min_length=1, max_length=16, description="IK tolerance values."
    )
    trust_radius: list[float] | None = Field(
        default=None, min_length=1, max_length=16, description="Trust radius values (m)."
    )
    position_weight: list[float] | None = Field(
        default=None,
        min_length=1,
        max_length=16,
        description="Cost 1 position weights w_p (orientation weight = 1 - w_p).",
    )
    dls_lambda_max: list[float] | None = Field(
        default=None, min_length=1, max_length=16, description="Chiaverini lambda_max values."
    )
    dls_fixed_lambda: list[float] | None = Field(
        default=None, min_length=1, max_length=16, description="Fixed DLS damping values."
    )
    restarts: list[int] | None = Field(
        default=None, min_length=1, max_length=16, description="Restart counts."
    )

    def points(self) -> list[dict[str, Any]]:
        """Every combination of the given option values (one empty dict if none given)."""
        axes = {k: v for k, v in self.model_dump().items() if v is not None}
        return [dict(zip(axes, combo, strict=True)) for combo in itertools.product(*axes.values())]


def _grid_options(point: Mapping[str, Any]) -> dict[str, Any]:
    options = dict(point)
    if "position_weight" in options:
        options["orientation_weight"] = 1.0 - options["position_weight"]
    return options


class SweepParams(StrictModel):
    """Params of a ``sweep`` job: a trajectory solved at every grid point (method x options)."""

    targets: list[TargetIn] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_TARGETS,
        description="Trajectory targets, all of one kind; default the seed's pick-and-place.",
    )
    preset_steps: int = Field(
        default=50,
        ge=6,
        le=MAX_TARGETS,
        description="Steps of the pick-and-place preset used when targets is null.",
    )
    methods: list[Method] = Field(
        default=["dls", "cost1", "cost2", "cost3"],
        min_length=1,
        max_length=5,
        description="IK methods to compare.",
    )
    grid: SweepGrid = Field(default_factory=SweepGrid, description="Option values to sweep.")
    mode: Literal["stepwise", "whole"] = Field(
        default="stepwise", description="Trajectory mode at each grid point."
    )
    initial_tendons: Tendons | None = Field(
        default=None, description="Tendons before the first step (N, 3) (m)."
    )

    @model_validator(mode="after")
    def _bounded(self) -> SweepParams:
        points = len(self.methods) * len(self.grid.points())
        if points > MAX_SWEEP_POINTS:
            raise ValueError(f"grid: at most {MAX_SWEEP_POINTS} grid points, got {points}")
        steps = len(self.targets) if self.targets is not None else self.preset_steps
        if points * steps > MAX_SWEEP_WORK:
            raise ValueError(
                f"grid points x targets: at most {MAX_SWEEP_WORK}, got {points} x {steps}"
            )
        for point in self.grid.points():
            options_from_dict(_grid_options(point))  # ValueError names the option
        return self


class SweepPoint(BaseModel):
    """Metrics of one grid point."""

    method: Method
    options: dict[str, float | int] = Field(description="The swept option values.")
    mean_position_error: float | None = Field(description="Mean position error (m).")
    max_position_error: float | None = Field(description="Largest position error (m).")
    mean_orientation_error: float | None = Field(description="Mean orientation error (rad).")
    max_orientation_error: float | None = Field(description="Largest orientation error (rad).")
    converged_fraction: float = Field(description="Fraction of steps that converged.")
    smoothness: float = Field(description="Sum of |tendon change| over the trajectory (m).")
    mean_iterations: float = Field(description="Mean solver iterations per step.")
    solve_time_per_step: float = Field(description="Mean wall time per step (s).")


class SweepResult(BaseModel):
    """Result of a ``sweep`` job; the plot is at ``/result?format=png``."""

    points: list[SweepPoint]
    n_targets: int = Field(description="Targets in the swept trajectory.")
    mode: Literal["stepwise", "whole"]


def _sweep_targets(robot: Robot, params: Mapping[str, Any]) -> list[dict[str, Any]]:
    if params.get("targets") is not None:
        return list(params["targets"])
    return [
        {"position": t.position.tolist(), "axis": None if t.axis is None else t.axis.tolist()}
        for t in pick_and_place_targets(robot, steps=params.get("preset_steps", 50))
    ]


def _plan_sweep(robot: Robot, params: dict[str, Any]) -> list[Payload]:
    targets = _sweep_targets(robot, params)
    grid = SweepGrid.model_validate(params.get("grid") or {})
    return [
        {
            "method": method,
            "point": point,
            "targets": targets,
            "mode": params.get("mode", "stepwise"),
            "initial_tendons": params.get("initial_tendons"),
        }
        for method in params["methods"]
        for point in grid.points()
    ]


def _run_sweep(robot: Robot, payload: Payload, carry: ChunkResult | None) -> ChunkResult:
    chunk = _trajectory_chunk(
        robot,
        [target_from_dict(t) for t in payload["targets"]],
        method=payload["method"],
        mode=payload["mode"],
        initial=payload.get("initial_tendons"),
        options=_grid_options(payload["point"]),
    )
    traj = trajectory_result(
        robot,
        [chunk],
        initial=payload.get("initial_tendons"),
        method=payload["method"],
        mode=payload["mode"],
    )
    pe = np.array([np.inf if v is None else v for v in traj["position_errors"]])
    oe = np.array([np.inf if v is None else v for v in traj["orientation_errors"]])
    return {
        "method": payload["method"],
        "options": payload["point"],
        "mean_position_error": finite_or_none(float(pe.mean())),
        "max_position_error": finite_or_none(float(pe.max())),
        "mean_orientation_error": finite_or_none(float(oe.mean())),
        "max_orientation_error": finite_or_none(float(oe.max())),
        "converged_fraction": float(np.mean([s == "converged" for s in traj["statuses"]])),
        "smoothness": float(traj["smoothness"]),
        "mean_iterations": float(np.mean(traj["iterations"])),
        "solve_time_per_step": float(np.mean(traj["solve_time_per_step"])),
    }


def _point_label(point: Mapping[str, Any]) -> str:
    opts = ", ".join(f"{k}={v:g}" for k, v in point["options"].items())
    return point["method"] + (f"\n{opts}" if opts else "")


def _sweep_png(result: dict[str, Any]) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    points = result["points"]
    labels = [_point_label(p) for p in points]
    x = np.arange(len(points))
    panels = [
        ("mean position error (mm)", [1e3 * (p["mean_position_error"] or np.nan) for p in points]),
        (
            "mean orientation error (deg)",
            [np.degrees(p["mean_orientation_error"] or np.nan) for p in points],
        ),
        ("smoothness (m)", [p["smoothness"] for p in points]),
        ("time per step (ms)", [1e3 * p["solve_time_per_step"] for p in points]),
    ]
    fig = Figure(figsize=(max(6.0, 1.1 * len(points) + 2.0), 9.0), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True)
    for ax, (title, values) in zip(axes, panels, strict=True):
        ax.bar(x, values, color="tab:blue")
        ax.set_ylabel(title)
        ax.grid(axis="y", alpha=0.3)
    axes[-1].set_xticks(x, labels, rotation=30, ha="right", fontsize=8)
    fig.suptitle(f"IK sweep over {result['n_targets']} targets ({result['mode']})")
    out = io.BytesIO()
    fig.savefig(out, format="png", dpi=90)
    return out.getvalue()


def _sweep_csv(result: dict[str, Any]) -> str:
    option_names = sorted({k for p in result["points"] for k in p["options"]})
    metrics = [k for k in SweepPoint.model_fields if k not in ("method", "options")]
    rows = [
        [p["method"], *[p["options"].get(k, "") for k in option_names], *[p[k] for k in metrics]]
        for p in result["points"]
    ]
    return _csv(["method", *option_names, *metrics], rows)


def _check_sweep(robot: Robot, params: dict[str, Any]) -> None:
    _check_initial(robot, params)
    if params.get("targets") is not None:
        _check_one_kind(params["targets"])


SWEEP = JobKind(
    name="sweep",
    description="A trajectory solved over a grid of IK methods x options; PNG plot at "
    "/result?format=png.",
    params_model=SweepParams,
    result_model=SweepResult,
    plan=_plan_sweep,
    run_chunk=_run_sweep,
    combine=lambda robot, params, chunks: {
        "points": chunks,
        "n_targets": len(_sweep_targets(robot, params)),
        "mode": params.get("mode", "stepwise"),
    },
    to_csv=_sweep_csv,
    check=_check_sweep,
    render_png=_sweep_png,
)


# --- kinds made of one function ---------------------------------------------------------------

Progress = Callable[[float], None]


class ObjectParams(RootModel[dict[str, Any]]):
    """Params as a JSON object, validated by the kind's own function."""


class ObjectResult(RootModel[dict[str, Any]]):
    """A result as a JSON object."""


def single_step_kind(
    *,
    name: str,
    description: str,
    run: Callable[[dict[str, Any], Progress], dict[str, Any]],
    params_model: type[BaseModel] = ObjectParams,
    result_model: type[BaseModel] = ObjectResult,
    check: Callable[[Robot, dict[str, Any]], None] | None = None,
    to_csv: Callable[[dict[str, Any]], str] | None = None,
    render_png: Callable[[dict[str, Any]], bytes] | None = None,
) -> JobKind:
    """A kind that runs as one chunk: ``run(params, progress) -> result`` in a worker.

    ``run`` raises ValueError("field: ...") for bad params (the job fails with that message);
    its progress calls are not reported (the job goes from 0 to 1 when the chunk is done).
    """
    return JobKind(
        name=name,
        description=description,
        params_model=params_model,
        result_model=result_model,
        plan=lambda robot, params: [{"params": params}],
        # The job runs for the server's robot unless its params name another.
        run_chunk=lambda robot, payload, carry: run(
            {"robot": robot_to_dict(robot), **payload["params"]}, lambda fraction: None
        ),
        combine=lambda robot, params, chunks: chunks[0],
        to_csv=to_csv,
        check=check,
        render_png=render_png,
    )


def _grow_kinds() -> tuple[JobKind, ...]:
    """Grow-to-shape (issue 5) and LED drawing (issue 6) kinds, each one function."""
    from app.job_kind_draw import draw_job
    from app.job_kind_grow import grow_job, sweep_job, sweep_result_png

    return (
        single_step_kind(
            name="grow",
            description="Grow-to-shape along a path of arcs (the result is POST /grow's).",
            run=grow_job,
        ),
        single_step_kind(
            name="grow_sweep",
            description="The seed's Fig. 7A sweep: tip error and solve time per grow method over "
            "the minimum module length or the desired segment length (PNG plot).",
            run=sweep_job,
            render_png=sweep_result_png,
        ),
        single_step_kind(
            name="draw",
            description="Plan an LED drawing (text, SVG or strokes) into a timed tendon + LED "
            "trajectory; the result is what POST /paths/plan returns.",
            run=draw_job,
        ),
    )


JOB_KINDS: dict[str, JobKind] = {
    kind.name: kind for kind in (IK_BATCH, IK_TRAJECTORY, SWEEP, *_grow_kinds())
}
"""Every job kind by name. Add a kind with one entry here."""


# --- worker-side entry points (module-level so they pickle by reference) ---------------------


@functools.lru_cache(maxsize=8)
def robot_from_json(robot_json: str) -> Robot:
    """The robot of a job (memoized per process so compiled kernels are reused)."""
    return robot_from_dict(json.loads(robot_json))


def encode_json(value: Any) -> str:
    """Compact JSON text (orjson: fast for large float arrays; NaN/inf become null)."""
    return orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def execute_chunk(kind: str, robot_json: str, payload: Payload, carry_json: str | None) -> str:
    """Run one chunk of a job of ``kind`` and return its result as JSON text (encoded in the
    worker, in parallel); the function executors ship to their workers."""
    carry = None if carry_json is None else json.loads(carry_json)
    result = JOB_KINDS[kind].run_chunk(robot_from_json(robot_json), payload, carry)
    return encode_json(result)


DEFAULT_WARM_UP: tuple[tuple[str, IKMethod], ...] = (("position_axis", "cost3"),)


def warm_up(robot_json: str, combos: Sequence[tuple[str, IKMethod]] = DEFAULT_WARM_UP) -> None:
    """JIT-compile the IK kernels of (target kind, method) pairs in this process (~1-2 s each),
    so the first chunk a worker runs does not pay for it."""
    robot = robot_from_json(robot_json)
    T = forward_kinematics(robot, robot.straight_tendons(extension=0.03))
    full = Target.from_transform(T)
    for kind, method in combos:
        solve_ik(robot, full.with_kind(kind), method=method)  # type: ignore[arg-type]
