"""The iterative IK solvers: damped least squares (paper eq. 1, A1.5) and optimization IK
(paper eq. 2 with Costs 1-3, A1.6). Both run on compiled casadi kernels: each start's whole
iteration loop is one compiled call (:mod:`core.ik._compiled_loop`); restarts stay here."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledBatchFunction, CompiledFunction
from core.errors import InvalidInput
from core.ik._compiled_loop import (
    LOOP_CAPACITY,
    STATUS_CONVERGED,
    STATUS_FAILED,
    LoopState,
    initial_state,
    loop_function,
)
from core.ik._dls_step import dls_step_function
from core.ik._residual import residual_function
from core.ik._sqp_step import OptimizationCost, sqp_step_function
from core.ik.types import IKMethod, IKOptions, IKSolution, IKStatus, error_norm
from core.kinematics import arc_parameters_unchecked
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
def compiled_sqp_step(robot: Robot, kind: TargetKind, cost: OptimizationCost) -> CompiledFunction:
    """The compiled SQP iteration for ``robot``, ``kind`` and ``cost`` (memoized, cached)."""
    return CompiledFunction.cached(
        "ik_sqp_step",
        {"robot": robot_spec(robot), "kind": kind, "cost": cost},
        lambda: sqp_step_function(robot, kind, cost),
    )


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


@dataclass
class _Run:
    q: NDArray[np.float64]
    position_error: float
    orientation_error: float
    pose: NDArray[np.float64]  # [p (3), vec(R) (9) column-major]
    iterations: int
    status: IKStatus


# A step maps q -> (q_next, position_error, orientation_error, [p, vec R]) at q.
_Step = Callable[
    [NDArray[np.float64]], tuple[NDArray[np.float64], float, float, NDArray[np.float64]]
]


def _iterate(step: _Step, q0: NDArray[np.float64], options: IKOptions) -> _Run:
    q = q0
    best: _Run | None = None
    best_err = np.inf
    stall = 0
    for it in range(1, options.max_iterations + 1):
        q_next, pe, oe, pose = step(q)
        err = error_norm(pe, oe)
        if not (math.isfinite(err) and math.isfinite(float(q_next.sum()))):
            if best is None:
                return _Run(q, np.inf, np.inf, pose, it, "failed")
            best.iterations, best.status = it, "failed"
            return best
        if err < best_err * (1.0 - 1e-6) - 1e-9:
            best_err, stall = err, 0
            best = _Run(q, pe, oe, pose, it, "unreachable")
        else:
            stall += 1
        assert best is not None
        if err < options.tolerance:
            best.iterations, best.status = it, "converged"
            return best
        if stall >= options.stall_iterations:
            best.iterations = it
            return best
        # Backtrack towards the best point when a step made things worse.
        q = q_next if err <= best_err else 0.5 * (q + best.q)
    assert best is not None
    best.iterations, best.status = options.max_iterations, "failed"
    return best


def _sqp_stepper(
    robot: Robot,
    target: Target,
    cost: OptimizationCost,
    previous: NDArray[np.float64],
    options: IKOptions,
) -> _Step:
    kind = target.kind
    fn = compiled_sqp_step(robot, kind, cost)
    n = robot.n_tendons
    R_des = target_rotation(target)
    params = np.array([options.trust_radius, options.position_weight, options.orientation_weight])

    def step(
        q: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], float, float, NDArray[np.float64]]:
        out = fn(q, previous, target.position, R_des, params)
        return out[:n], float(out[n]), float(out[n + 1]), out[n + 2 : n + 14]

    return step


@functools.lru_cache(maxsize=64)
def compiled_dls_step(robot: Robot, kind: TargetKind, *, fixed: bool) -> CompiledFunction:
    """The compiled damped least-squares iteration (memoized, cached)."""
    return CompiledFunction.cached(
        "ik_dls_step",
        {"robot": robot_spec(robot), "kind": kind, "fixed": fixed},
        lambda: dls_step_function(robot, kind, fixed=fixed),
    )


@functools.lru_cache(maxsize=64)
def compiled_dls_loop(robot: Robot, kind: TargetKind, *, fixed: bool) -> CompiledFunction:
    """The whole damped least-squares loop of one start, compiled (memoized, cached)."""
    return CompiledFunction.cached(
        "ik_dls_loop",
        {"robot": robot_spec(robot), "kind": kind, "fixed": fixed},
        lambda: loop_function(dls_step_function(robot, kind, fixed=fixed)),
    )


@functools.lru_cache(maxsize=64)
def compiled_sqp_loop(robot: Robot, kind: TargetKind, cost: OptimizationCost) -> CompiledFunction:
    """The whole SQP loop of one start, compiled (memoized, cached)."""
    return CompiledFunction.cached(
        "ik_sqp_loop",
        {"robot": robot_spec(robot), "kind": kind, "cost": cost},
        lambda: loop_function(sqp_step_function(robot, kind, cost)),
    )


@functools.lru_cache(maxsize=64)
def compiled_loop_batch(robot: Robot, kind: TargetKind, method: IKMethod) -> CompiledBatchFunction:
    """The whole loop of one start of ``method``, mapped over many problems (memoized, cached).

    Inputs per problem: (state, [q_prev for Costs 1-3], p_des, R_des, step params, loop
    params), as :func:`_compiled_looper` passes them.
    """
    spec = {"robot": robot_spec(robot), "kind": kind, "method": method}
    if method in ("dls", "dls_fixed"):
        fixed = method == "dls_fixed"
        return CompiledBatchFunction.cached(
            "ik_dls_loop_batch",
            spec,
            lambda: loop_function(dls_step_function(robot, kind, fixed=fixed)),
        )
    return CompiledBatchFunction.cached(
        "ik_sqp_loop_batch",
        spec,
        lambda: loop_function(sqp_step_function(robot, kind, method)),  # type: ignore[arg-type]
    )


def loop_inputs(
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


# A loop runs one start q0 to its end (best point, status, iterations).
_Loop = Callable[[NDArray[np.float64]], _Run]


def _compiled_looper(
    robot: Robot,
    target: Target,
    method: IKMethod,
    previous: NDArray[np.float64],
    options: IKOptions,
) -> _Loop:
    """:func:`_iterate` of ``method``'s step as calls of its compiled loop.

    One call runs up to LOOP_CAPACITY iterations; longer solves call it again.
    """
    n = robot.n_tendons
    R_des = target_rotation(target)
    step_params, loop_params = loop_inputs(method, options)
    if method in ("dls", "dls_fixed"):
        fn = compiled_dls_loop(robot, target.kind, fixed=method == "dls_fixed")
        rest: tuple[NDArray[np.float64], ...] = (target.position, R_des, step_params)
    else:
        fn = compiled_sqp_loop(robot, target.kind, method)  # type: ignore[arg-type]
        rest = (previous, target.position, R_des, step_params)
    calls = -(-options.max_iterations // LOOP_CAPACITY)

    def run(q0: NDArray[np.float64]) -> _Run:
        state = initial_state(q0)
        for _ in range(calls):
            state = fn(state, *rest, loop_params)
            if LoopState(state, n).done:
                break
        done = LoopState(state, n)
        status: IKStatus = (
            "converged"
            if done.status == STATUS_CONVERGED
            else "failed"
            if done.status == STATUS_FAILED
            else "unreachable"
        )
        return _Run(
            done.best_q.copy(),
            done.best_position_error,
            done.best_orientation_error,
            done.best_pose.copy(),
            done.iterations,
            status,
        )

    return run


def _dls_stepper(robot: Robot, target: Target, *, fixed: bool, options: IKOptions) -> _Step:
    fn = compiled_dls_step(robot, target.kind, fixed=fixed)
    n = robot.n_tendons
    R_des = target_rotation(target)
    params = _dls_params(options)

    def step(
        q: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], float, float, NDArray[np.float64]]:
        out = fn(q, target.position, R_des, params)
        return out[:n], float(out[n]), float(out[n + 1]), out[n + 2 : n + 14]

    return step


def _solution(robot: Robot, run: _Run, method: IKMethod, t0: float, iterations: int) -> IKSolution:
    T = np.eye(4)
    T[:3, 3] = run.pose[:3]
    T[:3, :3] = run.pose[3:12].reshape(3, 3, order="F")
    tendons = run.q.reshape(robot.n_modules, 3).copy()
    return IKSolution(
        tendons=tendons,
        arcs=arc_parameters_unchecked(robot, tendons),
        T_base_tip=T,
        position_error=run.position_error,
        orientation_error=run.orientation_error,
        iterations=iterations,
        solve_time=time.perf_counter() - t0,
        status=run.status,
        method=method,
    )


def solve_checked(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
    compiled_loop: bool = True,
) -> IKSolution:
    """Solve with already-validated flat (3N,) ``initial`` and ``previous`` tendon vectors.

    Tries ``initial`` first, then ``options.restarts`` deterministic restarts while no start
    has converged; returns the converged solution with the lowest cost, else the start with
    the smallest error (status "unreachable"). ``compiled_loop`` runs each start as one
    call of the compiled loop (:mod:`core.ik._compiled_loop`; the same iterates as the
    Python loop over the compiled step, which ``compiled_loop=False`` selects).
    """
    t0 = time.perf_counter()
    if method not in ("dls", "dls_fixed", "cost1", "cost2", "cost3"):
        raise InvalidInput(
            "method", f"must be one of dls, dls_fixed, cost1, cost2, cost3; got {method!r}"
        )
    if compiled_loop:
        loop = _compiled_looper(robot, target, method, previous, options)
    else:
        if method in ("cost1", "cost2", "cost3"):
            step = _sqp_stepper(robot, target, method, previous, options)  # type: ignore[arg-type]
        else:
            step = _dls_stepper(robot, target, fixed=method == "dls_fixed", options=options)

        def python_loop(q0: NDArray[np.float64]) -> _Run:
            return _iterate(step, q0, options)

        loop = python_loop

    total = 0
    best: _Run | None = None
    for attempt in range(options.restarts + 1):
        if attempt == 0:
            q0 = initial
        elif attempt == 1 and method in ("cost1", "cost2", "cost3"):
            # Damped least squares is the most robust way onto the target from far away;
            # the optimization then continues from its solution.
            dls = solve_checked(
                robot,
                target,
                method="dls",
                initial=initial,
                previous=previous,
                options=options,
                compiled_loop=compiled_loop,
            )
            total += dls.iterations
            q0 = dls.tendons.reshape(-1)
        else:
            q0 = restart_seeds(robot, options.restarts)[attempt - 1]
        run = loop(q0)
        total += run.iterations
        if best is None or _better(run, best):
            best = run
        if best.status == "converged":
            break
    assert best is not None
    return _solution(robot, best, method, t0, total)


def _better(a: _Run, b: _Run) -> bool:
    rank = {"converged": 0, "unreachable": 1, "failed": 2}
    if rank[a.status] != rank[b.status]:
        return rank[a.status] < rank[b.status]
    return error_norm(a.position_error, a.orientation_error) < error_norm(
        b.position_error, b.orientation_error
    )
