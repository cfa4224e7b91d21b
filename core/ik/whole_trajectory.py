"""Whole-trajectory smooth IK: the smoothest tendon trajectory through every step's target.

    min_Q  sum_k sum_j w_kj (q_kj - q_(k-1)j)²   s.t.  task_k(q_k) = 0,  lb <= q_k <= ub

The weights come from iteratively reweighted least squares: the first pass is the plain sum
of squared tendon changes (w = 1); later passes set w = 1 / sqrt(change² + eps²), so the
weighted sum of squares approaches the paper's smoothness metric, the sum of |tendon change|
(Fig. 4C). (The plain sum of squares is already nearly minimized by greedy Cost 3 steps on
finely sampled paths; the reweighting is what buys a smoother L1 trajectory.)

Each pass is a Gauss-Newton SQP on the sparse KKT system (block-tridiagonal objective Hessian,
block-diagonal constraint Jacobian) with bounds by an active set, a trust region, and a
projection of every step back onto its target afterwards, so the iterate is always feasible.
It starts from the stepwise (greedy) solution and keeps a pass only when it lowers the
smoothness, so it never does worse than stepwise. Steps that stepwise found unreachable are
constrained to the best-effort pose stepwise reached there.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from core.ik._solvers import compiled_residual_batch, target_rotation
from core.ik.types import IKOptions, TrajectorySolution
from core.metrics import smoothness
from core.robot import Robot
from core.targets import TASK_DOF, Target

if TYPE_CHECKING:  # scipy.sparse costs ~0.5 s to import: loaded on the first whole solve
    import scipy.sparse as sp

_PASSES = 8
_ACTIVE_SET_PASSES = 4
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


def _weighted_hessian(w: NDArray[np.float64], *, anchored: bool) -> sp.csc_matrix:
    """H = D' W D for D the step-difference operator; w (K', n) weights per difference.

    With ``anchored`` the first difference is from the fixed initial state (w has K rows);
    otherwise w has K - 1 rows.
    """
    import scipy.sparse as sp

    n = w.shape[1]
    K = w.shape[0] if anchored else w.shape[0] + 1
    d = w if not anchored else w[1:]  # weights of differences between free steps
    diag = np.zeros((K, n))
    diag[1:] += d
    diag[:-1] += d
    if anchored:
        diag[0] += w[0]
    off = -d.reshape(-1)
    size = K * n
    rows = np.concatenate([np.arange(size), np.arange(n, size), np.arange(size - n)])
    cols = np.concatenate([np.arange(size), np.arange(size - n), np.arange(n, size)])
    vals = np.concatenate([diag.reshape(-1), off, off])
    return sp.csc_matrix((vals, (rows, cols)), shape=(size, size))


def _gradient(
    Q: NDArray[np.float64], w: NDArray[np.float64], q0: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    d = np.diff(Q, axis=0) * (w if q0 is None else w[1:])
    g = np.zeros_like(Q)
    g[1:] += d
    g[:-1] -= d
    if q0 is not None:
        g[0] += w[0] * (Q[0] - q0)
    return g.reshape(-1)


def _qp_step(
    Q: NDArray[np.float64],
    g: NDArray[np.float64],
    e: NDArray[np.float64],
    J: NDArray[np.float64],
    H: sp.csc_matrix,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The bounded equality-constrained QP step dQ (K, n)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    K, n = Q.shape
    x = Q.reshape(-1)
    A = sp.block_diag(list(J), format="csc")
    lo, hi = np.tile(lower, K) - x, np.tile(upper, K) - x
    fixed = np.zeros(K * n, dtype=bool)
    fixed_val = np.zeros(K * n)
    dx = np.zeros(K * n)
    for _ in range(_ACTIVE_SET_PASSES):
        idx = np.flatnonzero(fixed)
        F = sp.csc_matrix((np.ones(idx.size), (np.arange(idx.size), idx)), shape=(idx.size, K * n))
        Aeq = sp.csc_matrix(sp.vstack([A, F]))
        m = int(Aeq.get_shape()[0])
        kkt = sp.bmat(
            [[H, Aeq.T], [Aeq, -_KKT_REGULARIZATION * sp.identity(m, format="csc")]],
            format="csc",
        )
        rhs = np.concatenate([-g, e.reshape(-1), fixed_val[idx]])
        dx = np.asarray(spla.spsolve(kkt, rhs))[: K * n]
        violated = ((dx < lo - 1e-12) | (dx > hi + 1e-12)) & ~fixed
        if not violated.any():
            break
        fixed |= violated
        fixed_val = np.clip(dx, lo, hi)
    return np.clip(dx, lo, hi).reshape(K, n)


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
        JJt = J @ J.transpose(0, 2, 1) + 1e-12 * np.eye(J.shape[1])
        dq = (J.transpose(0, 2, 1) @ np.linalg.solve(JJt, e[..., None]))[..., 0]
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
        H = _weighted_hessian(w, anchored=anchored)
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
