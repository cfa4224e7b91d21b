"""A whole IK solve in one compiled call returns, bit for bit, what the restarts chosen in
Python (each start one compiled loop call) return."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from origami_testing import reachable_random_targets

import core.ik._solvers as solvers
from core.ik import IKMethod, IKOptions, IKSolution
from core.ik._compiled_loop import LOOP_CAPACITY
from core.ik._solvers import solve_checked
from core.robot import Robot
from core.targets import Target, TargetKind

ROBOT = Robot()
STRAIGHT = ROBOT.straight_tendons().reshape(-1)
SHORT = IKOptions(max_iterations=12, restarts=4)
"""A short iteration cap leaves many first starts unconverged: the restarts decide."""


def targets(kind: TargetKind, count: int, *, seed: int) -> list[Target]:
    """Reachable tips, and as many beyond reach (in the same directions, 1.2 times the
    length of the fully extended arm away)."""
    reachable = reachable_random_targets(ROBOT, count, seed=seed, kind=kind)
    out = 1.2 * ROBOT.max_reach
    far = [Target(out * t.position / np.linalg.norm(t.position), axis=t.axis) for t in reachable]
    return reachable + far


def solve(target: Target, method: IKMethod, options: IKOptions, *, one_call: bool) -> IKSolution:
    return solve_checked(
        ROBOT,
        target,
        method=method,
        initial=STRAIGHT,
        previous=STRAIGHT,
        options=options,
        compiled_restarts=one_call,
    )


def identical(a: IKSolution, b: IKSolution) -> bool:
    """Same status, iterations, and the same bits of tendons, pose and errors."""
    return (
        a.status == b.status
        and a.iterations == b.iterations
        and a.tendons.tobytes() == b.tendons.tobytes()
        and a.T_base_tip.tobytes() == b.T_base_tip.tobytes()
        and np.float64(a.position_error).tobytes() == np.float64(b.position_error).tobytes()
        and np.float64(a.orientation_error).tobytes() == np.float64(b.orientation_error).tobytes()
    )


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("method", ["dls", "cost3", "cost1", "cost2"])
def test_one_call_equals_the_python_chosen_restarts_bit_for_bit(
    method: IKMethod, kind: TargetKind
) -> None:
    statuses: dict[str, int] = {}
    restarted = 0
    for options in (IKOptions(), SHORT):
        for target in targets(kind, 60, seed=21):
            one_call = solve(target, method, options, one_call=True)
            python = solve(target, method, options, one_call=False)
            assert identical(one_call, python), (target, options)
            statuses[one_call.status] = statuses.get(one_call.status, 0) + 1
            restarted += one_call.iterations > options.max_iterations
    # The sample exercises every branch: converged, unreachable and capped starts, restarts.
    assert statuses.get("converged", 0) > 20
    assert statuses.get("unreachable", 0) + statuses.get("failed", 0) > 20
    assert restarted > 20


@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_a_skipped_or_reordered_restart_would_be_seen(
    method: IKMethod, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The comparison above is sharp: on the same targets, the Python-chosen restarts with one
    # restart fewer, or with two restart seeds swapped, differ from the one-call solve.
    sample = targets("position_axis", 40, seed=22)
    one_call = [solve(t, method, SHORT, one_call=True) for t in sample]
    fewer = dataclasses.replace(SHORT, restarts=SHORT.restarts - 1)
    skipped = [solve(t, method, fewer, one_call=False) for t in sample]
    assert not all(identical(a, b) for a, b in zip(one_call, skipped, strict=True))

    seeds = solvers.restart_seeds(ROBOT, SHORT.restarts)
    swapped = (seeds[0], seeds[2], seeds[1], *seeds[3:])
    monkeypatch.setattr(solvers, "restart_seeds", lambda robot, count: swapped)
    reordered = [solve(t, method, SHORT, one_call=False) for t in sample]
    assert not all(identical(a, b) for a, b in zip(one_call, reordered, strict=True))


@pytest.mark.parametrize("kind", ["position", "position_axis", "pose"])
def test_every_method_and_kind_agree_with_restarts_and_without(kind: TargetKind) -> None:
    sample = reachable_random_targets(ROBOT, 12, seed=23, kind=kind)
    if kind == "pose":
        # Full poses of random tips are reachable; a twisted one is not (the arm cannot twist).
        twist = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        sample = [Target(t.position, rotation=twist) for t in sample]
    for method in ("dls", "dls_fixed", "cost1", "cost2", "cost3"):
        for options in (SHORT, dataclasses.replace(SHORT, restarts=0), IKOptions()):
            for target in sample:
                assert identical(
                    solve(target, method, options, one_call=True),
                    solve(target, method, options, one_call=False),
                ), (method, options, target)


def test_starts_longer_than_one_loop_call_continue_inside_the_solve() -> None:
    far = Target([0.0, 0.0, 10.0 * ROBOT.max_reach])
    options = dataclasses.replace(
        IKOptions(), max_iterations=LOOP_CAPACITY + 300, restarts=1, stall_iterations=100_000
    )
    one_call = solve(far, "dls", options, one_call=True)
    python = solve(far, "dls", options, one_call=False)
    assert identical(one_call, python)
    assert one_call.status == "failed"
    assert one_call.iterations == 2 * options.max_iterations


def test_table_first_guess_and_previous_tendons_are_honoured() -> None:
    options = dataclasses.replace(SHORT, first_guess="table")
    previous = 0.3 * ROBOT.tendon_upper.reshape(-1)
    for target in targets("position_axis", 15, seed=24):
        for method in ("dls", "cost3"):
            results = [
                solve_checked(
                    ROBOT,
                    target,
                    method=method,
                    initial=STRAIGHT,
                    previous=previous,
                    options=options,
                    compiled_restarts=one_call,
                )
                for one_call in (True, False)
            ]
            assert identical(*results)
