"""Whole-trajectory smooth IK: the smoothest tendon trajectory through every step's target.

    min_Q  sum_k sum_j w_kj (q_kj - q_(k-1)j)²   s.t.  task_k(q_k) = 0,  lb <= q_k <= ub

The weights come from iteratively reweighted least squares: the first pass is the plain sum
of squared tendon changes (w = 1); later passes set w = 1 / sqrt(change² + eps²), so the
weighted sum of squares approaches the paper's smoothness metric, the sum of |tendon change|
(Fig. 4C). (The plain sum of squares is already nearly minimized by greedy Cost 3 steps on
finely sampled paths; the reweighting is what buys a smoother L1 trajectory.)

Each pass is a Gauss-Newton SQP step: block-tridiagonal objective Hessian (plus a small
proximal term), block-diagonal constraint Jacobian, so eliminating each step's constraints
leaves one banded system. Bounds by an active set, a trust region, and a projection of every
step back onto its target afterwards (tendons at a bound held there), so the iterate is always
feasible.
It starts from the stepwise (greedy) solution and keeps a pass only when it lowers the
smoothness, so it never does worse than stepwise. Steps that stepwise found unreachable are
constrained to the best-effort pose stepwise reached there.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.ik._solvers import compiled_residual_batch, target_rotation
from core.ik.types import IKOptions, TrajectorySolution
from core.metrics import smoothness
from core.robot import Robot
from core.targets import TASK_DOF, Target

_PASSES = 16
_ACTIVE_SET_PASSES = 4
_PROXIMAL_WEIGHT = 1e-4
"""rho of the proximal term rho/2 |dq|² in each pass, relative to the median weight: the
smoothness alone leaves a shift of the whole trajectory along the steps' common free
directions nearly free, so without it a pass would slide far along them, mostly into the
bounds; at a fixed point the term vanishes."""
_KKT_REGULARIZATION = 1e-12
_TRUST_RADIUS = 0.01  # largest tendon move of one pass before projection (m)
_L1_EPSILON = 2e-5  # smoothing of |change| in the reweighting (m)
_PROJECTION_ITERATIONS = 12


class _Constraints:
    """Per-step task residuals on the rows a target kind constrains (5 for position + axis)."""

    def __init__(self, robot: Robot, targets: Sequence[Target]) -> None:
        self.kind = targets[0].kind
        self.fn = compiled_residual_batch(robot, self.kind)
        self.n = robot.n_tendons
        self.rows = TASK_DOF[self.kind]
        self.positions = np.stack([t.position for t in targets])
        R_des = np.stack([target_rotation(t) for t in targets])
        self.R_des_colmajor = R_des.transpose(0, 2, 1).reshape(len(targets), 9)
        # x and y columns of the desired frame span the plane perpendicular to its axis.
        self.bases = R_des[:, :, :2].transpose(0, 2, 1)

    def evaluate(
        self, Q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Residuals (K, rows), Jacobians (K, rows, n) and packed errors/poses (K, 14)."""
        out = self.fn(Q, self.positions, self.R_des_colmajor)
        K = Q.shape[0]
        e = out[:, :6]
        J = out[:, 20:].reshape(K, self.n, 6).transpose(0, 2, 1)
        if self.kind == "position":
            e_task, J_task = e[:, :3], J[:, :3]
        elif self.kind == "position_axis":
            e_task = np.concatenate([e[:, :3], np.einsum("kij,kj->ki", self.bases, e[:, 3:])], 1)
            J_task = np.concatenate([J[:, :3], self.bases @ J[:, 3:]], axis=1)
        else:
            e_task, J_task = e, J
        return e_task, J_task, out[:, 6:20]


