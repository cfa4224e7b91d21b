"""The tendon motor model: lag, speed and acceleration limits, stops, encoder counts."""

from __future__ import annotations

import numpy as np
import pytest

from core import Robot
from core.control import MotorParams, MotorState, encoder_reading, motor_params, motor_step

PARAMS = MotorParams(
    max_speed=0.05, max_acceleration=0.5, time_constant=0.05, metres_per_count=1.84e-5
)


def run(state: MotorState, target: np.ndarray, seconds: float, dt: float = 0.005) -> MotorState:
    for _ in range(round(seconds / dt)):
        state = motor_step(state, target, dt, params=PARAMS)
    return state


def test_reaches_target_and_settles() -> None:
    state = MotorState.at_rest(np.zeros((3, 3)))
    target = np.full((3, 3), 0.03)
    state = run(state, target, 3.0)
    np.testing.assert_allclose(state.position, target, atol=1e-6)
    np.testing.assert_allclose(state.velocity, 0.0, atol=1e-5)


def test_speed_and_acceleration_limits_hold() -> None:
    state = MotorState.at_rest(np.zeros((1, 3)))
    target = np.array([[0.1, -0.1, 0.0]])
    dt = 0.005
    previous = state.velocity
    for _ in range(400):
        state = motor_step(state, target, dt, params=PARAMS)
        assert np.all(np.abs(state.velocity) <= PARAMS.max_speed + 1e-12)
        accel = np.abs(state.velocity - previous) / dt
        assert np.all(accel <= PARAMS.max_acceleration + 1e-9)
        previous = state.velocity
    # 2 s at <= 0.05 m/s cannot cover 0.1 m.
    assert abs(state.position[0, 0]) < 0.1


def test_small_step_follows_first_order_lag() -> None:
    # A step small enough that no limit engages: after one tau the error is e^-1 of the step.
    params = MotorParams(
        max_speed=10.0, max_acceleration=1e6, time_constant=0.05, metres_per_count=1e-6
    )
    state = MotorState.at_rest(np.zeros(3))
    state = motor_step(state, np.full(3, 1e-3), 0.05, params=params)
    np.testing.assert_allclose(state.position, 1e-3 * (1 - np.exp(-1.0)), rtol=1e-9)


def test_large_dt_does_not_overshoot_without_limits() -> None:
    params = MotorParams(
        max_speed=100.0, max_acceleration=1e9, time_constant=0.01, metres_per_count=1e-6
    )
    state = MotorState.at_rest(np.zeros(2))
    state = motor_step(state, np.array([0.02, -0.02]), 1.0, params=params)
    assert np.all(np.abs(state.position) <= 0.02 + 1e-15)


def test_stops_halt_motion() -> None:
    state = MotorState.at_rest(np.full(3, 0.095))
    for _ in range(200):
        state = motor_step(state, np.full(3, 0.2), 0.01, params=PARAMS, lower=0.0, upper=0.1)
    np.testing.assert_allclose(state.position, 0.1)
    np.testing.assert_allclose(state.velocity, 0.0)


def test_encoder_quantizes_to_whole_counts() -> None:
    robot = Robot()
    mpc = robot.actuation.metres_per_count
    reading = encoder_reading(
        np.array([0.0, 0.4 * mpc, 0.6 * mpc, 10.2 * mpc]), metres_per_count=mpc
    )
    np.testing.assert_allclose(reading, [0.0, 0.0, mpc, 10 * mpc])
    assert motor_params(robot).metres_per_count == pytest.approx(2 * np.pi * 0.006 / 2048)


def test_bad_input_is_rejected() -> None:
    state = MotorState.at_rest(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="shape"):
        motor_step(state, np.zeros(9), 0.01, params=PARAMS)
    with pytest.raises(ValueError, match="finite"):
        motor_step(state, np.full((3, 3), np.nan), 0.01, params=PARAMS)
    with pytest.raises(ValueError, match="dt"):
        motor_step(state, np.zeros((3, 3)), -1.0, params=PARAMS)
    with pytest.raises(ValueError, match="max_speed"):
        MotorParams(max_speed=0.0, max_acceleration=1, time_constant=1, metres_per_count=1)
