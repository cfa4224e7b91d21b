"""Job kind ``grow_sweep``: the paper's Fig. 7A study: tip error and solve time per grow method
over the minimum module length or the desired segment length, with a PNG plot."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.grow.plots import sweep_png
from app.jobs.kind import Progress, single_step_kind
from app.scenes import job_robot
from app.schemas.base import validated
from app.schemas.grow import GrowSweepParams
from core.grow import (
    DEFAULT_MIN_LENGTHS,
    DEFAULT_SEGMENT_LENGTHS,
    GrowSweep,
    check_bounds,
    sweep_min_module_length,
    sweep_segment_length,
)


def sweep_to_dict(sweep: GrowSweep) -> dict[str, Any]:
    """JSON form of a sweep (m, s)."""
    return {
        "parameter": sweep.parameter,
        "values": sweep.values.tolist(),
        "bounds": sweep.bounds,
        "methods": list(sweep.methods),
        "tip_error": {m: v.tolist() for m, v in sweep.tip_error.items()},
        "tip_error_max": {m: v.tolist() for m, v in sweep.tip_error_max.items()},
        "path_error": {m: v.tolist() for m, v in sweep.path_error.items()},
        "solve_time": {m: v.tolist() for m, v in sweep.solve_time.items()},
    }


def sweep_from_dict(data: dict[str, Any]) -> GrowSweep:
    """Inverse of :func:`sweep_to_dict`."""

    def arrays(key: str) -> dict[str, np.ndarray]:
        return {m: np.asarray(v, dtype=float) for m, v in data[key].items()}

    return GrowSweep(
        parameter=data["parameter"],
        values=np.asarray(data["values"], dtype=float),
        bounds=data["bounds"],
        methods=tuple(data["methods"]),
        tip_error=arrays("tip_error"),
        tip_error_max=arrays("tip_error_max"),
        path_error=arrays("path_error"),
        solve_time=arrays("solve_time"),
    )


def sweep_result_png(result: dict[str, Any]) -> bytes:
    """PNG of a ``sweep`` job result (for ``/result?format=png``)."""
    return sweep_png([sweep_from_dict(result)])


def sweep_job(params: dict[str, Any], progress: Progress) -> dict[str, Any]:
    """Run a ``grow_sweep`` job; the result is :func:`sweep_to_dict` of the sweep.

    Raises:
        InvalidInput: params that do not fit :class:`GrowSweepParams` (the field is named).
    """
    request = validated(GrowSweepParams, params)
    robot = job_robot(request.robot)
    methods = tuple(request.methods)
    bounds = check_bounds(request.bounds)
    progress(0.0)
    if request.parameter == "min_module_length":
        values = DEFAULT_MIN_LENGTHS if request.values is None else request.values
        sweep = sweep_min_module_length(
            robot, min_lengths=values, methods=methods, bounds=bounds, steps=request.steps
        )
    else:
        values = DEFAULT_SEGMENT_LENGTHS if request.values is None else request.values
        sweep = sweep_segment_length(
            robot, segment_lengths=values, methods=methods, bounds=bounds, steps=request.steps
        )
    progress(1.0)
    return sweep_to_dict(sweep)


GROW_SWEEP = single_step_kind(
    name="grow_sweep",
    description="The paper's Fig. 7A sweep: tip error and solve time per grow method over "
    "the minimum module length or the desired segment length (PNG plot).",
    run=sweep_job,
    params_model=GrowSweepParams,
    render_png=sweep_result_png,
)