def _l1_weights(Q: NDArray[np.float64], q0: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """IRLS weights making sum w·change² match sum |change| at the current changes."""
    diffs = np.diff(Q if q0 is None else np.vstack([q0, Q]), axis=0)
    return _L1_EPSILON / np.sqrt(diffs**2 + _L1_EPSILON**2)


class _Smoothing:
    """The objective Hessian H = D' W D for D the step-difference operator, as blocks.

    H is block tridiagonal with diagonal blocks: ``diagonal`` (K, n) holds the diagonal of
    each H_kk and ``coupling`` (K - 1, n) that of each H_k,k+1 = H_k+1,k. With ``anchored``
    the first difference is from the fixed initial state (``w`` has K rows, else K - 1).
    """

    def __init__(self, w: NDArray[np.float64], *, anchored: bool) -> None:
        d = w[1:] if anchored else w  # weights of differences between free steps
        K = d.shape[0] + 1
        self.diagonal = np.zeros((K, w.shape[1]))
        self.diagonal[1:] += d
        self.diagonal[:-1] += d
        if anchored:
            self.diagonal[0] += w[0]
        self.coupling = -d
        self.diagonal += _PROXIMAL_WEIGHT * float(np.median(w))

    def times(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        """H x for x given per step, (K, n)."""
        out = self.diagonal * X
        out[:-1] += self.coupling * X[1:]
        out[1:] += self.coupling * X[:-1]
        return out


def _gradient(
    Q: NDArray[np.float64], w: NDArray[np.float64], q0: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    """The objective's gradient per step, (K, n)."""
    d = np.diff(Q, axis=0) * (w if q0 is None else w[1:])
    g = np.zeros_like(Q)
    g[1:] += d
    g[:-1] -= d
    if q0 is not None:
        g[0] += w[0] * (Q[0] - q0)
    return g


@functools.lru_cache(maxsize=16)
def _band_indices(K: int, n: int) -> tuple[NDArray[np.intp], ...]:
    """Where the lower triangles of K diagonal n x n blocks (their flat indices ``keep``) and
    the K - 1 blocks below them go in LAPACK's lower band storage (row = i - j, column = j)."""
    block = np.arange(K)[:, None, None] * n
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    keep = i >= j
    rows, cols = (block + i)[:, keep], (block + j)[:, keep]
    below_rows, below_cols = block[1:] + i, block[:-1] + j
    return (
        (rows - cols).reshape(-1),
        cols.reshape(-1),
        np.flatnonzero(keep),
        (below_rows - below_cols).reshape(-1),
        below_cols.reshape(-1),
    )


def _block_tridiagonal_solve(
    diagonal: NDArray[np.float64], lower: NDArray[np.float64], rhs: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Solve the symmetric positive definite block tridiagonal system M x = rhs.

    ``diagonal`` (K, n, n) are the blocks M_kk, ``lower`` (K - 1, n, n) the blocks M_k+1,k,
    ``rhs`` (K, n). The system is banded with 2n - 1 sub-diagonals: one LAPACK band Cholesky.
    """
    from scipy.linalg import solveh_banded

    K, n = rhs.shape
    rows, cols, keep, below_rows, below_cols = _band_indices(K, n)
    band = np.zeros((2 * n, K * n))
    band[rows, cols] = diagonal.reshape(K, n * n)[:, keep].reshape(-1)
    band[below_rows, below_cols] = lower.reshape(-1)
    return solveh_banded(band, rhs.reshape(-1), lower=True, check_finite=False).reshape(K, n)


def _qp_step(
    Q: NDArray[np.float64],
    g: NDArray[np.float64],
    e: NDArray[np.float64],
    J: NDArray[np.float64],
    H: _Smoothing,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The bounded equality-constrained QP step dQ (K, n).

    min 1/2 dx' H dx + g' dx  s.t.  J_k dq_k = e_k,  lower <= q_k + dq_k <= upper, with the
    bounds by an active set. Each pass eliminates the constraints step by step: dq_k =
    d_k + P_k z_k with d_k the least-norm solution of step k's constraints (held tendons at
    their value) and P_k the projector onto the changes they leave free. The reduced system
    (P H P + I - P) z = -P (H d + g) is block tridiagonal like H: one banded solve, whatever
    the number of steps.
    """
    K, n = Q.shape
    lo, hi = lower - Q, upper - Q
    free = np.ones((K, n))
    held = np.zeros((K, n))
    eye = np.eye(n)
    dq = np.zeros((K, n))
    for _ in range(_ACTIVE_SET_PASSES):
        B = J * free[:, None, :]  # the constraints on the free tendons
        Bt = B.transpose(0, 2, 1)
        BBt = B @ Bt + _KKT_REGULARIZATION * np.eye(B.shape[1])
        r = e - (J @ held[..., None])[..., 0]
        # Least-norm d with B d = r, and the projector P onto what the constraints leave free.
        solved = Bt @ np.linalg.solve(BBt, np.concatenate((r[..., None], B), axis=2))
        d = held + solved[..., 0]
        P = eye * free[:, None, :] - solved[..., 1:]
        rhs = -(P @ (H.times(d) + g)[..., None])[..., 0]
        diagonal = P @ (H.diagonal[..., None] * P) + (eye - P)
        coupling = P[1:] @ (H.coupling[..., None] * P[:-1])
        dq = d + (P @ _block_tridiagonal_solve(diagonal, coupling, rhs)[..., None])[..., 0]
        violated = ((dq < lo - 1e-12) | (dq > hi + 1e-12)) & (free > 0)
        if not violated.any():
            break
        free[violated] = 0.0
        held = np.where(violated, np.clip(dq, lo, hi), held)
    return np.clip(dq, lo, hi)


def _min_norm_step(J: NDArray[np.float64], e: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per step k the least-norm dq with J_k dq = e_k: J' (J J')^-1 e, for J (K, rows, n)."""
    JJt = J @ J.transpose(0, 2, 1) + 1e-12 * np.eye(J.shape[1])
    return (J.transpose(0, 2, 1) @ np.linalg.solve(JJt, e[..., None]))[..., 0]


def _project(
    constraints: _Constraints,
    Q: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    position_tolerance: float,
    orientation_tolerance: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    """Minimum-norm Gauss-Newton corrections of every step onto its target."""
    info = np.empty((Q.shape[0], 14))
    for _ in range(_PROJECTION_ITERATIONS):
        e, J, info = constraints.evaluate(Q)
        if np.all(info[:, 0] <= position_tolerance) and np.all(info[:, 1] <= orientation_tolerance):
            return Q, info, True
        dq = _min_norm_step(J, e)
        # Tendons at a bound that the step pushes further out are held there and the step
        # is redone without them; clipping alone would stall the correction near a bound.
        blocked = ((lower >= Q) & (dq < 0)) | ((upper <= Q) & (dq > 0))
        if blocked.any():
            dq = _min_norm_step(J * ~blocked[:, None, :], e)
        Q = np.clip(Q + dq, lower, upper)
    return Q, info, False


def smooth_whole_trajectory(
    robot: Robot,
    targets: Sequence[Target],
    stepwise: TrajectorySolution,
    *,
    q0: NDArray[np.float64],
    anchored: bool,
    options: IKOptions,
    t0: float,
) -> TrajectorySolution:
    """Improve a stepwise solution into a smoother whole-trajectory one (module docstring)."""
    K, n = len(targets), robot.n_tendons
    reachable = np.array([s == "converged" for s in stepwise.statuses])
    goals = [
        t
        if ok
        else Target(position=T[:3, 3])
        if t.kind == "position"
        else Target.from_transform(T).with_kind(t.kind)
        for t, ok, T in zip(targets, reachable, stepwise.tip_transforms, strict=True)
    ]
    constraints = _Constraints(robot, goals)
    lower, upper = robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1)
    q_from = q0 if anchored else None
    # Hold every step to the stepwise solution's worst position and orientation error.
    position_tolerance = max(float(stepwise.position_errors[reachable].max(initial=0.0)), 1e-9)
    orientation_tolerance = max(
        float(stepwise.orientation_errors[reachable].max(initial=0.0)), 1e-9
    )

    Q = stepwise.tendons.reshape(K, n).copy()
    best_s = smoothness(Q, initial=q_from)
    best: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    w = _l1_weights(Q, q_from)
    for _ in range(_PASSES if K > 1 else 0):
        e, J, _info = constraints.evaluate(Q)
        H = _Smoothing(w, anchored=anchored)
        dQ = _qp_step(Q, _gradient(Q, w, q_from), e, J, H, lower, upper)
        big = float(np.abs(dQ).max())
        if big < 1e-10:
            break
        scale = min(1.0, _TRUST_RADIUS / big)
        accepted = False
        Q_try, info, s_try = Q, np.empty((K, 14)), best_s
        while scale * big > 1e-7:
            Q_try, info, ok = _project(
                constraints,
                Q + scale * dQ,
                lower,
                upper,
                position_tolerance,
                orientation_tolerance,
            )
            s_try = smoothness(Q_try, initial=q_from)
            if ok and s_try < best_s * (1.0 - 1e-9):
                accepted = True
                break
            scale *= 0.5
        if not accepted:
            break
        gain = best_s - s_try
        Q, best_s, best = Q_try, s_try, (Q_try, info)
        w = _l1_weights(Q, q_from)
        if gain < 1e-4 * best_s:
            break
    total = time.perf_counter() - t0
    if best is None:
        return TrajectorySolution(**{**stepwise.__dict__, "mode": "whole", "total_time": total})
    Q, info = best
    tendons = Q.reshape(K, robot.n_modules, 3)
    T = np.tile(np.eye(4), (K, 1, 1))
    T[:, :3, 3] = info[:, 2:5]
    T[:, :3, :3] = info[:, 5:14].reshape(K, 3, 3).transpose(0, 2, 1)
    # Errors against the requested targets (differs from ``info`` only where unreachable).
    pos_err = np.linalg.norm(np.stack([t.position for t in targets]) - T[:, :3, 3], axis=1)
    ori_err = np.where(reachable, info[:, 1], stepwise.orientation_errors)
    pos_err = np.where(reachable, info[:, 0], pos_err)
    return TrajectorySolution(
        tendons=tendons,
        tip_transforms=T,
        position_errors=pos_err,
        orientation_errors=ori_err,
        statuses=tuple("converged" if ok else "unreachable" for ok in reachable),
        solve_times=np.full(K, total / K),
        iterations=stepwise.iterations,
        smoothness=best_s,
        total_time=total,
        mode="whole",
        method=stepwise.method,
    )
