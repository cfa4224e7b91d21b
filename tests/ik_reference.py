"""The IK solve written out in plain Python: the oracle the product's compiled solve is
checked against.

Each iteration calls the step Function (damped least squares, :mod:`core.ik._dls_step`, or
the bounded SQP of Costs 1-3, :mod:`core.ik._sqp_step`) through casadi's interpreter; the
best-point bookkeeping, stall test, backtracking and convergence test, the restarts and the
choice between starts are Python. The product runs the same algorithm as one compiled
call (:mod:`core.ik._compiled_solve`), so the two agree to rounding.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from core.ik._dls_step import dls_step_function
from core.ik._solvers import restart_seeds, target_rotation
from core.ik._sqp_step import sqp_step_function
from core.ik.first_guess import first_guess_table
from core.ik.types import IKMethod, IKOptions, IKStatus
from core.robot import Robot
from core.targets import Target, TargetKind

_RANK: dict[IKStatus, int] = {"converged": 0, "unreachable": 1, "failed": 2}


def error_norm(position_error: float, orientation_error: float) -> float:
    """The convergence measure: sqrt((e_p / 1 mm)² + (e_o / 1 deg)²)."""
    return math.hypot(position_error * 1e3, math.degrees(orientation_error))


@dataclass
class ReferenceRun:
    """The best point of one start, or of a whole solve (iterations summed over its starts).

    Attributes:
        q: Tendons (3N,) (m). position_error (m). orientation_error (rad).
        pose: [p (3), vec(R) (9) column-major] of the tip at ``q``.
        iterations: Iterations. status: "converged", "unreachable" or "failed".
    """

    q: NDArray[np.float64]
    position_error: float
    orientation_error: float
    pose: NDArray[np.float64]
    iterations: int
    status: IKStatus

    @property
    def tendons(self) -> NDArray[np.float64]:
        """``q`` as (N, 3) (m)."""
        return self.q.reshape(-1, 3)

    @property
    def T_base_tip(self) -> NDArray[np.float64]:
        """The tip pose (4, 4) at ``q``."""
        T = np.eye(4)
        T[:3, 3] = self.pose[:3]
        T[:3, :3] = self.pose[3:].reshape(3, 3, order="F")
        return T


# One iteration: q -> (q_next, position error, orientation error, pose at q).
Step = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], float, float, NDArray]]


@functools.lru_cache(maxsize=32)
def _sqp_step(robot: Robot, kind: TargetKind, cost: str) -> ca.Function:
    return sqp_step_function(robot, kind, cost)  # type: ignore[arg-type]


@functools.lru_cache(maxsize=32)
def _dls_step(robot: Robot, kind: TargetKind, fixed: bool) -> ca.Function:
    return dls_step_function(robot, kind, fixed=fixed)


def _stepper(
    robot: Robot,
    target: Target,
    method: IKMethod,
    previous: NDArray[np.float64],
    options: IKOptions,
) -> Step:
    n = robot.n_tendons
    R_des = target_rotation(target)
    if method in ("dls", "dls_fixed"):
        fn = _dls_step(robot, target.kind, method == "dls_fixed")
        params = [
            options.trust_radius,
            options.dls_epsilon,
            options.dls_lambda_max,
            options.dls_fixed_lambda,
        ]

        def call(q: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.asarray(fn(q, target.position, R_des, params)).ravel()

    else:
        fn = _sqp_step(robot, target.kind, method)
        params = [options.trust_radius, options.position_weight, options.orientation_weight]

        def call(q: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.asarray(fn(q, previous, target.position, R_des, params)).ravel()

    def step(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], float, float, NDArray]:
        out = call(q)
        return out[:n], float(out[n]), float(out[n + 1]), out[n + 2 : n + 14]

    return step


def iterate(step: Step, q0: NDArray[np.float64], options: IKOptions) -> ReferenceRun:
    """One start at ``q0``: iterate ``step`` until converged, stalled, failed or capped."""
    q = q0
    best: ReferenceRun | None = None
    best_err = math.inf
    stall = 0
    for it in range(1, options.max_iterations + 1):
        q_next, pe, oe, pose = step(q)
        err = error_norm(pe, oe)
        if not (math.isfinite(err) and math.isfinite(float(q_next.sum()))):
            if best is None:
                return ReferenceRun(q, math.inf, math.inf, pose, it, "failed")
            best.iterations, best.status = it, "failed"
            return best
        if err < best_err * (1.0 - 1e-6) - 1e-9:
            best_err, stall = err, 0
            best = ReferenceRun(q, pe, oe, pose, it, "unreachable")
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


def better(a: ReferenceRun, b: ReferenceRun) -> bool:
    """The choice between starts: a lower status rank, then the smaller error norm."""
    if _RANK[a.status] != _RANK[b.status]:
        return _RANK[a.status] < _RANK[b.status]
    return error_norm(a.position_error, a.orientation_error) < error_norm(
        b.position_error, b.orientation_error
    )


def reference_solve(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod,
    initial: NDArray[np.float64] | None = None,
    previous: NDArray[np.float64] | None = None,
    options: IKOptions | None = None,
) -> ReferenceRun:
    """What :func:`core.ik.solve_ik` computes, in Python.

    The first start at ``initial`` (or the table's nearest configuration with
    ``options.first_guess == "table"``), then, while no start has converged, up to
    ``options.restarts`` more: for Costs 1-3 the first from a whole DLS solve's tendons, the
    others from the fixed restart seeds. ``initial`` and ``previous`` (m) default as in
    :func:`core.ik.solve_ik`: each other, else a straight arm.
    """
    options = options or IKOptions()
    start = initial if initial is not None else previous
    q0 = robot.straight_tendons() if start is None else np.asarray(start, dtype=float)
    q0 = q0.reshape(-1)
    q_prev = q0 if previous is None else np.asarray(previous, dtype=float).reshape(-1)
    if options.first_guess == "table":
        axes = None if target.axis is None else target.axis[None]
        q0 = first_guess_table(robot).nearest(target.kind, target.position[None], axes)[0]
    return _solve(robot, target, method, q0, q_prev, options)


def _solve(
    robot: Robot,
    target: Target,
    method: IKMethod,
    initial: NDArray[np.float64],
    previous: NDArray[np.float64],
    options: IKOptions,
) -> ReferenceRun:
    step = _stepper(robot, target, method, previous, options)
    best = iterate(step, initial, options)
    total = best.iterations
    for attempt in range(1, options.restarts + 1):
        if best.status == "converged":
            break
        if attempt == 1 and method in ("cost1", "cost2", "cost3"):
            # Damped least squares onto the target first; the cost loop continues from it.
            dls = _solve(robot, target, "dls", initial, previous, options)
            total += dls.iterations
            q0 = dls.q
        else:
            q0 = restart_seeds(robot, options.restarts)[attempt - 1]
        run = iterate(step, q0, options)
        total += run.iterations
        if better(run, best):
            best = run
    best.iterations = total
    return best
