"""Workspace samples: within the tendon bounds, tips confirmed by forward kinematics, and for
target "axis" every point reached with the asked axis (checked by FK of its tendons)."""

from __future__ import annotations

import numpy as np
import pytest

from core import Robot, forward_kinematics
from core.errors import InvalidInput
from core.workspace import sample_tendons, sample_workspace, tip_batch

ROBOT = Robot()


def test_samples_are_within_the_tendon_bounds_and_repeat_with_the_seed() -> None:
    tendons = sample_tendons(ROBOT, count=2000, seed=3)
    assert tendons.shape == (2000, 3, 3)
    assert np.all(tendons >= ROBOT.tendon_lower) and np.all(tendons <= ROBOT.tendon_upper)
    assert np.array_equal(tendons, sample_tendons(ROBOT, count=2000, seed=3))
    assert not np.array_equal(tendons, sample_tendons(ROBOT, count=2000, seed=4))


def test_position_points_are_the_forward_kinematics_of_in_bound_tendons() -> None:
    found = sample_workspace(ROBOT, target="position", samples=500, seed=1)
    assert found.positions.shape == (500, 3) and found.dexterity.shape == (500,)
    for i in range(0, 500, 50):
        tendons = ROBOT.check_tendons(found.tendons[i])  # raises when out of bounds
        tip = forward_kinematics(ROBOT, tendons)[:3, 3]
        assert np.allclose(found.positions[i], tip, atol=1e-12)
    assert np.all(np.linalg.norm(found.positions, axis=1) <= ROBOT.max_reach + 1e-9)
    assert np.all(found.dexterity > 0)


def test_axis_points_reach_the_axis_within_the_ik_tolerance() -> None:
    axis = np.array([0.0, 0.0, 1.0])
    found = sample_workspace(ROBOT, target="axis", samples=20_000, seed=2)
    assert found.target == "axis" and np.allclose(found.axis, axis)  # type: ignore[arg-type]
    assert 0 < len(found.positions) <= found.candidates < found.samples
    for i in range(0, len(found.positions), max(1, len(found.positions) // 25)):
        T = forward_kinematics(ROBOT, ROBOT.check_tendons(found.tendons[i]))
        assert np.linalg.norm(T[:3, 3] - found.positions[i]) < 1e-5  # 10 µm
        assert np.degrees(np.arccos(min(1.0, T[:3, 2] @ axis))) < 0.01


def test_a_tilted_axis_gives_points_with_that_axis() -> None:
    axis = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    found = sample_workspace(ROBOT, target="axis", axis=[2.0, 0.0, 2.0], samples=20_000)
    assert np.allclose(found.axis, axis)  # type: ignore[arg-type]
    assert len(found.positions) > 0
    tips = tip_batch(ROBOT, found.tendons)
    assert np.all(np.degrees(np.arccos(np.clip(tips.axes @ axis, -1, 1))) < 0.01)
    # Leaning the end plate towards +x takes the tip to +x on average.
    assert found.positions[:, 0].mean() > 0.05


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"target": "axis", "axis": [0.0, 0.0, 0.0]}, "axis"),
        ({"target": "axis", "axis": [np.nan, 0.0, 1.0]}, "axis"),
        ({"target": "position", "axis": [0.0, 0.0, 1.0]}, "axis"),
        ({"target": "elbow"}, "target"),
        ({"target": "axis", "axis_tolerance": 0.0}, "axis_tolerance"),
    ],
)
def test_bad_input_names_the_field(kwargs: dict[str, object], field: str) -> None:
    with pytest.raises(InvalidInput) as info:
        sample_workspace(ROBOT, samples=10, **kwargs)  # type: ignore[arg-type]
    assert info.value.field == field


def test_too_many_samples_names_samples() -> None:
    with pytest.raises(InvalidInput) as info:
        sample_tendons(ROBOT, count=10**9)
    assert info.value.field == "samples"


def test_dexterity_is_the_smallest_singular_value_of_the_position_jacobian() -> None:
    from core import jacobian

    found = sample_workspace(ROBOT, target="position", samples=200, seed=5)
    for i in range(0, 200, 20):
        Jv = jacobian(ROBOT, found.tendons[i])[:3]
        expected = np.linalg.svd(Jv, compute_uv=False).min()
        assert found.dexterity[i] == pytest.approx(expected, rel=1e-9)
