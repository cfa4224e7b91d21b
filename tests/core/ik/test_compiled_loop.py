"""The compiled IK loop (single and batched) gives what the Python loop over the compiled step
gives."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from origami_testing import reachable_random_targets

from core.ik import IKMethod, IKOptions, IKSolution, TargetBatch, solve_ik_batch
from core.ik._compiled_loop import LOOP_CAPACITY
from core.ik._solvers import solve_checked
from core.robot import Robot
from core.targets import Target, TargetKind

ROBOT = Robot()
STRAIGHT = ROBOT.straight_tendons().reshape(-1)


def random_targets(count: int, *, seed: int, kind: TargetKind) -> list[Target]:
    return reachable_random_targets(ROBOT, count, seed=seed, kind=kind)


def solve(
    target: Target, method: IKMethod, options: IKOptions, *, compiled_loop: bool
) -> IKSolution:
    return solve_checked(
        ROBOT,
        target,
        method=method,
        initial=STRAIGHT,
        previous=STRAIGHT,
        options=options,
        compiled_loop=compiled_loop,
    )


def assert_same(compiled: IKSolution, python: IKSolution) -> None:
    assert compiled.status == python.status
    assert compiled.iterations == python.iterations
    if python.status == "converged":
        np.testing.assert_allclose(compiled.tendons, python.tendons, rtol=0, atol=1e-9)
        np.testing.assert_allclose(compiled.T_base_tip, python.T_base_tip, rtol=0, atol=1e-9)
        assert compiled.position_error == pytest.approx(python.position_error, abs=1e-12)
        assert compiled.orientation_error == pytest.approx(python.orientation_error, abs=1e-12)


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_compiled_loop_reproduces_the_python_loop_on_500_random_targets(
    method: IKMethod, kind: TargetKind
) -> None:
    options = IKOptions()
    statuses = set()
    for target in random_targets(500, seed=11, kind=kind):
        compiled = solve(target, method, options, compiled_loop=True)
        python = solve(target, method, options, compiled_loop=False)
        assert_same(compiled, python)
        statuses.add(compiled.status)
    assert statuses == {"converged"}


@pytest.mark.parametrize("method", ["dls", "dls_fixed", "cost1", "cost2", "cost3"])
def test_iteration_cap_and_no_restarts_end_the_same_way(method: IKMethod) -> None:
    options = IKOptions(max_iterations=4, restarts=0)
    for target in random_targets(20, seed=12, kind="position_axis"):
        compiled = solve(target, method, options, compiled_loop=True)
        python = solve(target, method, options, compiled_loop=False)
        assert_same(compiled, python)
        assert compiled.iterations <= 4


def test_an_unreachable_target_stalls_the_same_way() -> None:
    far = Target([0.0, 0.0, 10.0 * ROBOT.max_reach], axis=[1.0, 0.0, 0.0])
    for method in ("dls", "cost3"):
        compiled = solve(far, method, IKOptions(), compiled_loop=True)
        python = solve(far, method, IKOptions(), compiled_loop=False)
        assert compiled.status == python.status == "unreachable"
        assert compiled.iterations == python.iterations
        np.testing.assert_allclose(compiled.tendons, python.tendons, rtol=0, atol=1e-9)


def test_a_solve_longer_than_one_compiled_call_continues_across_calls() -> None:
    # An unreachable target that is never given up on runs to the iteration cap.
    far = Target([0.0, 0.0, 10.0 * ROBOT.max_reach])
    cap = LOOP_CAPACITY + 300
    options = dataclasses.replace(
        IKOptions(), max_iterations=cap, restarts=0, stall_iterations=100_000
    )
    compiled = solve(far, "dls", options, compiled_loop=True)
    python = solve(far, "dls", options, compiled_loop=False)
    assert python.iterations == compiled.iterations == cap
    assert python.status == compiled.status == "failed"
    np.testing.assert_allclose(compiled.tendons, python.tendons, rtol=0, atol=1e-9)
    # The next solve with the same options starts from a fresh loop state again.
    for target in random_targets(3, seed=14, kind="position"):
        assert_same(
            solve(target, "dls", options, compiled_loop=True),
            solve(target, "dls", options, compiled_loop=False),
        )


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_a_batch_returns_what_single_solves_return(method: IKMethod, kind: TargetKind) -> None:
    targets = TargetBatch.from_targets(random_targets(100, seed=14, kind=kind))
    batch = solve_ik_batch(ROBOT, targets, method=method)
    for i in range(len(targets)):
        single = solve(targets.target(i), method, IKOptions(), compiled_loop=False)
        assert batch.statuses[i] == single.status
        assert batch.iterations[i] == single.iterations
        if single.status == "converged":
            np.testing.assert_allclose(batch.tendons[i], single.tendons, rtol=0, atol=1e-9)


@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_a_batch_restarts_what_single_solves_restart(method: IKMethod) -> None:
    # A short iteration cap leaves many first starts unconverged: every restart (and, for
    # Cost 3, the DLS solve it restarts from) runs batched, in partly filled chunks.
    options = dataclasses.replace(IKOptions(), max_iterations=12, restarts=3)
    targets = TargetBatch.from_targets(random_targets(70, seed=15, kind="position_axis"))
    batch = solve_ik_batch(ROBOT, targets, method=method, options=options)
    restarted = 0
    for i in range(len(targets)):
        single = solve(targets.target(i), method, options, compiled_loop=False)
        assert batch.statuses[i] == single.status
        assert batch.iterations[i] == single.iterations
        restarted += single.iterations > options.max_iterations
        np.testing.assert_allclose(batch.tendons[i], single.tendons, rtol=0, atol=1e-9)
        assert batch.position_errors[i] == pytest.approx(single.position_error, abs=1e-12)
    assert restarted > 5
