"""Job kinds ``grow`` (grow-to-shape along a path) and ``sweep`` (the seed's Fig. 7A study).

``grow`` params: the body of ``POST /api/v1/grow`` ({"path": [{"length", "curvature",
"direction"}, ...], "method"?, "bounds"?, "min_module_length"?, "steps"?, "base_stage"?}) plus
optional "robot" (robot JSON). ``sweep`` params: {"parameter"?: "min_module_length" |
"segment_length", "values"?: [m, ...], "methods"?: [...], "bounds"?: "seed" | "physical",
"steps"?: int, "robot"?}.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.grow_service import run_grow
from app.plots_grow import sweep_png
from core import Robot, robot_from_dict
from core.grow import GROW_METHODS
from core.grow_sweep import (
    DEFAULT_MIN_LENGTHS,
    DEFAULT_SEGMENT_LENGTHS,
    GrowSweep,
    sweep_min_module_length,
    sweep_segment_length,
)

Progress = Callable[[float], None]
"""Called with the fraction done, 0..1."""

_GROW_KEYS = {
    "path",
    "method",
    "bounds",
    "min_module_length",
    "steps",
    "base_stage",
    "points_per_module",
    "backbones",
    "robot",
}
_SWEEP_KEYS = {"parameter", "values", "methods", "bounds", "steps", "robot"}


def _robot(params: dict[str, Any]) -> Robot:
    return robot_from_dict(params["robot"]) if params.get("robot") is not None else Robot()


def _check_path(path: Any) -> None:
    if not isinstance(path, list) or not path:
        raise ValueError("path: expected a non-empty list of arcs")
    for i, arc in enumerate(path):
        if not isinstance(arc, dict) or not {"length", "curvature"} <= set(arc):
            raise ValueError(f"path[{i}]: expected {{'length', 'curvature', 'direction'}}")
        unknown = set(arc) - {"length", "curvature", "direction"}
        if unknown:
            raise ValueError(f"path[{i}]: unknown keys {sorted(unknown)}")
        for key, value in arc.items():
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"path[{i}].{key}: must be a number, got {value!r}")


def grow_job(params: dict[str, Any], progress: Progress) -> dict[str, Any]:
    """Run a ``grow`` job; the result is the ``POST /grow`` response.

    Raises:
        ValueError: unknown keys or invalid values (the message names the field).
    """
    if not isinstance(params, dict):
        raise ValueError("params: expected a JSON object")
    unknown = set(params) - _GROW_KEYS
    if unknown:
        raise ValueError(f"params: unknown keys {sorted(unknown)}")
    _check_path(params.get("path"))
    steps = params.get("steps", 50)
    if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= 10_000:
        raise ValueError(f"steps: must be an integer in [2, 10000], got {steps!r}")
    progress(0.0)
    result = run_grow(_robot(params), params)
    progress(1.0)
    return result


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
    """Run a Fig. 7A ``sweep`` job.

    Raises:
        ValueError: unknown keys or invalid values (the message names the field).
    """
    if not isinstance(params, dict):
        raise ValueError("params: expected a JSON object")
    unknown = set(params) - _SWEEP_KEYS
    if unknown:
        raise ValueError(f"params: unknown keys {sorted(unknown)}")
    parameter = params.get("parameter", "min_module_length")
    if parameter not in ("min_module_length", "segment_length"):
        raise ValueError(
            f"parameter: must be 'min_module_length' or 'segment_length', got {parameter!r}"
        )
    methods = tuple(params.get("methods", GROW_METHODS))
    bounds = params.get("bounds", "seed")
    if bounds not in ("seed", "physical"):
        raise ValueError(f"bounds: must be 'seed' or 'physical', got {bounds!r}")
    steps = params.get("steps", 40)
    if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= 1000:
        raise ValueError(f"steps: must be an integer in [2, 1000], got {steps!r}")
    values = params.get(
        "values",
        (
            DEFAULT_MIN_LENGTHS if parameter == "min_module_length" else DEFAULT_SEGMENT_LENGTHS
        ).tolist(),
    )
    if not isinstance(values, list) or not values or len(values) > 100:
        raise ValueError("values: expected a list of 1..100 lengths (m)")
    robot = _robot(params)
    progress(0.0)
    if parameter == "min_module_length":
        sweep = sweep_min_module_length(
            robot, min_lengths=values, methods=methods, bounds=bounds, steps=steps
        )
    else:
        sweep = sweep_segment_length(
            robot, segment_lengths=values, methods=methods, bounds=bounds, steps=steps
        )
    progress(1.0)
    return sweep_to_dict(sweep)
