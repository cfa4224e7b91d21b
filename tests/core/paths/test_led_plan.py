"""Planning an LED drawing: strokes -> timed, smooth tendon trajectory with LED states."""

from __future__ import annotations

import numpy as np
import pytest

from core import Robot, forward_kinematics
from core.paths import LedPathPlan, default_drawing_plane, plan_led_path, tip_positions

pytestmark = pytest.mark.processes


def _square(robot: Robot, size: float = 0.04) -> np.ndarray:
    plane = default_drawing_plane(robot)
    uv = size * np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    return plane.from_plane(uv - size / 2)


@pytest.fixture(scope="module")
def plan(robot: Robot) -> LedPathPlan:
    plane = default_drawing_plane(robot)
    dash = plane.from_plane(np.array([[-0.03, -0.04], [0.03, -0.04]]))
    return plan_led_path(robot, [_square(robot), dash], tip_speed=0.02, mode="stepwise")


def test_led_is_on_along_strokes_and_off_on_travel(plan: LedPathPlan) -> None:
    assert not plan.led[0]  # travels from the straight arm first
    assert set(np.unique(plan.stroke_index[plan.led])) == {0, 1}
    assert np.all(plan.stroke_index[~plan.led] == -1)
    # Two separate LED-on runs, one per stroke.
    runs = np.flatnonzero(np.diff(plan.led.astype(int)) == 1)
    assert len(runs) == 2


def test_plan_traces_the_path_with_the_led_facing_the_plane(
    robot: Robot, plan: LedPathPlan
) -> None:
    assert plan.reachable
    assert plan.max_deviation < 1e-3
    assert plan.rms_deviation <= plan.max_deviation
    assert np.degrees(plan.max_axis_error) < 0.5
    k = int(np.flatnonzero(plan.led)[3])
    T = forward_kinematics(robot, plan.tendons[k])
    np.testing.assert_allclose(T[:3, 3], plan.tip_positions[k], atol=1e-9)
    assert np.linalg.norm(T[:3, 3] - plan.desired_positions[k]) < 1e-3


def test_plan_respects_the_speed_limits(robot: Robot, plan: LedPathPlan) -> None:
    t = plan.times
    assert t[0] == 0.0 and np.all(np.diff(t) >= 0)
    assert plan.duration == pytest.approx(t[-1])
    dt = np.diff(t)
    moving = dt > 0
    q = plan.tendons.reshape(len(t), -1)
    v = np.abs(np.diff(q, axis=0))[moving] / dt[moving, None]
    assert v.max() <= robot.actuation.max_tendon_speed * (1 + 1e-6)
    assert plan.timing.peak_tendon_acceleration <= robot.actuation.max_tendon_acceleration * (
        1 + 1e-6
    )
    on = plan.led[:-1] & plan.led[1:] & moving
    tip = np.linalg.norm(np.diff(plan.tip_positions, axis=0), axis=1)[on] / dt[on]
    assert tip.max() <= 0.02 * (1 + 1e-6)
    # LED-on length 0.16 m (square) + 0.06 m (dash) at <= 20 mm/s.
    assert plan.path_length == pytest.approx(0.22, rel=1e-6)
    assert plan.duration > plan.path_length / 0.02


def test_whole_mode_is_no_rougher_than_stepwise(robot: Robot) -> None:
    plan = plan_led_path(robot, [_square(robot)], mode="whole", spacing=0.004)
    assert plan.stepwise_smoothness is not None and plan.smoothness_ratio is not None
    assert plan.smoothness <= plan.stepwise_smoothness * (1 + 1e-6)
    assert plan.max_deviation < 1e-3


def test_out_of_reach_points_are_flagged_not_raised(robot: Robot) -> None:
    plane = default_drawing_plane(robot)
    far = plane.from_plane(np.array([[0.0, 0.0], [0.0, 0.35]]))  # runs above the workspace
    plan = plan_led_path(robot, [far], mode="stepwise", spacing=0.01, compare_stepwise=False)
    assert not plan.reachable
    assert len(plan.out_of_reach) > 0
    assert np.all(plan.led[plan.out_of_reach])
    assert plan.out_of_reach_positions[:, 2].min() > plane.origin[2]


@pytest.mark.parametrize(
    ("strokes", "message"),
    [
        ([], "empty"),
        ([[[0.2, 0.0, 0.1]], [[50.0, 0.0, 0.0], [51.0, 0.0, 0.0]]], r"strokes\[1\]\[0\].*reach"),
        ([[[0.2, 0.0]]], r"shape"),
    ],
)
def test_bad_strokes_get_clear_errors(robot: Robot, strokes: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        plan_led_path(robot, strokes)


def test_a_path_needing_too_many_samples_is_rejected(robot: Robot) -> None:
    long = _square(robot, size=0.1)
    with pytest.raises(ValueError, match="at most 10000"):
        plan_led_path(robot, [long] * 20, spacing=0.0005)


def test_batched_tip_positions_match_forward_kinematics(robot: Robot, plan: LedPathPlan) -> None:
    q = plan.tendons[::50]
    expected = np.array([forward_kinematics(robot, x)[:3, 3] for x in q])
    np.testing.assert_allclose(tip_positions(robot, q), expected, atol=1e-12)
    assert tip_positions(robot, np.zeros((0, 3, 3))).shape == (0, 3)


def test_a_dot_lights_the_led_for_dot_time(robot: Robot) -> None:
    plane = default_drawing_plane(robot)
    dot = plane.from_plane(np.array([[0.0, 0.0]]))
    plan = plan_led_path(robot, [dot], mode="stepwise", compare_stepwise=False, dot_time=0.4)
    on = np.flatnonzero(plan.led)
    assert len(on) == 2
    assert plan.times[on[1]] - plan.times[on[0]] == pytest.approx(0.4, abs=1e-6)
    assert plan.max_deviation < 1e-3
