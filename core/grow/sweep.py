"""The paper's Fig. 7A study: tip error and solve time of the three grow-to-shape methods as the
minimum module length shrinks and as the desired segment length grows."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.grow.arc_path import ArcPath, inverted_s
from core.grow.growth import GROW_METHODS, GrowMethod, grow_to_shape, hypothetical_robot
from core.grow.optimization import GrowBounds
from core.robot import Robot

SweepParameter = Literal["min_module_length", "segment_length"]

DEFAULT_MIN_LENGTHS = np.array([0.08, 0.07, 0.06, 0.05, 0.04, 0.03, 0.02, 0.01, 0.005])
"""Minimum module lengths of the Fig. 7A sweep (m): 80 mm down to 5 mm."""

DEFAULT_SEGMENT_LENGTHS = np.array([0.16, 0.20, 0.24, 0.28, 0.32, 0.36, 0.40])
"""Desired segment lengths of the second sweep (m)."""


@dataclass(frozen=True, eq=False)
class GrowSweep:
    """Per method, one value per swept parameter.

    Attributes:
        parameter: "min_module_length" or "segment_length".
        values: The swept values (V,) (m).
        bounds: "path_arcs" or "physical" ("paper" and "seed" are aliases of "path_arcs").
        methods: The methods run.
        tip_error: method -> mean tip error over the growth steps (V,) (m).
        tip_error_max: method -> largest tip error over the growth (V,) (m).
        path_error: method -> mean path error over the growth (V,) (m).
        solve_time: method -> mean solve time per growth step (V,) (s).
    """

    parameter: SweepParameter
    values: NDArray[np.float64]
    bounds: GrowBounds
    methods: tuple[GrowMethod, ...]
    tip_error: dict[str, NDArray[np.float64]]
    tip_error_max: dict[str, NDArray[np.float64]]
    path_error: dict[str, NDArray[np.float64]]
    solve_time: dict[str, NDArray[np.float64]]


def _check_methods(methods: tuple[GrowMethod, ...]) -> None:
    bad = [m for m in methods if m not in GROW_METHODS]
    if bad or not methods:
        raise InvalidInput(
            "methods", f"must be a non-empty subset of {list(GROW_METHODS)}, got {bad}"
        )


def _run(
    cases: list[tuple[Robot, ArcPath]],
    parameter: SweepParameter,
    values: NDArray[np.float64],
    methods: tuple[GrowMethod, ...],
    bounds: GrowBounds,
    steps: int,
) -> GrowSweep:
    stats: dict[str, dict[str, list[float]]] = {
        k: {m: [] for m in methods} for k in ("tip", "tip_max", "path", "time")
    }
    for robot, path in cases:
        for method in methods:
            result = grow_to_shape(robot, path, method=method, bounds=bounds, steps=steps)
            stats["tip"][method].append(float(result.tip_errors.mean()))
            stats["tip_max"][method].append(float(result.tip_errors.max()))
            stats["path"][method].append(float(result.path_errors.mean()))
            stats["time"][method].append(float(result.solve_times.mean()))

    def arrays(key: str) -> dict[str, NDArray[np.float64]]:
        return {m: np.array(v) for m, v in stats[key].items()}

    return GrowSweep(
        parameter=parameter,
        values=values,
        bounds=bounds,
        methods=methods,
        tip_error=arrays("tip"),
        tip_error_max=arrays("tip_max"),
        path_error=arrays("path"),
        solve_time=arrays("time"),
    )


def _values(values: ArrayLike, name: str) -> NDArray[np.float64]:
    v = np.atleast_1d(np.asarray(values, dtype=float))
    if v.ndim != 1 or v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise InvalidInput(name, "expected a non-empty list of lengths > 0 m")
    return v


def sweep_min_module_length(
    robot: Robot,
    *,
    path: ArcPath | None = None,
    min_lengths: ArrayLike = DEFAULT_MIN_LENGTHS,
    methods: tuple[GrowMethod, ...] = GROW_METHODS,
    bounds: GrowBounds = "path_arcs",
    steps: int = 40,
) -> GrowSweep:
    """Grow ``path`` (default: the inverted S) with hypothetical robots of each L0.

    Raises:
        ValueError: bad lengths or methods (e.g. an L0 not below the module maximum length).
    """
    _check_methods(methods)
    v = _values(min_lengths, "min_lengths")
    path = inverted_s() if path is None else path
    cases = [(hypothetical_robot(robot, L0), path) for L0 in v]
    return _run(cases, "min_module_length", v, methods, bounds, steps)


def sweep_segment_length(
    robot: Robot,
    *,
    segment_lengths: ArrayLike = DEFAULT_SEGMENT_LENGTHS,
    min_module_length: float = 0.08,
    methods: tuple[GrowMethod, ...] = GROW_METHODS,
    bounds: GrowBounds = "path_arcs",
    steps: int = 40,
) -> GrowSweep:
    """Grow inverted-S paths (K = 4.9087 1/m, Phi = 0, pi, pi) with longer and longer arcs.

    Modules are given a maximum length at least the arc length (a hypothetical robot, like
    the paper's simulation), and the minimum length ``min_module_length``.
    """
    _check_methods(methods)
    v = _values(segment_lengths, "segment_lengths")
    base = inverted_s()
    cases = []
    for S in v:
        modules = tuple(
            dataclasses.replace(m, max_length=max(m.max_length, float(S) * 1.001))
            for m in robot.modules
        )
        longer = hypothetical_robot(dataclasses.replace(robot, modules=modules), min_module_length)
        cases.append(
            (
                longer,
                ArcPath(
                    lengths=np.full(base.n_segments, S),
                    curvatures=base.curvatures,
                    directions=base.directions,
                ),
            )
        )
    return _run(cases, "segment_length", v, methods, bounds, steps)
