"""Optimization grow-to-shape (paper eq. 3), compiled with casadi.

Per growth step we minimize

    lambda_path e_path + lambda_tip e_tip,    lambda_path = 0.8, lambda_tip = 0.2,

e_path = mean squared distance of the N*M backbone points to the path points at equal arc
length, e_tip = squared distance of the tip to the path point where it should be (m^2). The
paper does not say whether it squares; squares make each step a bounded nonlinear least-squares
problem, solved by Levenberg-Marquardt (Gauss-Newton with damping, bounds by an active set)
in one compiled kernel per (N, M, bounds), warm-started from the previous step.

Three variable sets ("bounds"):
- "path_arcs": per module (S_i, K_i, Phi_i) with S_i fixed by the growth schedule and the paper's
  bounds q_Smin = {min K, min Phi}, q_Smax = {max K, max Phi} over the path's arcs.
- "physical": the 3N tendon extensions within [0, Lmax - L0]: every module can make its arc.
- "free": per module (S_i, K_i cos Phi_i, K_i sin Phi_i) with S_i fixed by the schedule and the
  curvature unbounded (simulation studies such as the paper's Fig. 7A; arcs may need tendons
  outside the bounds). Cartesian in the bend, so no Phi-bound stationary points.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledFunction
from core.errors import InvalidInput
from core.kinematics.arc_backbone import backbone_of_bending_sx

GrowBounds = Literal["path_arcs", "physical", "free"]
"""Variables of the growth optimization: "path_arcs" bounds the arcs (S, K, Phi) by the ranges of
the desired path, as the paper does; "physical" bounds the tendons (every command executable);
"free" leaves the curvature unbounded."""

BOUNDS_ALIASES: dict[str, GrowBounds] = {"paper": "path_arcs", "seed": "path_arcs"}
"""Other names of the bounds: "paper" and "seed" are "path_arcs"."""


def check_bounds(bounds: str) -> GrowBounds:
    """``bounds`` as a :data:`GrowBounds` (aliases resolved).

    Raises:
        InvalidInput: not "path_arcs", "physical", "free" or an alias (field ``bounds``).
    """
    bounds = BOUNDS_ALIASES.get(bounds, bounds)
    if bounds == "path_arcs":
        return "path_arcs"
    if bounds == "physical":
        return "physical"
    if bounds == "free":
        return "free"
    raise InvalidInput(
        "bounds",
        f"must be 'path_arcs', 'physical' or 'free' ('paper' and 'seed' = 'path_arcs'), "
        f"got {bounds!r}",
    )


LAMBDA_PATH = 0.8
"""Paper's weight of the path error (lambda_tip = 1 - lambda_path)."""

DISTANCE_SMOOTHING = 0.0
"""Unused slot of the kernel's weight vector (kept for a smoothed-norm variant)."""

_ACTIVE_SET_PASSES = 2


def _bending_of_variables(z: ca.SX, params: ca.SX, bounds: GrowBounds, n: int) -> ca.SX:
    rows = []
    for i in range(n):
        a, b, c = z[3 * i], z[3 * i + 1], z[3 * i + 2]
        if bounds == "path_arcs":
            S, K, Phi = a, b, c
            rows += [S, K * S * ca.cos(Phi), K * S * ca.sin(Phi)]
        elif bounds == "free":
            S, Kx, Ky = a, b, c
            rows += [S, Kx * S, Ky * S]
        else:
            L0, r = params[i], params[n + i]
            rows += [
                L0 + (a + b + c) / 3.0,
                (b + c - 2.0 * a) / (3.0 * r),
                np.sqrt(3.0) * (c - b) / (3.0 * r),
            ]
    return ca.vertcat(*rows)


@functools.lru_cache(maxsize=16)
def grow_step_function(n_modules: int, points_per_module: int, bounds: GrowBounds) -> ca.Function:
    """One reweighted, damped, bounded Gauss-Newton step of paper eq. 3.

    Inputs (z, lb, ub, free, D, params, w): variables (3N), their bounds, a 0/1 mask of the
    variables that may move (3N), the desired points D (3 x (N*M + 1)), params = [L0 (N),
    r (N)] (used by "physical"), w = [lambda_path, lambda_tip, eps, mu]. Output:
    [z_next (3N); objective; tip error; path error], errors taken at the input z.
    """
    bounds = check_bounds(bounds)
    n, M = n_modules, points_per_module
    nz = 3 * n
    z, lb, ub, free_in = (ca.SX.sym(name, nz) for name in ("z", "lb", "ub", "free"))
    D = ca.SX.sym("D", 3, n * M + 1)
    params = ca.SX.sym("params", 2 * n)
    w = ca.SX.sym("w", 4)
    lam_path, lam_tip, eps, mu = w[0], w[1], w[2], w[3]
    P = backbone_of_bending_sx(_bending_of_variables(z, params, bounds, n), M)
    R = P[:, 1:] - D[:, 1:]
    n_pts = n * M
    sq = ca.sum1(R * R)  # 1 x NM squared distances
    objective = lam_path / n_pts * ca.sum2(sq) + lam_tip * sq[n_pts - 1] + 0.0 * eps
    weights = ca.SX.ones(1, n_pts) * (lam_path / n_pts)
    weights[n_pts - 1] = weights[n_pts - 1] + lam_tip
    r_vec = ca.vec(R)
    J = ca.jacobian(r_vec, z)
    W = ca.repmat(weights, 3, 1)  # weight per residual row, column-major like vec(R)
    Wv = ca.vec(W)
    JW = J * ca.repmat(Wv, 1, nz)
    H = J.T @ JW
    g = JW.T @ r_vec
    H = H + mu * ca.diag(ca.diag(H)) + 1e-12 * ca.SX.eye(nz)
    free = free_in * (ub - lb > 1e-15)
    dz_fixed = ca.SX.zeros(nz, 1)
    dz = ca.SX.zeros(nz, 1)
    for _ in range(_ACTIVE_SET_PASSES):
        Wf = ca.diag(free)
        H_free = Wf @ H @ Wf + ca.diag(1.0 - free)
        dz = dz_fixed - Wf @ ca.solve(H_free, Wf @ (g + H @ dz_fixed))
        z_new = z + dz
        out = ca.logic_or(z_new < lb, z_new > ub)
        newly = ca.logic_and(out, free)
        dz_fixed = dz_fixed + newly * (ca.fmin(ca.fmax(z_new, lb), ub) - z)
        free = free * (1 - newly)
    z_next = ca.fmin(ca.fmax(z + dz, lb), ub)
    path_error = ca.sum2(ca.sqrt(ca.sum1(R * R))) / n_pts
    tip_error = ca.sqrt(ca.sumsqr(R[:, n_pts - 1]))
    packed = ca.vertcat(z_next, objective, tip_error, path_error)
    return ca.Function("grow_step", [z, lb, ub, free_in, D, params, w], [packed], {"cse": True})


