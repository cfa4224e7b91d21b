"""Trajectory IK: stepwise (the paper) and the whole-trajectory smooth solve."""

from __future__ import annotations

import numpy as np
import pytest

from core.ik import MAX_TRAJECTORY_STEPS, solve_ik, solve_trajectory
from core.kinematics import forward_kinematics
from core.metrics import smoothness
from core.presets import pick_and_place_targets
from core.robot import Robot
from core.targets import Target

ROBOT = Robot()


@pytest.fixture(scope="module")
def pick_and_place() -> list[Target]:
    return pick_and_place_targets(ROBOT, steps=60)


def test_stepwise_tracks_every_step(pick_and_place: list[Target]) -> None:
    sol = solve_trajectory(ROBOT, pick_and_place, method="cost3")
    assert sol.tendons.shape == (60, 3, 3)
    assert set(sol.statuses) == {"converged"}
    assert sol.position_errors.max() < 1e-4
    assert np.degrees(sol.orientation_errors.max()) < 0.1
    for k in (0, 30, 59):
        T = forward_kinematics(ROBOT, sol.tendons[k])
        np.testing.assert_allclose(T[:3, 3], pick_and_place[k].position, atol=1e-4)
    assert sol.smoothness == pytest.approx(smoothness(sol.tendons))


def test_end_plate_stays_parallel_to_the_ground(pick_and_place: list[Target]) -> None:
    sol = solve_trajectory(ROBOT, pick_and_place, method="cost3")
    np.testing.assert_allclose(
        sol.tip_transforms[:, :3, 2], np.tile([0, 0, 1.0], (60, 1)), atol=2e-3
    )


def test_whole_trajectory_is_smoother_with_the_same_accuracy(pick_and_place: list[Target]) -> None:
    stepwise = solve_trajectory(ROBOT, pick_and_place, method="cost3", mode="stepwise")
    whole = solve_trajectory(ROBOT, pick_and_place, method="cost3", mode="whole")
    assert whole.mode == "whole"
    assert set(whole.statuses) == {"converged"}
    assert whole.smoothness < stepwise.smoothness
    assert whole.smoothness == pytest.approx(smoothness(whole.tendons))
    assert whole.position_errors.max() <= stepwise.position_errors.max() + 1e-12
    assert whole.orientation_errors.max() <= stepwise.orientation_errors.max() + 1e-12
    for k in range(0, 60, 7):  # the reported poses are the real ones
        np.testing.assert_allclose(
            whole.tip_transforms[k], forward_kinematics(ROBOT, whole.tendons[k]), atol=1e-9
        )
    assert np.all(whole.tendons >= 0) and np.all(whole.tendons <= 0.1)


def test_initial_state_is_counted_in_smoothness() -> None:
    targets = pick_and_place_targets(ROBOT, steps=12)
    initial = np.full((3, 3), 0.05)
    sol = solve_trajectory(ROBOT, targets, initial=initial)
    assert sol.smoothness == pytest.approx(smoothness(sol.tendons, initial=initial))
    whole = solve_trajectory(ROBOT, targets, initial=initial, mode="whole")
    assert whole.smoothness <= sol.smoothness


def test_unreachable_steps_get_best_effort_in_both_modes() -> None:
    targets = [Target(position=[0.0, 0.0, z]) for z in np.linspace(0.45, 0.65, 8)]
    for mode in ("stepwise", "whole"):
        sol = solve_trajectory(ROBOT, targets, mode=mode)  # type: ignore[arg-type]
        assert sol.statuses[:3] == ("converged",) * 3
        assert sol.statuses[-1] == "unreachable"
        assert sol.position_errors[-1] == pytest.approx(0.11, abs=1e-3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"targets": []}, "at least one"),
        ({"targets": [Target(position=[0, 0, 0.3])] * (MAX_TRAJECTORY_STEPS + 1)}, "at most"),
        (
            {
                "targets": [
                    Target(position=[0, 0, 0.3]),
                    Target(position=[0, 0, 0.3], axis=[0, 0, 1]),
                ]
            },
            "one kind",
        ),
        ({"targets": [Target(position=[0, 0, 0.3])], "mode": "all"}, "mode"),
        ({"targets": [Target(position=[0, 0, 0.3])], "method": "x"}, "method"),
        ({"targets": [Target(position=[0, 0, 0.3])], "initial": np.zeros(3)}, "shape"),
        ({"targets": [[0, 0, 0.3]]}, "Target"),
    ],
)
def test_bad_input(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        solve_trajectory(ROBOT, **kwargs)


def test_pick_and_place_descends_towards_the_ground_for_both_mountings() -> None:
    from dataclasses import replace

    for mounting, down in (("upright", -1.0), ("hanging", 1.0)):
        robot = replace(ROBOT, mounting=mounting)
        targets = pick_and_place_targets(robot, steps=40)
        heights = np.array([t.position[2] for t in targets])
        assert down * (heights[9] - heights[0]) > 0  # the first descent goes down
        sol = solve_trajectory(robot, targets)
        assert set(sol.statuses) == {"converged"}, mounting


@pytest.mark.parametrize(("method", "kind"), [("cost3", "position_axis"), ("dls", "position")])
def test_stepwise_is_the_chain_of_warm_started_single_solves(method: str, kind: str) -> None:
    targets = [t.with_kind(kind) for t in pick_and_place_targets(ROBOT, steps=40)]  # type: ignore[arg-type]
    far = Target([0.0, 0.0, 10.0 * ROBOT.max_reach])  # one unreachable step on the way
    if kind == "position":
        targets[20] = far
    traj = solve_trajectory(ROBOT, targets, method=method)  # type: ignore[arg-type]
    q = None
    for k, target in enumerate(targets):
        single = solve_ik(ROBOT, target, method=method, initial=q, previous=q)  # type: ignore[arg-type]
        assert traj.statuses[k] == single.status
        assert traj.iterations[k] == single.iterations
        np.testing.assert_array_equal(traj.tendons[k], single.tendons)
        np.testing.assert_array_equal(traj.tip_transforms[k], single.T_base_tip)
        assert traj.position_errors[k] == single.position_error
        q = single.tendons
    assert "unreachable" in traj.statuses or kind != "position"
