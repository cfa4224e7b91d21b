"""The iterative IK solvers: damped least squares (paper eq. 1, A1.5) and optimization IK
(paper eq. 2 with Costs 1-3, A1.6). Both run on compiled casadi kernels: each start's whole
iteration loop is one compiled call (:mod:`core.ik._compiled_loop`), and so is a whole solve,
restarts included (:mod:`core.ik._compiled_solve`); the restarts chosen here in Python are
the reference it reproduces bit for bit."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledBatchFunction, CompiledFunction
from core.errors import InvalidInput
from core.ik._compiled_loop import (
    loop_function,
)
from core.ik._compiled_solve import (
    MAX_RESTARTS,
    cost_solve_function,
    dls_solve_function,
    skippable,
)
from core.ik._dls_step import dls_step_function
from core.ik._loop_context import POSE_TO_TRANSFORM, ZERO_ONE, LoopContext, SolveRun
from core.ik._residual import residual_function
from core.ik._solve_context import SolveContext
from core.ik._sqp_step import OptimizationCost, sqp_step_function
from core.ik.first_guess import first_guess_table
from core.ik.types import IK_METHODS, IKMethod, IKOptions, IKSolution, error_norm
from core.robot import Robot
from core.rotations import frame_with_z, frame_with_z_colmajor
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


# A step maps q -> (q_next, position_error, orientation_error, [p, vec R]) at q.
_Step = Callable[
    [NDArray[np.float64]], tuple[NDArray[np.float64], float, float, NDArray[np.float64]]
]


def _iterate(step: _Step, q0: NDArray[np.float64], options: IKOptions) -> SolveRun:
    q = q0
    best: SolveRun | None = None
    best_err = np.inf
    stall = 0
    for it in range(1, options.max_iterations + 1):
        q_next, pe, oe, pose = step(q)
        err = error_norm(pe, oe)
        if not (math.isfinite(err) and math.isfinite(float(q_next.sum()))):
            if best is None:
                return SolveRun(q, np.inf, np.inf, pose, it, "failed")
            best.iterations, best.status = it, "failed"
            return best
        if err < best_err * (1.0 - 1e-6) - 1e-9:
            best_err, stall = err, 0
            best = SolveRun(q, pe, oe, pose, it, "unreachable")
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
    step_params, loop_params = loop_inputs(method, options)
    dls = method in ("dls", "dls_fixed")
    constants = [step_params] if dls else [step_params, _dls_params(options)]
    seeds = np.concatenate(restart_seeds(robot, MAX_RESTARTS))
    return [*constants, loop_params, np.array([float(options.restarts)]), seeds]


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


_IDENTITY_COLMAJOR = np.eye(3).ravel(order="F")
_IDENTITY_COLMAJOR.setflags(write=False)

_loop_kernels: dict[tuple[int, TargetKind, IKMethod, bool], tuple[Robot, CompiledFunction]] = {}


def _loop_kernel(
    robot: Robot, kind: TargetKind, method: IKMethod, *, whole: bool = False
) -> CompiledFunction:
    """:func:`compiled_dls_loop` / :func:`compiled_sqp_loop` (``whole``: the whole-solve
    kernels :func:`compiled_dls_solve` / :func:`compiled_sqp_solve`) by robot identity
    (hashing a Robot costs microseconds; the entry holds the robot, so its id stays unique)."""
    key = (id(robot), kind, method, whole)
    hit = _loop_kernels.get(key)
    if hit is not None and hit[0] is robot:
        return hit[1]
    fixed = method == "dls_fixed"
    if method in ("dls", "dls_fixed"):
        fn = (compiled_dls_solve if whole else compiled_dls_loop)(robot, kind, fixed=fixed)
    elif whole:
        fn = compiled_sqp_solve(robot, kind, method)  # type: ignore[arg-type]
    else:
        fn = compiled_sqp_loop(robot, kind, method)  # type: ignore[arg-type]
    if len(_loop_kernels) >= 256:
        _loop_kernels.clear()
    _loop_kernels[key] = (robot, fn)
    return fn


# Loop and solve contexts by (id(robot), kind, method, id(options), whole); each entry holds
# its robot and options, so the ids stay unique while it lives. Equal options built anew per
# request find theirs in the second map (hashing IKOptions costs microseconds, paid on a
# first-level miss).
_Context = LoopContext | SolveContext
_Owned = tuple[Robot, IKOptions, _Context]
_contexts: dict[tuple[int, TargetKind, IKMethod, int, bool], _Owned] = {}
_ByValue = tuple[int, TargetKind, IKMethod, IKOptions, bool]
_contexts_by_value: dict[_ByValue, tuple[Robot, _Context]] = {}


def _context(
    robot: Robot, kind: TargetKind, method: IKMethod, options: IKOptions, whole: bool
) -> _Context:
    key = (id(robot), kind, method, id(options), whole)
    hit = _contexts.get(key)
    if hit is not None and hit[0] is robot and hit[1] is options:
        return hit[2]
    by_value = (id(robot), kind, method, options, whole)
    found = _contexts_by_value.get(by_value)
    if found is not None and found[0] is robot:
        ctx = found[1]
    else:
        ctx = (_new_solve_context if whole else _new_loop_context)(robot, kind, method, options)
        if len(_contexts_by_value) >= 256:
            _contexts_by_value.clear()
        _contexts_by_value[by_value] = (robot, ctx)
    if len(_contexts) >= 256:
        _contexts.clear()
    _contexts[key] = (robot, options, ctx)
    return ctx


def _new_loop_context(
    robot: Robot, kind: TargetKind, method: IKMethod, options: IKOptions
) -> LoopContext:
    step_params, loop_params = loop_inputs(method, options)
    return LoopContext(
        _loop_kernel(robot, kind, method),
        n_tendons=robot.n_tendons,
        with_previous=method not in ("dls", "dls_fixed"),
        step_params=step_params,
        loop_params=loop_params,
        max_iterations=options.max_iterations,
    )


def _new_solve_context(
    robot: Robot, kind: TargetKind, method: IKMethod, options: IKOptions
) -> SolveContext:
    return SolveContext(
        _loop_kernel(robot, kind, method, whole=True),
        n_tendons=robot.n_tendons,
        with_previous=method not in ("dls", "dls_fixed"),
        constants=np.concatenate(solve_constants(robot, method, options)),
    )


def _loop_context(
    robot: Robot, kind: TargetKind, method: IKMethod, options: IKOptions
) -> LoopContext:
    """The ready-to-run compiled loop of one start of (robot, kind, method, options)."""
    return _context(robot, kind, method, options, False)  # type: ignore[return-value]


def _solve_context(
    robot: Robot, kind: TargetKind, method: IKMethod, options: IKOptions
) -> SolveContext:
    """The ready-to-run compiled whole solve of (robot, kind, method, options)."""
    return _context(robot, kind, method, options, True)  # type: ignore[return-value]


def _rotation_colmajor(target: Target) -> Any:
    """:func:`target_rotation` flattened column-major (casadi's layout), bit for bit."""
    if target.rotation is not None:
        return target.rotation.ravel(order="F")
    if target.axis is None:
        return _IDENTITY_COLMAJOR
    return frame_with_z_colmajor(target.axis)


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


def _solution(
    robot: Robot,
    run: SolveRun,
    method: IKMethod,
    t0: float,
    iterations: int,
    *,
    private: bool = False,
) -> IKSolution:
    """The IKSolution of ``run``; ``private``: the run's arrays are its own (a
    :class:`LoopContext` result), so the tendons need no copy."""
    output = run.output
    if output is None:
        T = np.concatenate((run.pose, ZERO_ONE)).take(POSE_TO_TRANSFORM)
    else:
        T = output[-16:].reshape(4, 4)
    tendons = run.q.reshape(robot.n_modules, 3)
    if not private:
        tendons = tendons.copy()
    solution = object.__new__(IKSolution)
    # A frozen dataclass's __init__ sets each field through object.__setattr__ (about 2 us
    # for nine fields); filling the instance dict is the same object at a fraction of it.
    solution.__dict__.update(
        tendons=tendons,
        T_base_tip=T,
        position_error=run.position_error,
        orientation_error=run.orientation_error,
        iterations=iterations,
        solve_time=time.perf_counter() - t0,
        status=run.status,
        method=method,
        robot=robot,
    )
    return solution


def solve_checked(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
    compiled_loop: bool = True,
    compiled_restarts: bool = True,
) -> IKSolution:
    """Solve with already-validated flat (3N,) ``initial`` and ``previous`` tendon vectors.

    Tries ``initial`` (or, with ``options.first_guess == "table"``, the table's nearest
    configuration) first, then ``options.restarts`` deterministic restarts while no start
    has converged; returns the converged solution with the lowest cost, else the start with
    the smallest error (status "unreachable"). ``compiled_loop`` runs each start as one
    call of the compiled loop (:mod:`core.ik._compiled_loop`; the same iterates as the
    Python loop over the compiled step, which ``compiled_loop=False`` selects), and with
    ``compiled_restarts`` the whole solve, restarts included, as one compiled call
    (:mod:`core.ik._compiled_solve`; bit for bit the restarts chosen in Python, which
    ``compiled_restarts=False`` selects).
    """
    t0 = time.perf_counter()
    best, total, private = _solve(
        robot,
        target,
        method,
        initial,
        previous,
        options,
        compiled_loop,
        None,
        compiled_restarts=compiled_restarts,
    )
    return _solution(robot, best, method, t0, total, private=private)


def solve_run(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
    compiled_loop: bool = True,
    compiled_restarts: bool = True,
    rotation: NDArray[np.float64] | tuple[float, ...] | None = None,
) -> tuple[SolveRun, int]:
    """:func:`solve_checked` without building the :class:`IKSolution`: (the chosen start's
    result, iterations over all starts). ``rotation``: the target frame (9 numbers, array or
    tuple) column-major, exactly :func:`target_rotation`'s, when the caller has it already.
    The result's arrays are private to it."""
    best, total, _ = _solve(
        robot,
        target,
        method,
        initial,
        previous,
        options,
        compiled_loop,
        rotation,
        compiled_restarts=compiled_restarts,
    )
    return best, total


def _solve(
    robot: Robot,
    target: Target,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
    compiled_loop: bool,
    rotation: Any,
    *,
    compiled_restarts: bool = False,
) -> tuple[SolveRun, int, bool]:
    """:func:`solve_run`, plus whether the result's arrays are its own (every compiled
    start's are; a Python loop's may be ``initial`` itself)."""
    if method not in IK_METHODS:
        raise InvalidInput(
            "method", f"must be one of dls, dls_fixed, cost1, cost2, cost3; got {method!r}"
        )
    if options.first_guess == "table":
        axes = None if target.axis is None else target.axis[None]
        initial = first_guess_table(robot).nearest(target.kind, target.position[None], axes)[0]
    if compiled_loop:
        if rotation is None:
            rotation = _rotation_colmajor(target)
        if compiled_restarts:
            whole = _solve_context(robot, target.kind, method, options)
            run, total = whole.run(initial, previous, target.position, rotation)
            return run, total, True
        ctx = _loop_context(robot, target.kind, method, options)
        run = ctx.run(initial, previous, target.position, rotation)
        if run.status == "converged" or options.restarts == 0:
            return run, run.iterations, True
        position = target.position

        def loop(q0: NDArray[np.float64]) -> SolveRun:
            return ctx.run(q0, previous, position, rotation)

    else:
        if method in ("cost1", "cost2", "cost3"):
            step = _sqp_stepper(robot, target, method, previous, options)  # type: ignore[arg-type]
        else:
            step = _dls_stepper(robot, target, fixed=method == "dls_fixed", options=options)

        def python_loop(q0: NDArray[np.float64]) -> SolveRun:
            return _iterate(step, q0, options)

        loop = python_loop
        run = loop(initial)
    total = run.iterations
    best = run
    for attempt in range(1, options.restarts + 1):
        if best.status == "converged":
            break
        if attempt == 1 and method in ("cost1", "cost2", "cost3"):
            # Damped least squares is the most robust way onto the target from far away;
            # the optimization then continues from its solution.
            dls, dls_iterations, _ = _solve(
                robot, target, "dls", initial, previous, options, compiled_loop, rotation
            )
            total += dls_iterations
            q0 = dls.q
        else:
            q0 = restart_seeds(robot, options.restarts)[attempt - 1]
        run = loop(q0)
        total += run.iterations
        if _better(run, best):
            best = run
    return best, total, compiled_loop


def _better(a: SolveRun, b: SolveRun) -> bool:
    rank = {"converged": 0, "unreachable": 1, "failed": 2}
    if rank[a.status] != rank[b.status]:
        return rank[a.status] < rank[b.status]
    return error_norm(a.position_error, a.orientation_error) < error_norm(
        b.position_error, b.orientation_error
    )
