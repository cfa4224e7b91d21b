"""The compiled IK solves of every method (damped least squares, paper eq. 1, A1.5;
optimization IK with Costs 1-3, paper eq. 2, A1.6): a whole solve, restarts included, is one
compiled casadi call (:mod:`core.ik._compiled_solve`), for one target (:func:`solve_checked`)
or mapped over many (:func:`compiled_solve_batch`). The ready-to-run single-target solves
are kept per (robot, kind, method, options)."""

from __future__ import annotations

import functools
import time
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledBatchFunction, CompiledFunction
from core.errors import InvalidInput
from core.ik._compiled_loop import loop_function
from core.ik._compiled_solve import (
    MAX_RESTARTS,
    cost_solve_function,
    dls_solve_function,
    skippable,
)
from core.ik._dls_step import dls_step_function
from core.ik._residual import residual_function
from core.ik._solve_context import SolveContext, SolveRun
from core.ik._sqp_step import OptimizationCost, sqp_step_function
from core.ik.first_guess import first_guess_table
from core.ik.types import IK_METHODS, IKMethod, IKOptions, IKSolution
from core.robot import Robot
from core.rotations import frame_with_z
from core.targets import Target, TargetKind


def robot_spec(robot: Robot) -> dict[str, Any]:
    """What of ``robot`` the IK kernels bake into their code: per module [L0, Lmax, r] (m).

    Part of the kernels' cache keys (see :mod:`core.kernel_cache`).
    """
    return {
        "modules": [
            [float(m.min_length), float(m.max_length), float(m.radius)] for m in robot.modules
        ]
    }


@functools.lru_cache(maxsize=64)
def compiled_residual_batch(robot: Robot, kind: TargetKind) -> CompiledBatchFunction:
    """The residual + Jacobian mapped over many problems per call (memoized, cached)."""
    return CompiledBatchFunction.cached(
        "ik_residual_batch",
        {"robot": robot_spec(robot), "kind": kind},
        lambda: residual_function(robot, kind),
    )


@functools.lru_cache(maxsize=64)
def compiled_sqp_step_batch(
    robot: Robot, kind: TargetKind, cost: OptimizationCost
) -> CompiledBatchFunction:
    """The SQP iteration mapped over many problems per call (memoized, cached)."""
    return CompiledBatchFunction.cached(
        "ik_sqp_step_batch",
        {"robot": robot_spec(robot), "kind": kind, "cost": cost},
        lambda: sqp_step_function(robot, kind, cost),
    )


def target_rotation(target: Target) -> NDArray[np.float64]:
    """A rotation whose z column is the target axis (the full rotation for pose targets)."""
    if target.rotation is not None:
        return target.rotation
    if target.axis is None:
        return np.eye(3)
    return frame_with_z(target.axis)


@functools.lru_cache(maxsize=64)
def restart_seeds(robot: Robot, count: int) -> tuple[NDArray[np.float64], ...]:
    """Deterministic, spread-out starting tendon vectors (flat, 3N) for restarts."""
    rng = np.random.default_rng(20_190_601)
    upper = robot.tendon_upper.reshape(-1)
    seeds = [0.5 * upper]
    while len(seeds) < count:
        seeds.append(rng.uniform(0.0, 1.0, upper.shape) * upper)
    for paper in seeds:
        paper.setflags(write=False)
    return tuple(seeds[:count])


def _dls_solve_graph(robot: Robot, kind: TargetKind, *, fixed: bool) -> ca.Function:
    return dls_solve_function(loop_function(dls_step_function(robot, kind, fixed=fixed)))


def _sqp_solve_graph(robot: Robot, kind: TargetKind, cost: OptimizationCost) -> ca.Function:
    return cost_solve_function(
        loop_function(dls_step_function(robot, kind, fixed=False)),
        loop_function(sqp_step_function(robot, kind, cost)),
    )


@functools.lru_cache(maxsize=64)
def compiled_dls_solve(robot: Robot, kind: TargetKind, *, fixed: bool) -> CompiledFunction:
    """A whole damped least-squares solve, restarts included, compiled (memoized, cached)."""
    return CompiledFunction.cached(
        "ik_dls_solve",
        {"robot": robot_spec(robot), "kind": kind, "fixed": fixed},
        lambda: _dls_solve_graph(robot, kind, fixed=fixed),
    )


@functools.lru_cache(maxsize=64)
def compiled_sqp_solve(robot: Robot, kind: TargetKind, cost: OptimizationCost) -> CompiledFunction:
    """A whole Cost 1-3 solve, restarts (and the DLS solve of the first) included, compiled
    (memoized, cached)."""
    return CompiledFunction.cached(
        "ik_sqp_solve",
        {"robot": robot_spec(robot), "kind": kind, "cost": cost},
        lambda: _sqp_solve_graph(robot, kind, cost),
    )


@functools.lru_cache(maxsize=64)
def compiled_solve_batch(robot: Robot, kind: TargetKind, method: IKMethod) -> CompiledBatchFunction:
    """The whole solve of ``method`` (:func:`compiled_dls_solve`, :func:`compiled_sqp_solve`),
    mapped over many problems (memoized, cached).

    Inputs per problem: (active, q0, [q_prev for Costs 1-3], p_des, R_des), then the constant
    inputs of :func:`solve_constants`, shared by all problems. A problem with active = 0 is
    skipped (its output is zeros): padding of a last partial chunk.
    """
    spec = {"robot": robot_spec(robot), "kind": kind, "method": method}
    dls = method in ("dls", "dls_fixed")
    per_problem = 4 if dls else 5  # active, q0, [q_prev], p_des, R_des
    shared = tuple(range(per_problem, per_problem + (4 if dls else 5)))

    def build() -> ca.Function:
        if dls:
            solve = _dls_solve_graph(robot, kind, fixed=method == "dls_fixed")
        else:
            solve = _sqp_solve_graph(robot, kind, method)  # type: ignore[arg-type]
        return skippable(solve)

    name = "ik_dls_solve_batch" if dls else "ik_sqp_solve_batch"
    return CompiledBatchFunction.cached(name, spec, build, shared=shared)


