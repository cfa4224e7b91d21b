"""Job kind ``sweep``: a trajectory solved over a grid of IK methods x options (PNG plot)."""

from __future__ import annotations

import io
import itertools
from collections.abc import Mapping
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from app.ik.checks import check_initial_tendons, check_one_target_kind
from app.ik.trajectories import trajectory_chunk, trajectory_result
from app.jobs._csv import csv_text
from app.jobs.kind import (
    ChunkResult,
    JsonJobKind,
    Payload,
)
from app.schemas.base import MAX_TARGETS, Method, StrictModel, Tendons
from app.schemas.ik import TargetIn
from app.schemas.ik_results import finite_or_none, options_from_dict, target_from_dict
from core import (
    Robot,
    pick_and_place_targets,
)
from core.errors import InvalidInput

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
        description="Trajectory targets, all of one kind; default the paper's pick-and-place.",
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
            raise InvalidInput("grid", f"at most {MAX_SWEEP_POINTS} grid points, got {points}")
        steps = len(self.targets) if self.targets is not None else self.preset_steps
        if points * steps > MAX_SWEEP_WORK:
            raise InvalidInput(
                "grid points x targets", f"at most {MAX_SWEEP_WORK}, got {points} x {steps}"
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
    chunk = trajectory_chunk(
        robot,
        [target_from_dict(t) for t in payload["targets"]],
        method=payload["method"],
        mode=payload["mode"],
        initial=payload.get("initial_tendons"),
        options=options_from_dict(_grid_options(payload["point"])),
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
    return csv_text(["method", *option_names, *metrics], rows)


def _check_sweep(robot: Robot, params: dict[str, Any]) -> None:
    check_initial_tendons(robot, params)
    if params.get("targets") is not None:
        check_one_target_kind(params["targets"])


SWEEP = JsonJobKind(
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