@functools.lru_cache(maxsize=16)
def compiled_grow_step(
    n_modules: int, points_per_module: int, bounds: GrowBounds
) -> CompiledFunction:
    """The compiled :func:`grow_step_function` (memoized per process, cached on disk)."""
    bounds = check_bounds(bounds)
    return CompiledFunction.cached(
        "grow_step",
        {"n_modules": n_modules, "points_per_module": points_per_module, "bounds": bounds},
        lambda: grow_step_function(n_modules, points_per_module, bounds),
    )


_SCOUT_ITERATIONS = 4


@dataclass
class _Run:
    z: NDArray[np.float64]
    out: NDArray[np.float64]
    mu: float
    done: bool = False


@dataclass(frozen=True)
class StepOptimum:
    """Result of one growth-step optimization.

    Attributes:
        variables: Optimal variables (3N): (S, K, Phi) per module ("paper") or tendons.
        objective: lambda_path e_path + lambda_tip e_tip at the optimum (m^2).
        tip_error: Tip distance to its path point (m).
        path_error: Mean backbone distance to the path (m).
        iterations: Kernel evaluations used.
    """

    variables: NDArray[np.float64]
    objective: float
    tip_error: float
    path_error: float
    iterations: int


def optimize_step(
    kernel: CompiledFunction,
    initial: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    desired: NDArray[np.float64],
    params: NDArray[np.float64],
    *,
    free: NDArray[np.float64] | None = None,
    lambda_path: float = LAMBDA_PATH,
    max_iterations: int = 30,
    tolerance: float = 1e-14,
    relative_tolerance: float = 1e-4,
    scout_iterations: int = _SCOUT_ITERATIONS,
) -> StepOptimum:
    """Minimize paper eq. 3 for one growth step.

    Args:
        kernel: From :func:`compiled_grow_step`.
        initial: Starting variables (3N,) or candidates (c, 3N); the best candidate is used.
        lower, upper: Variable bounds (3N).
        desired: Desired backbone points (N*M + 1, 3) in the robot base frame (m).
        params: [L0 (N), r (N)] (m).
        free: 0/1 per variable (3N); None frees all. Fixed variables keep their start.
        lambda_path: Path weight in [0, 1]; the tip gets 1 - lambda_path.
        max_iterations: Solver iterations at most per start.
        tolerance, relative_tolerance: Stop when the objective improves by less than
            tolerance + relative_tolerance * objective (m^2).
        scout_iterations: Iterations from every start before the best one is continued;
            0 continues the start with the lowest objective right away.
    """
    candidates = np.atleast_2d(initial)
    n = candidates.shape[1]
    mask = np.ones(n) if free is None else np.asarray(free, dtype=float)
    D = desired.T
    w = np.array([lambda_path, 1.0 - lambda_path, DISTANCE_SMOOTHING, 1e-3])
    evaluations = 0

    def evaluate(z: NDArray[np.float64], mu: float) -> NDArray[np.float64]:
        nonlocal evaluations
        evaluations += 1
        w[3] = mu
        return kernel(z, lower, upper, mask, D, params, w)

    def descend(run: _Run, budget: int) -> _Run:
        for _ in range(budget):
            if run.done:
                break
            z_try = run.out[:n]
            if np.max(np.abs(z_try - run.z)) < 1e-13:
                run.done = True
                break
            out_try = evaluate(z_try, run.mu)
            if out_try[n] <= run.out[n]:
                gain = run.out[n] - out_try[n]
                run.z, run.out = z_try, out_try
                run.mu = max(run.mu * 0.3, 1e-9)
                run.done = bool(gain < tolerance + relative_tolerance * out_try[n])
            else:
                run.mu *= 10.0
                run.done = run.mu > 1e8
                if not run.done:
                    run.out = evaluate(run.z, run.mu)
        return run

    # The paper's Phi bounds make the problem multimodal: a few iterations from every start,
    # then the best one to convergence.
    runs = []
    for start in candidates:
        z = np.clip(start, lower, upper)
        runs.append(_Run(z=z, out=evaluate(z, 1e-3), mu=1e-3))
    if len(runs) > 1 and scout_iterations > 0:
        runs = [descend(run, scout_iterations) for run in runs]
    best = descend(min(runs, key=lambda run: run.out[n]), max_iterations)
    out, z = best.out, best.z
    return StepOptimum(
        variables=z,
        objective=float(out[n]),
        tip_error=float(out[n + 1]),
        path_error=float(out[n + 2]),
        iterations=evaluations,
    )
