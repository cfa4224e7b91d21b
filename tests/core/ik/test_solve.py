"""Single-target IK: every method, every target kind, unreachable targets and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.ik import IK_METHODS, IKMethod, IKOptions, solve_ik, solve_trajectory
from core.kinematics import forward_kinematics
from core.presets import pick_and_place_targets
from core.robot import ModuleSpec, Robot
from core.rotations import rotation_angle_between
from core.targets import Target

ROBOT = Robot()


def reachable_targets(count: int, *, seed: int, kind: str = "position_axis") -> list[Target]:
    """Targets made by forward kinematics of random in-bound tendon vectors."""
    rng = np.random.default_rng(seed)
    targets = []
    for q in rng.uniform(0.0, 0.1, (count, 3, 3)):
        T = forward_kinematics(ROBOT, q)
        if kind == "pose":
            targets.append(Target.from_transform(T))
        elif kind == "position_axis":
            targets.append(Target(position=T[:3, 3], axis=T[:3, 2]))
        else:
            targets.append(Target(position=T[:3, 3]))
    return targets


def reached(sol, target: Target) -> bool:
    """Within 0.1 mm and 0.1 degree, checked independently by forward kinematics."""
    T = forward_kinematics(ROBOT, sol.tendons)
    pos_ok = np.linalg.norm(T[:3, 3] - target.position) <= 1e-4
    if target.kind == "position":
        return bool(pos_ok)
    if target.kind == "position_axis":
        assert target.axis is not None
        angle = math.acos(float(np.clip(T[:3, 2] @ target.axis, -1, 1)))
    else:
        assert target.rotation is not None
        angle = rotation_angle_between(T[:3, :3], target.rotation)
    return bool(pos_ok and math.degrees(angle) <= 0.1)


@pytest.mark.parametrize("method", ["cost3", "dls"])
def test_reaches_99_percent_of_500_random_targets_from_straight(method: IKMethod) -> None:
    targets = reachable_targets(500, seed=2024)
    hits = 0
    for target in targets:
        sol = solve_ik(ROBOT, target, method=method)
        ok = reached(sol, target)
        hits += ok
        assert ok == (sol.status == "converged") or sol.status != "converged"
    assert hits >= 495, f"{method}: {hits}/500"


@pytest.mark.parametrize("method", IK_METHODS)
@pytest.mark.parametrize("kind", ["pose", "position_axis", "position"])
def test_every_method_solves_every_target_kind(method: IKMethod, kind: str) -> None:
    options = IKOptions(dls_fixed_lambda=0.05)
    for target in reachable_targets(6, seed=7, kind=kind):
        sol = solve_ik(ROBOT, target, method=method, options=options)
        assert sol.status == "converged", (method, kind, sol)
        assert reached(sol, target)
        assert np.all(sol.tendons >= 0.0) and np.all(sol.tendons <= 0.1)
        np.testing.assert_allclose(
            sol.T_base_tip, forward_kinematics(ROBOT, sol.tendons), atol=1e-9
        )
        assert sol.solve_time > 0 and sol.iterations >= 1


def test_reported_errors_are_the_true_errors() -> None:
    target = Target(position=[0.05, 0.02, 0.35], axis=[0.2, 0.0, 1.0])
    sol = solve_ik(ROBOT, target, options=IKOptions(tolerance=5.0))  # stop early: 5 mm/deg
    T = forward_kinematics(ROBOT, sol.tendons)
    assert sol.position_error == pytest.approx(
        np.linalg.norm(T[:3, 3] - target.position), abs=1e-12
    )
    assert target.axis is not None
    assert sol.orientation_error == pytest.approx(math.acos(T[:3, 2] @ target.axis), abs=1e-9)


def test_cost3_stays_close_to_the_previous_solution() -> None:
    previous = np.array([[0.02, 0.05, 0.04], [0.05, 0.05, 0.02], [0.03, 0.01, 0.06]])
    T = forward_kinematics(ROBOT, previous)
    target = Target(position=T[:3, 3] + [0.004, -0.003, 0.002], axis=T[:3, 2])
    near = solve_ik(ROBOT, target, method="cost3", previous=previous)
    assert near.status == "converged"
    assert np.abs(near.tendons - previous).max() < 0.02


def test_cost2_bends_less_than_cost3_from_a_bent_start() -> None:
    previous = np.array([[0.0, 0.09, 0.09], [0.09, 0.0, 0.0], [0.05, 0.05, 0.05]])
    target = Target(position=[0.0, 0.0, 0.40], axis=[0.0, 0.0, 1.0])
    c2 = solve_ik(ROBOT, target, method="cost2", previous=previous)
    c3 = solve_ik(ROBOT, target, method="cost3", previous=previous)
    assert c2.status == c3.status == "converged"
    assert c2.arcs[:, 1].sum() < c3.arcs[:, 1].sum()


def test_unreachable_position_returns_best_effort() -> None:
    target = Target(position=[0.0, 0.0, 0.80])  # beyond the 0.54 m fully extended arm
    sol = solve_ik(ROBOT, target, method="cost3")
    assert sol.status == "unreachable"
    assert sol.position_error == pytest.approx(0.26, abs=1e-3)
    np.testing.assert_allclose(sol.tendons, 0.1, atol=1e-6)


@pytest.mark.parametrize("method", IK_METHODS)
def test_full_pose_without_twist_degrades_gracefully(method: IKMethod) -> None:
    # One module has no twist actuator: a pose with the right axis but a twist about it
    # cannot be reached exactly; the arm gets position and axis right and says so.
    one = Robot(modules=(ModuleSpec(),))
    T = forward_kinematics(one, [0.0, 0.05, 0.05])
    twist = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    target = Target(position=T[:3, 3], rotation=T[:3, :3] @ twist)
    sol = solve_ik(one, target, method=method)
    assert sol.status == "unreachable"
    assert np.all(np.isfinite(sol.tendons))
    assert sol.orientation_error > math.radians(45)


def test_straight_target_is_solved_exactly() -> None:
    target = Target.from_transform(forward_kinematics(ROBOT, np.full(9, 0.05)))
    for method in IK_METHODS:
        sol = solve_ik(ROBOT, target, method=method, initial=np.full(9, 0.02))
        assert sol.status == "converged", method
        assert np.all(np.isfinite(sol.arcs))


def test_untuned_fixed_damping_is_slower_than_variable_damping() -> None:
    # The paper's Fig. 4D: a badly chosen fixed damping needs many more iterations per step.
    targets = pick_and_place_targets(ROBOT, steps=30)
    tuned = solve_trajectory(ROBOT, targets, method="dls")
    untuned = solve_trajectory(ROBOT, targets, method="dls_fixed")
    assert set(tuned.statuses) == set(untuned.statuses) == {"converged"}
    assert untuned.iterations.sum() > 5 * tuned.iterations.sum()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"method": "newton"}, "method"),
        ({"initial": np.zeros(8)}, "shape"),
        ({"initial": np.full(9, np.nan)}, "finite"),
        ({"initial": np.full(9, 0.5)}, "outside"),
        ({"previous": np.full((3, 3), -0.1)}, "outside"),
        ({"options": "fast"}, "options"),
    ],
)
def test_bad_input_raises_value_error(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        solve_ik(ROBOT, Target(position=[0, 0, 0.3]), **kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"position": [0, 0]}, "target.position"),
        ({"position": [0, 0, np.nan]}, "finite"),
        ({"position": [0, 0, 0.3], "axis": [0, 0, 0]}, "non-zero"),
        ({"position": [0, 0, 0.3], "rotation": np.ones((3, 3))}, "rotation"),
        ({"position": [0, 0, 0.3], "rotation": np.eye(2)}, "3x3"),
    ],
)
def test_bad_targets_raise_value_error(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Target(**kwargs)


def test_bad_options_raise_value_error() -> None:
    with pytest.raises(ValueError, match="tolerance"):
        IKOptions(tolerance=0)
    with pytest.raises(ValueError, match="max_iterations"):
        IKOptions(max_iterations=0)
    with pytest.raises(ValueError, match="weight"):
        IKOptions(position_weight=0.9, orientation_weight=0.9)


def test_cost3_finds_the_constrained_minimum_ipopt_finds() -> None:
    """Reference: the same Cost 3 problem (paper eq. 2) solved by IPOPT through casadi."""
    import casadi as ca

    from core.kinematics import kinematic_model

    previous = np.array([0.02, 0.05, 0.04, 0.05, 0.05, 0.02, 0.03, 0.01, 0.06])
    T = forward_kinematics(ROBOT, previous)
    target = Target(position=T[:3, 3] + [0.01, -0.008, -0.01], axis=T[:3, 2])
    assert target.axis is not None
    model = kinematic_model(ROBOT)
    z = model.R[:, 2]
    nlp = {
        "x": model.q,
        "f": ca.sumsqr(model.q - previous),
        "g": ca.vertcat(model.p - target.position, ca.cross(z, target.axis)[:2]),
    }
    solver = ca.nlpsol(
        "ref", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-12}
    )
    ref = np.asarray(solver(x0=previous, lbx=0, ubx=0.1, lbg=0, ubg=0)["x"]).ravel()
    sol = solve_ik(ROBOT, target, method="cost3", previous=previous)
    assert sol.status == "converged"
    assert np.sum((sol.tendons.ravel() - previous) ** 2) == pytest.approx(
        np.sum((ref - previous) ** 2), rel=1e-3
    )
    np.testing.assert_allclose(sol.tendons.ravel(), ref, atol=2e-4)