def solve_constants(
    robot: Robot, method: IKMethod, options: IKOptions
) -> list[NDArray[np.float64]]:
    """The whole-solve kernel's inputs that do not change between solves with ``options``:
    step parameters ([DLS parameters for Costs 1-3]), loop parameters, the restart count and
    the table of restart seeds (3N x MAX_RESTARTS, column k: restart k + 1, flat)."""
    step_params, loop_params = _loop_inputs(method, options)
    dls = method in ("dls", "dls_fixed")
    constants = [step_params] if dls else [step_params, _dls_params(options)]
    seeds = np.concatenate(restart_seeds(robot, MAX_RESTARTS))
    return [*constants, loop_params, np.array([float(options.restarts)]), seeds]


def _loop_inputs(
    method: IKMethod, options: IKOptions
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(step params, loop params) of the compiled loop of ``method``."""
    loop_params = np.array(
        [options.tolerance, options.stall_iterations, options.max_iterations], dtype=float
    )
    if method in ("dls", "dls_fixed"):
        return _dls_params(options), loop_params
    step_params = np.array(
        [options.trust_radius, options.position_weight, options.orientation_weight]
    )
    return step_params, loop_params


def _dls_params(options: IKOptions) -> NDArray[np.float64]:
    return np.array(
        [
            options.trust_radius,
            options.dls_epsilon,
            options.dls_lambda_max,
            options.dls_fixed_lambda,
        ]
    )


# Solve contexts by (id(robot), kind, method, id(options)); each entry holds its robot and
# options, so the ids stay unique while it lives. Equal options built anew per request find
# theirs in the second map (hashing IKOptions costs microseconds, paid on a first-level miss).
_Owned = tuple[Robot, IKOptions, SolveContext]
_contexts: dict[tuple[int, TargetKind, IKMethod, int], _Owned] = {}
_ByValue = tuple[int, TargetKind, IKMethod, IKOptions]
_contexts_by_value: dict[_ByValue, tuple[Robot, SolveContext]] = {}


def _solve_context(
    robot: Robot, kind: TargetKind, method: IKMethod, options: IKOptions
) -> SolveContext:
    """The ready-to-run compiled whole solve of (robot, kind, method, options)."""
    key = (id(robot), kind, method, id(options))
    hit = _contexts.get(key)
    if hit is not None and hit[0] is robot and hit[1] is options:
        return hit[2]
    by_value = (id(robot), kind, method, options)
    found = _contexts_by_value.get(by_value)
    if found is not None and found[0] is robot:
        ctx = found[1]
    else:
        if method in ("dls", "dls_fixed"):
            kernel = compiled_dls_solve(robot, kind, fixed=method == "dls_fixed")
        else:
            kernel = compiled_sqp_solve(robot, kind, method)  # type: ignore[arg-type]
        ctx = SolveContext(
            kernel,
            n_tendons=robot.n_tendons,
            with_previous=method not in ("dls", "dls_fixed"),
            constants=np.concatenate(solve_constants(robot, method, options)),
        )
        if len(_contexts_by_value) >= 256:
            _contexts_by_value.clear()
        _contexts_by_value[by_value] = (robot, ctx)
    if len(_contexts) >= 256:
        _contexts.clear()
    _contexts[key] = (robot, options, ctx)
    return ctx


def solve_checked(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
) -> IKSolution:
    """Solve with already-validated flat (3N,) ``initial`` and ``previous`` tendon vectors.

    Tries ``initial`` (or, with ``options.first_guess == "table"``, the table's nearest
    configuration) first, then ``options.restarts`` deterministic restarts while no start
    has converged; returns the converged solution, else the start with the smallest error
    (status "unreachable"). The whole solve is one compiled call.
    """
    t0 = time.perf_counter()
    run, total = solve_run(
        robot, target, method=method, initial=initial, previous=previous, options=options
    )
    return IKSolution(
        tendons=run.q.reshape(robot.n_modules, 3),
        T_base_tip=run.output[-16:].reshape(4, 4),
        position_error=run.position_error,
        orientation_error=run.orientation_error,
        iterations=total,
        solve_time=time.perf_counter() - t0,
        status=run.status,
        method=method,
        robot=robot,
    )


def solve_run(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
    rotation: NDArray[np.float64] | None = None,
) -> tuple[SolveRun, int]:
    """:func:`solve_checked` without building the :class:`IKSolution`: (the chosen start's
    result, iterations over all starts). ``rotation``: the target frame (9,) column-major,
    exactly :func:`target_rotation`'s, when the caller has it already. The result's arrays
    are private to it."""
    if method not in IK_METHODS:
        raise InvalidInput(
            "method", f"must be one of dls, dls_fixed, cost1, cost2, cost3; got {method!r}"
        )
    if options.first_guess == "table":
        axes = None if target.axis is None else target.axis[None]
        initial = first_guess_table(robot).nearest(target.kind, target.position[None], axes)[0]
    if rotation is None:
        rotation = target_rotation(target).ravel(order="F")
    return _solve_context(robot, target.kind, method, options).run(
        initial, previous, target.position, rotation
    )
