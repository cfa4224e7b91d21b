"""The opt-in tabulated first guess: a start near the target, the default unchanged."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from origami_testing import reachable_random_targets

from core.errors import InvalidInput
from core.ik import IKMethod, IKOptions, TargetBatch, solve_ik, solve_ik_batch
from core.ik.first_guess import first_guess_table
from core.kinematics import forward_kinematics
from core.robot import Robot
from core.targets import Target, TargetKind

ROBOT = Robot()


def random_targets(count: int, *, seed: int, kind: TargetKind) -> list[Target]:
    return reachable_random_targets(ROBOT, count, seed=seed, kind=kind)


def test_the_table_start_is_a_near_tip() -> None:
    table = first_guess_table(ROBOT)
    targets = random_targets(50, seed=21, kind="position_axis")
    P = np.stack([t.position for t in targets])
    A = np.stack([t.axis for t in targets])  # type: ignore[misc]
    starts = table.nearest("position_axis", P, A)
    tips = np.stack([forward_kinematics(ROBOT, q)[:3, 3] for q in starts])
    spread = np.linalg.norm(P - P[::-1], axis=1).mean()
    assert np.linalg.norm(tips - P, axis=1).mean() < 0.3 * spread


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("method", ["dls", "cost3"])
def test_single_start_success_is_higher_from_the_table(method: IKMethod, kind: TargetKind) -> None:
    single = IKOptions(restarts=0)
    table = dataclasses.replace(single, first_guess="table")
    targets = random_targets(150, seed=22, kind=kind)
    straight = sum(
        solve_ik(ROBOT, t, method=method, options=single).status == "converged" for t in targets
    )
    tabled = sum(
        solve_ik(ROBOT, t, method=method, options=table).status == "converged" for t in targets
    )
    assert tabled > straight


def test_a_batch_from_the_table_returns_what_single_solves_return() -> None:
    options = IKOptions(first_guess="table", restarts=2)
    targets = TargetBatch.from_targets(random_targets(60, seed=23, kind="position_axis"))
    batch = solve_ik_batch(ROBOT, targets, method="cost3", options=options)
    for i in range(len(targets)):
        single = solve_ik(ROBOT, targets.target(i), method="cost3", options=options)
        assert batch.statuses[i] == single.status
        assert batch.iterations[i] == single.iterations
        np.testing.assert_allclose(batch.tendons[i], single.tendons, rtol=0, atol=1e-9)


def test_an_unknown_first_guess_names_the_field() -> None:
    with pytest.raises(InvalidInput) as error:
        IKOptions(first_guess="nearest")  # type: ignore[arg-type]
    assert error.value.field == "options.first_guess"
