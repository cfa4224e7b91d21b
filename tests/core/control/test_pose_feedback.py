"""Jacobian pose feedback on top of IK feed-forward removes model-mismatch error."""

import math

import numpy as np
import pytest

from core import Robot, Target, forward_kinematics, solve_ik
from core.control import (
    FeedbackGains,
    ModelMismatch,
    feedback_step,
    pose_errors,
    task_error,
    task_jacobian,
    true_tip_transform,
)

pytestmark = pytest.mark.processes

ROBOT = Robot()
LEVEL = Target(position=np.array([0.03, 0.02, 0.36]), axis=np.array([0.0, 0.0, 1.0]))


@pytest.fixture(scope="module")
def feed_forward() -> np.ndarray:
    solution = solve_ik(ROBOT, LEVEL)
    assert solution.status == "converged"
    return solution.tendons


def close_loop(
    ff: np.ndarray, target: Target, mismatch: ModelMismatch, seconds: float, gains: FeedbackGains
) -> tuple[np.ndarray, list[tuple[float, float]]]:
    offset, history = np.zeros_like(ff), []
    for _ in range(round(seconds * 120)):
        T = true_tip_transform(ROBOT, mismatch, ff + offset)
        history.append(pose_errors(T, target))
        offset = feedback_step(
            ROBOT,
            feed_forward=ff,
            offset=offset,
            T_measured=T,
            target=target,
            dt=1 / 120,
            gains=gains,
        )
    return offset, history


def test_feedback_removes_mismatch_error_that_open_loop_ik_leaves(feed_forward: np.ndarray) -> None:
    mismatch = ModelMismatch.random(ROBOT, max_slack=0.003, sag_compliance=0.08, seed=2)
    open_p, open_o = pose_errors(true_tip_transform(ROBOT, mismatch, feed_forward), LEVEL)
    assert open_p > 0.004, "the mismatch should give open-loop IK a visible error"
    _, history = close_loop(feed_forward, LEVEL, mismatch, 2.0, FeedbackGains())
    final_p, final_o = history[-1]
    assert final_p < open_p / 20 and final_p < 0.0005
    assert final_o < max(open_o / 5, math.radians(0.05))


def test_position_error_decays_monotonically_for_moderate_gain(feed_forward: np.ndarray) -> None:
    mismatch = ModelMismatch.random(ROBOT, seed=4)
    _, history = close_loop(feed_forward, LEVEL, mismatch, 1.0, FeedbackGains(position_gain=2.0))
    errors = np.array([p for p, _ in history])
    assert np.all(np.diff(errors) <= 1e-6)


def test_perfect_model_needs_no_correction(feed_forward: np.ndarray) -> None:
    T = forward_kinematics(ROBOT, feed_forward)
    offset = feedback_step(
        ROBOT,
        feed_forward=feed_forward,
        offset=np.zeros((3, 3)),
        T_measured=T,
        target=LEVEL,
        dt=0.01,
    )
    assert np.abs(offset).max() < 1e-6


@pytest.mark.parametrize("kind", ["position", "position_axis", "pose"])
def test_task_jacobian_matches_finite_differences_of_task_error(kind: str) -> None:
    q = np.array([[0.02, 0.05, 0.03], [0.06, 0.01, 0.04], [0.03, 0.03, 0.07]])
    T0 = forward_kinematics(ROBOT, q)
    target = Target.from_transform(T0).with_kind(kind)  # type: ignore[arg-type]
    gains = FeedbackGains(position_gain=1.0, orientation_gain=1.0)
    J = task_jacobian(ROBOT, q, T0, target, gains=gains)
    h = 1e-6
    numeric = np.empty_like(J)
    for k in range(9):
        dq = np.zeros(9)
        dq[k] = h
        e_plus = task_error(forward_kinematics(ROBOT, q.ravel() + dq), target, gains=gains)
        e_minus = task_error(forward_kinematics(ROBOT, q.ravel() - dq), target, gains=gains)
        numeric[:, k] = -(e_plus - e_minus) / (2 * h)  # error = desired - measured
    assert np.allclose(J, numeric, atol=1e-5)


def test_offset_is_limited_and_command_stays_in_bounds(feed_forward: np.ndarray) -> None:
    far = np.eye(4)
    far[:3, 3] = [0.3, 0.3, 0.1]
    offset = np.zeros((3, 3))
    gains = FeedbackGains(max_offset=0.005)
    for _ in range(200):
        offset = feedback_step(
            ROBOT,
            feed_forward=feed_forward,
            offset=offset,
            T_measured=far,
            target=LEVEL,
            dt=0.01,
            gains=gains,
        )
    assert np.abs(offset).max() <= 0.005 + 1e-12
    command = feed_forward + offset
    assert np.all(command >= -1e-12) and np.all(command <= 0.1 + 1e-12)


def test_bad_input_is_refused(feed_forward: np.ndarray) -> None:
    T = forward_kinematics(ROBOT, feed_forward)
    kwargs = {"feed_forward": feed_forward, "offset": np.zeros((3, 3)), "target": LEVEL}
    with pytest.raises(ValueError, match="dt"):
        feedback_step(ROBOT, T_measured=T, dt=0.0, **kwargs)
    with pytest.raises(ValueError, match="4x4"):
        feedback_step(ROBOT, T_measured=np.eye(3), dt=0.01, **kwargs)
    with pytest.raises(ValueError, match="offset"):
        feedback_step(
            ROBOT,
            feed_forward=feed_forward,
            offset=np.zeros(4),
            T_measured=T,
            target=LEVEL,
            dt=0.01,
        )
    with pytest.raises(ValueError, match="position_gain"):
        FeedbackGains(position_gain=-1.0)
