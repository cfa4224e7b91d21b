import numpy as np
import pytest

from core import Robot
from core.errors import InvalidInput
from core.grow import check_bounds, compiled_grow_step, desired_backbone, inverted_s, optimize_step


def test_recovers_a_reachable_shape_from_a_straight_start() -> None:
    robot = Robot()
    path = inverted_s()
    lengths = np.full(3, 0.16)
    desired = desired_backbone(path, 0.0, lengths, points_per_module=10)
    kernel = compiled_grow_step(3, 10, "path_arcs")
    lower = np.ravel(np.stack([lengths, np.zeros(3), np.zeros(3)], 1))
    upper = np.ravel(np.stack([lengths, np.full(3, 4.9087), np.full(3, np.pi)], 1))
    start = np.ravel(np.stack([lengths, np.full(3, 2.0), [0.3, 2.8, 2.8]], 1))
    params = np.concatenate([robot.min_lengths, robot.radii])
    result = optimize_step(kernel, start, lower, upper, desired, params)
    assert result.tip_error < 1e-6
    np.testing.assert_allclose(result.variables[1::3], 4.9087, atol=1e-4)


def test_fixed_variables_do_not_move() -> None:
    robot = Robot()
    path = inverted_s()
    lengths = np.full(3, 0.16)
    desired = desired_backbone(path, 0.0, lengths, points_per_module=10)
    kernel = compiled_grow_step(3, 10, "physical")
    lower, upper = robot.tendon_lower.ravel(), robot.tendon_upper.ravel()
    start = np.full(9, 0.05)
    free = np.array([0, 0, 0, 1, 1, 1, 0, 0, 0], float)
    params = np.concatenate([robot.min_lengths, robot.radii])
    result = optimize_step(kernel, start, lower, upper, desired, params, free=free)
    np.testing.assert_allclose(result.variables[free == 0], 0.05)
    assert np.all(result.variables >= lower) and np.all(result.variables <= upper)


@pytest.mark.parametrize("name", ["path_arcs", "paper", "seed"])
def test_the_path_arcs_bounds_answer_to_their_other_names(name: str) -> None:
    assert check_bounds(name) == "path_arcs"


def test_unknown_bounds_are_refused_naming_bounds_and_the_choices() -> None:
    with pytest.raises(InvalidInput) as info:
        check_bounds("loose")
    assert info.value.field == "bounds" and "'path_arcs'" in str(info.value)
