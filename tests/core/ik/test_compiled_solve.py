"""The product's IK solve (one compiled call per solve, restarts included) returns what the
same algorithm written in Python returns (:mod:`ik_reference`): the same status and
iterations, tendons and tip pose to 1e-9."""

from __future__ import annotations

import dataclasses

import ik_reference
import numpy as np
import pytest
from ik_reference import ReferenceRun, reference_solve
from origami_testing import reachable_random_targets

from core.ik import IKMethod, IKOptions, IKSolution, solve_ik
from core.ik._compiled_loop import LOOP_CAPACITY
from core.robot import Robot
from core.targets import Target, TargetKind

ROBOT = Robot()
SHORT = IKOptions(max_iterations=12, restarts=4)
"""A short iteration cap leaves many first starts unconverged: the restarts decide."""


def targets(kind: TargetKind, count: int, *, seed: int) -> list[Target]:
    """Reachable tips, and as many beyond reach (in the same directions, 1.2 times the
    length of the fully extended arm away)."""
    reachable = reachable_random_targets(ROBOT, count, seed=seed, kind=kind)
    out = 1.2 * ROBOT.max_reach
    far = [Target(out * t.position / np.linalg.norm(t.position), axis=t.axis) for t in reachable]
    return reachable + far


def agree(product: IKSolution, reference: ReferenceRun) -> bool:
    """Same status and iterations; tendons, tip pose and errors to rounding."""
    return (
        product.status == reference.status
        and product.iterations == reference.iterations
        and np.allclose(product.tendons, reference.tendons, rtol=0, atol=1e-9)
        and np.allclose(product.T_base_tip, reference.T_base_tip, rtol=0, atol=1e-9)
        and abs(product.position_error - reference.position_error) <= 1e-12
        and abs(product.orientation_error - reference.orientation_error) <= 1e-12
    )


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_the_solve_agrees_with_the_reference_on_500_random_targets(
    method: IKMethod, kind: TargetKind
) -> None:
    statuses = set()
    for target in reachable_random_targets(ROBOT, 500, seed=11, kind=kind):
        product = solve_ik(ROBOT, target, method=method)
        assert agree(product, reference_solve(ROBOT, target, method=method)), target
        statuses.add(product.status)
    assert statuses == {"converged"}


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("method", ["dls", "cost3", "cost1", "cost2"])
def test_restarts_agree_with_the_reference(method: IKMethod, kind: TargetKind) -> None:
    statuses: dict[str, int] = {}
    restarted = 0
    for options in (IKOptions(), SHORT):
        for target in targets(kind, 12, seed=21):
            product = solve_ik(ROBOT, target, method=method, options=options)
            reference = reference_solve(ROBOT, target, method=method, options=options)
            assert agree(product, reference), (target, options)
            statuses[product.status] = statuses.get(product.status, 0) + 1
            restarted += product.iterations > options.max_iterations
    # The sample exercises every branch: converged, unreachable and capped starts, restarts.
    assert statuses.get("converged", 0) > 10
    assert statuses.get("unreachable", 0) + statuses.get("failed", 0) > 10
    assert restarted > 10


@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_a_skipped_or_reordered_restart_would_be_seen(
    method: IKMethod, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The comparison above is sharp: on the same targets, the reference with one restart
    # fewer, or with two restart seeds swapped, disagrees with the product.
    sample = targets("position_axis", 20, seed=22)
    product = [solve_ik(ROBOT, t, method=method, options=SHORT) for t in sample]
    fewer = dataclasses.replace(SHORT, restarts=SHORT.restarts - 1)
    skipped = [reference_solve(ROBOT, t, method=method, options=fewer) for t in sample]
    assert not all(agree(a, b) for a, b in zip(product, skipped, strict=True))

    seeds = ik_reference.restart_seeds(ROBOT, SHORT.restarts)
    swapped = (seeds[0], seeds[2], seeds[1], *seeds[3:])
    monkeypatch.setattr(ik_reference, "restart_seeds", lambda robot, count: swapped)
    reordered = [reference_solve(ROBOT, t, method=method, options=SHORT) for t in sample]
    assert not all(agree(a, b) for a, b in zip(product, reordered, strict=True))


@pytest.mark.parametrize("kind", ["position", "position_axis", "pose"])
def test_every_method_and_kind_agree_with_restarts_and_without(kind: TargetKind) -> None:
    sample = reachable_random_targets(ROBOT, 8, seed=23, kind=kind)
    if kind == "pose":
        # Full poses of random tips are reachable; a twisted one is not (the arm cannot twist).
        twist = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        sample = [Target(t.position, rotation=twist) for t in sample]
    for method in ("dls", "dls_fixed", "cost1", "cost2", "cost3"):
        for options in (SHORT, dataclasses.replace(SHORT, restarts=0), IKOptions()):
            for target in sample:
                assert agree(
                    solve_ik(ROBOT, target, method=method, options=options),
                    reference_solve(ROBOT, target, method=method, options=options),
                ), (method, options, target)


@pytest.mark.parametrize("method", ["dls", "dls_fixed", "cost1", "cost2", "cost3"])
def test_the_iteration_cap_without_restarts_ends_each_start_the_same_way(
    method: IKMethod,
) -> None:
    options = IKOptions(max_iterations=4, restarts=0)
    for target in reachable_random_targets(ROBOT, 20, seed=12, kind="position_axis"):
        product = solve_ik(ROBOT, target, method=method, options=options)
        assert agree(product, reference_solve(ROBOT, target, method=method, options=options))
        assert product.iterations <= 4


def test_an_unreachable_target_stalls_the_same_way() -> None:
    far = Target([0.0, 0.0, 10.0 * ROBOT.max_reach], axis=[1.0, 0.0, 0.0])
    for method in ("dls", "cost3"):
        product = solve_ik(ROBOT, far, method=method)
        assert product.status == "unreachable"
        assert agree(product, reference_solve(ROBOT, far, method=method))


def test_starts_longer_than_one_loop_call_continue_inside_the_solve() -> None:
    # An unreachable target that is never given up on runs each start to the iteration cap.
    far = Target([0.0, 0.0, 10.0 * ROBOT.max_reach])
    options = dataclasses.replace(
        IKOptions(), max_iterations=LOOP_CAPACITY + 300, restarts=1, stall_iterations=100_000
    )
    product = solve_ik(ROBOT, far, method="dls", options=options)
    assert agree(product, reference_solve(ROBOT, far, method="dls", options=options))
    assert product.status == "failed"
    assert product.iterations == 2 * options.max_iterations
    # The next solve with the same options starts from a fresh loop state again.
    for target in reachable_random_targets(ROBOT, 3, seed=14, kind="position"):
        assert agree(
            solve_ik(ROBOT, target, method="dls", options=options),
            reference_solve(ROBOT, target, method="dls", options=options),
        )


def test_table_first_guess_and_previous_tendons_are_honoured() -> None:
    options = dataclasses.replace(SHORT, first_guess="table")
    previous = 0.3 * ROBOT.tendon_upper
    for target in targets("position_axis", 10, seed=24):
        for method in ("dls", "cost3"):
            product = solve_ik(ROBOT, target, method=method, previous=previous, options=options)
            reference = reference_solve(
                ROBOT, target, method=method, previous=previous, options=options
            )
            assert agree(product, reference)
