"""The whole-trajectory solve's pieces: the banded QP step and how much smoother it gets."""

from __future__ import annotations

import numpy as np
import pytest

from core.ik import solve_trajectory
from core.ik.whole_trajectory import _qp_step, _Smoothing
from core.presets import pick_and_place_targets
from core.robot import Robot
from core.targets import Target

ROBOT = Robot()


def _dense_hessian(H: _Smoothing) -> np.ndarray:
    n = H.diagonal.shape[1]
    dense = np.diag(H.diagonal.reshape(-1))
    off = np.diag(H.coupling.reshape(-1), n)
    return dense + off + off.T


@pytest.mark.parametrize("rows", [3, 5, 6])
@pytest.mark.parametrize("anchored", [False, True])
def test_qp_step_without_active_bounds_is_the_kkt_solution(rows: int, anchored: bool) -> None:
    rng = np.random.default_rng(rows)
    K, n = 12, 9
    Q = rng.uniform(0.04, 0.06, (K, n))
    J = rng.normal(size=(K, rows, n))
    e = rng.normal(size=(K, rows)) * 1e-4
    g = rng.normal(size=(K, n)) * 1e-4
    H = _Smoothing(rng.uniform(0.2, 1.0, (K if anchored else K - 1, n)), anchored=anchored)
    dq = _qp_step(Q, g, e, J, H, np.full(n, -1.0), np.full(n, 1.0))

    A = np.zeros((K * rows, K * n))
    for k in range(K):
        A[k * rows : (k + 1) * rows, k * n : (k + 1) * n] = J[k]
    kkt = np.block([[_dense_hessian(H), A.T], [A, np.zeros((K * rows, K * rows))]])
    expected = np.linalg.solve(kkt, np.concatenate([-g.reshape(-1), e.reshape(-1)]))[: K * n]
    np.testing.assert_allclose(dq.reshape(-1), expected, atol=1e-9)


def test_qp_step_holds_the_bounds_and_still_meets_the_constraints() -> None:
    rng = np.random.default_rng(4)
    K, n, rows = 10, 9, 3
    Q = rng.uniform(0.0, 0.1, (K, n))
    J = rng.normal(size=(K, rows, n))
    e = rng.normal(size=(K, rows)) * 0.02
    H = _Smoothing(np.ones((K - 1, n)), anchored=False)
    lower, upper = np.zeros(n), np.full(n, 0.1)
    dq = _qp_step(Q, np.zeros((K, n)), e, J, H, lower, upper)
    q = Q + dq
    assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)
    assert np.sum((q <= lower + 1e-12) | (q >= upper - 1e-12)) >= 5  # bounds were active
    np.testing.assert_allclose(np.einsum("kij,kj->ki", J, dq), e, atol=1e-9)


@pytest.mark.parametrize(("kind", "at_least"), [("position_axis", 0.05), ("position", 0.2)])
def test_whole_trajectory_is_markedly_smoother_on_the_pick_and_place(
    kind: str, at_least: float
) -> None:
    targets = pick_and_place_targets(ROBOT, steps=60)
    if kind == "position":
        targets = [Target(t.position) for t in targets]
    stepwise = solve_trajectory(ROBOT, targets, method="cost3")
    whole = solve_trajectory(ROBOT, targets, method="cost3", mode="whole")
    assert whole.smoothness <= (1.0 - at_least) * stepwise.smoothness
    assert whole.position_errors.max() <= stepwise.position_errors.max() + 1e-12
