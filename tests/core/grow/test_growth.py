import numpy as np
import pytest

from core import Robot, forward_kinematics
from core.errors import InvalidInput
from core.grow import ArcPath, grow_to_shape, hypothetical_robot, inverted_s


@pytest.fixture(scope="module")
def seed_runs() -> dict[str, object]:
    robot, path = Robot(), inverted_s()
    return {
        m: grow_to_shape(robot, path, method=m, bounds="path_arcs", steps=30)
        for m in ("heuristic", "full", "selective")
    }


def test_every_method_ends_on_the_inverted_s(seed_runs: dict) -> None:
    for result in seed_runs.values():
        final = result.steps[-1]
        assert final.tip_error < 1e-6
        np.testing.assert_allclose(final.arcs[:, 0], 0.16, atol=1e-9)
        np.testing.assert_allclose(final.arcs[:, 1], 4.9087 * 0.16, atol=1e-6)


def test_full_optimization_tracks_the_tip_better_than_the_heuristic(seed_runs: dict) -> None:
    heuristic, full, selective = (seed_runs[m] for m in ("heuristic", "full", "selective"))
    assert full.tip_errors.mean() < 0.5 * heuristic.tip_errors.mean()
    assert full.tip_errors.max() < 3e-3
    assert selective.tip_errors.mean() <= heuristic.tip_errors.mean()
    assert full.path_errors.mean() < heuristic.path_errors.mean()


def test_heuristic_error_falls_with_the_minimum_module_length() -> None:
    robot, path = Robot(), inverted_s()
    errors = [
        grow_to_shape(robot, path, min_module_length=L0, steps=30).tip_errors.mean()
        for L0 in (0.08, 0.04, 0.01)
    ]
    assert errors[0] > errors[1] > errors[2]


def test_physical_bounds_give_executable_tendons() -> None:
    robot = Robot()
    result = grow_to_shape(robot, inverted_s(), method="full", bounds="physical", steps=12)
    for step, backbone in zip(result.steps, result.backbones, strict=True):
        assert step.feasible
        robot.check_tendons(step.tendons)
        # The reported backbone is the robot's own forward kinematics of those tendons.
        T = forward_kinematics(robot, step.tendons)
        np.testing.assert_allclose(backbone[-1], T[:3, 3], atol=1e-9)
    # The physical robot cannot bend 45 degrees towards pi at S = 0.16: some error remains,
    # far less than with the clamped heuristic.
    heuristic = grow_to_shape(robot, inverted_s(), bounds="physical", steps=12)
    assert result.tip_errors.mean() < 0.5 * heuristic.tip_errors.mean()


def test_base_stage_inserts_the_arm() -> None:
    path = ArcPath.from_rows([[0.2, 0.0, 0.0], [0.16, 4.0, 0.0], [0.16, 4.0, 0.0], [0.16, 4.0, 0]])
    result = grow_to_shape(Robot(), path, steps=20, base_stage=0.25)
    assert result.stages[-1] == pytest.approx(0.2)
    assert result.steps[-1].tip_error < 1e-6


def test_bad_options_are_rejected() -> None:
    with pytest.raises(ValueError, match="method"):
        grow_to_shape(Robot(), inverted_s(), method="magic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="min_module_length"):
        hypothetical_robot(Robot(), 0.2)


def test_free_bounds_follow_the_inverted_s_closer_than_the_papers() -> None:
    robot, path = Robot(), inverted_s()
    free = grow_to_shape(robot, path, method="full", bounds="free", steps=30)
    paper = grow_to_shape(robot, path, method="full", bounds="path_arcs", steps=30)
    assert free.bounds == "free"
    assert free.tip_errors.max() < 0.5 * paper.tip_errors.max()
    assert free.tip_errors.max() < 1e-3
    np.testing.assert_allclose(free.arcs[:, :, 0], free.schedule.lengths, atol=1e-12)


def test_unknown_bounds_name_the_field() -> None:
    with pytest.raises(InvalidInput) as info:
        grow_to_shape(Robot(), inverted_s(), bounds="loose")  # type: ignore[arg-type]
    assert info.value.field == "bounds" and "'free'" in str(info.value)
