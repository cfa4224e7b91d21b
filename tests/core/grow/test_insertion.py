import numpy as np
import pytest

from core import Robot
from core.grow import PlannerOptions, plan_insertion


def plate_with_hole(points: np.ndarray) -> np.ndarray:
    """Signed distance to a 2 cm plate at z in [0.28, 0.30] with a 14 cm square hole at x=y=0.

    A plate is the union of four boxes around the hole (exact box distances).
    """
    boxes = [
        (np.array([0.2 + 0.07, 0.0, 0.29]), np.array([0.2, 0.5, 0.01])),
        (np.array([-0.2 - 0.07, 0.0, 0.29]), np.array([0.2, 0.5, 0.01])),
        (np.array([0.0, 0.2 + 0.07, 0.29]), np.array([0.07, 0.2, 0.01])),
        (np.array([0.0, -0.2 - 0.07, 0.29]), np.array([0.07, 0.2, 0.01])),
    ]
    out = np.full(points.shape[0], np.inf)
    for c, h in boxes:
        q = np.abs(points - c) - h
        d = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(axis=1), 0)
        out = np.minimum(out, d)
    return out


def test_plans_through_a_hole_without_collision() -> None:
    robot = Robot()
    goal = np.array([0.08, 0.0, 0.42])
    plan = plan_insertion(
        robot, plate_with_hole, goal, options=PlannerOptions(growth_method="heuristic")
    )
    assert plan.status == "ok"
    assert plan.tip_error <= 0.005
    assert plan.path_clearance.min() >= 0.0
    assert plan.growth_clearance.min() >= 0.0
    # The path ends at the goal and is made of feasible module arcs.
    np.testing.assert_allclose(plan.path.points_at([plan.path.total_length])[0], goal, atol=0.005)
    robot.check_tendons(plan.tendons)


def test_unreachable_goal_is_reported_not_raised() -> None:
    plan = plan_insertion(
        Robot(),
        plate_with_hole,
        np.array([0.0, 0.0, 2.0]),
        options=PlannerOptions(growth_method="heuristic", refine=2, starts=8),
    )
    assert plan.status == "unreachable"


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="goal"):
        plan_insertion(Robot(), plate_with_hole, [0, 0])
    with pytest.raises(ValueError, match="clearance"):
        plan_insertion(Robot(), lambda p: np.zeros(2), [0, 0, 0.4])
