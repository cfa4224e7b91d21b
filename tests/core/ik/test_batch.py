"""Batch IK gives what single solves give, for many targets at once."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from ik_reference import reference_solve

from core.ik import (
    BatchSolution,
    IKMethod,
    IKOptions,
    IKSolution,
    TargetBatch,
    solve_ik,
    solve_ik_batch,
)
from core.kinematics import forward_kinematics
from core.robot import Robot
from core.targets import Target

ROBOT = Robot()


def _batch(count: int, seed: int) -> tuple[np.ndarray, TargetBatch]:
    rng = np.random.default_rng(seed)
    Q = rng.uniform(0, 0.1, (count, 3, 3))
    T = np.stack([forward_kinematics(ROBOT, q) for q in Q])
    return Q, TargetBatch(positions=T[:, :3, 3], axes=T[:, :3, 2])


def test_batch_reaches_every_reachable_target() -> None:
    _, targets = _batch(150, seed=3)
    sol = solve_ik_batch(ROBOT, targets)
    assert sol.tendons.shape == (150, 3, 3)
    assert sol.statuses.count("converged") >= 149
    for i in range(0, 150, 10):
        T = forward_kinematics(ROBOT, sol.tendons[i])
        np.testing.assert_allclose(T, sol.tip_transforms[i], atol=1e-9)
        if sol.statuses[i] == "converged":
            np.testing.assert_allclose(T[:3, 3], targets.positions[i], atol=1e-4)


def test_batch_with_warm_starts_matches_single_solves() -> None:
    Q, targets = _batch(40, seed=4)
    initial = np.clip(Q + 0.003, 0.0, 0.1)
    batch = solve_ik_batch(ROBOT, targets, initial=initial)
    for i in range(0, 40, 8):
        single = solve_ik(ROBOT, targets.target(i), initial=initial[i])
        assert single.status == batch.statuses[i] == "converged"
        np.testing.assert_allclose(batch.tendons[i], single.tendons, atol=1e-5)


def test_batch_keeps_unreachable_targets_apart() -> None:
    targets = [
        Target(position=[0, 0, 0.3]),
        Target(position=[0, 0, 0.9]),
        Target(position=[0.1, 0, 0.3]),
    ]
    sol = solve_ik_batch(ROBOT, targets)
    assert sol.statuses == ("converged", "unreachable", "converged")


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda: TargetBatch(positions=np.zeros((0, 3))), "positions"),
        (lambda: TargetBatch(positions=np.full((2, 3), np.nan)), "finite"),
        (lambda: TargetBatch(positions=np.zeros((2, 3)), axes=np.zeros((2, 3))), "non-zero"),
        (lambda: TargetBatch(positions=np.zeros((2, 3)), rotations=np.ones((2, 3, 3))), "rotation"),
        (
            lambda: solve_ik_batch(ROBOT, [Target(position=[0, 0, 0.3])], initial=np.zeros((5, 9))),
            "initial",
        ),
        (lambda: solve_ik_batch(ROBOT, [Target(position=[0, 0, 0.3])], method="x"), "method"),  # pyright: ignore[reportArgumentType]
    ],
)
def test_bad_input(build, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        build()


def test_without_finishing_unconverged_targets_are_reported_unreachable() -> None:
    _, reachable = _batch(20, seed=8)
    far = np.vstack([reachable.positions, [[0.0, 0.0, 2.0]]])  # beyond the arm's length
    assert reachable.axes is not None
    targets = TargetBatch(positions=far, axes=np.vstack([reachable.axes, [[0.0, 0.0, 1.0]]]))
    options = IKOptions(max_iterations=40, restarts=0)
    quick = solve_ik_batch(ROBOT, targets, options=options, finish_unconverged=False)
    assert quick.statuses[-1] == "unreachable" and quick.position_errors[-1] > 1.0
    assert quick.iterations[-1] <= 40  # no single-target finish after the lockstep phase
    full = solve_ik_batch(ROBOT, targets, options=options)
    for i in range(20):
        if quick.statuses[i] == "converged":
            assert full.statuses[i] == "converged"
            np.testing.assert_allclose(quick.tendons[i], full.tendons[i], atol=1e-12)


def _mixed_batch(count: int, seed: int, kind: str) -> TargetBatch:
    """Reachable targets of ``kind`` with every fourth pushed beyond reach (so restarts run)."""
    rng = np.random.default_rng(seed)
    T = np.stack([forward_kinematics(ROBOT, q) for q in rng.uniform(0, 0.1, (count, 3, 3))])
    P = T[:, :3, 3].copy()
    P[::4] *= 1.8
    if kind == "position":
        return TargetBatch(positions=P)
    if kind == "position_axis":
        return TargetBatch(positions=P, axes=T[:, :3, 2])
    return TargetBatch(positions=P, rotations=T[:, :3, :3])


def _assert_same_bits(a: BatchSolution, singles: list[IKSolution]) -> None:
    """The batch holds, row for row and bit for bit, what the single solves return."""
    np.testing.assert_array_equal(a.tendons, [s.tendons for s in singles])
    np.testing.assert_array_equal(a.tip_transforms, [s.T_base_tip for s in singles])
    np.testing.assert_array_equal(a.position_errors, [s.position_error for s in singles])
    np.testing.assert_array_equal(a.orientation_errors, [s.orientation_error for s in singles])
    np.testing.assert_array_equal(a.iterations, [s.iterations for s in singles])
    assert a.statuses == tuple(s.status for s in singles)


def _singles(targets: TargetBatch, **kwargs: Any) -> list[IKSolution]:
    return [solve_ik(ROBOT, targets.target(i), **kwargs) for i in range(len(targets))]


@pytest.mark.parametrize(
    ("method", "kind"),
    [
        ("dls", "position"),
        ("dls_fixed", "position_axis"),
        ("cost1", "pose"),
        ("cost2", "position_axis"),
        ("cost3", "position"),
        ("cost3", "position_axis"),
    ],
)
def test_a_batch_returns_what_single_solves_return_bit_for_bit(method: str, kind: str) -> None:
    # 70 problems: one whole chunk of the mapped kernel and a padded partial one.
    targets = _mixed_batch(70, seed=11, kind=kind)
    options = IKOptions(restarts=3, max_iterations=300)
    whole = solve_ik_batch(ROBOT, targets, method=method, options=options)  # pyright: ignore[reportArgumentType]
    assert 0 < whole.statuses.count("converged") < 70  # restarts ran, and some still failed
    _assert_same_bits(whole, _singles(targets, method=method, options=options))


@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_a_batch_restarts_as_the_reference_restarts(method: IKMethod) -> None:
    # A short iteration cap leaves many first starts unconverged: every restart (and, for
    # Cost 3, the DLS solve it restarts from) runs inside the mapped kernel, in a whole
    # chunk and a padded partial one.
    options = IKOptions(max_iterations=12, restarts=3)
    targets = _mixed_batch(70, seed=15, kind="position_axis")
    batch = solve_ik_batch(ROBOT, targets, method=method, options=options)
    restarted = 0
    for i in range(len(targets)):
        reference = reference_solve(ROBOT, targets.target(i), method=method, options=options)
        assert batch.statuses[i] == reference.status
        assert batch.iterations[i] == reference.iterations
        restarted += reference.iterations > options.max_iterations
        np.testing.assert_allclose(batch.tendons[i], reference.tendons, rtol=0, atol=1e-9)
        assert batch.position_errors[i] == pytest.approx(reference.position_error, abs=1e-12)
    assert restarted > 5


def test_whole_solves_follow_the_first_guess_and_fewer_restarts() -> None:
    targets = _mixed_batch(9, seed=12, kind="position_axis")  # fewer than one chunk
    table = IKOptions(first_guess="table", restarts=2)
    _assert_same_bits(
        solve_ik_batch(ROBOT, targets, options=table), _singles(targets, options=table)
    )
    fewer = solve_ik_batch(ROBOT, targets, options=IKOptions(restarts=1))
    more = solve_ik_batch(ROBOT, targets, options=IKOptions(restarts=2))
    assert fewer.iterations[0] < more.iterations[0]  # beyond reach: one more start tried
