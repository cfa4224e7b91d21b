"""The safety layer: out-of-bound, too-fast and NaN commands never reach the device."""

from __future__ import annotations

import numpy as np
import pytest
from origami_testing import SteppedClock

from app.devices.safety import SafetyLayer
from app.devices.simulator import SimulatorDevice
from core import Robot


def make() -> tuple[Robot, SimulatorDevice, SafetyLayer, SteppedClock]:
    robot = Robot()
    clock = SteppedClock()
    sim = SimulatorDevice(robot)
    return robot, sim, SafetyLayer(sim, robot, clock=clock), clock


def test_out_of_bound_commands_are_clamped_before_the_device() -> None:
    robot, sim, safety, clock = make()
    for value in (-0.5, 0.5, 10.0):
        clock.now += 100.0  # no speed limit in play
        sent = safety.command(np.full((3, 3), value))
        got = sim.read_state().commanded_tendons
        np.testing.assert_allclose(got, sent)
        assert np.all(got >= robot.tendon_lower) and np.all(got <= robot.tendon_upper)


def test_too_fast_commands_are_rate_limited() -> None:
    robot, sim, safety, clock = make()
    safety.command(robot.straight_tendons())
    clock.now += 0.1
    safety.command(np.full((3, 3), 0.1))
    step = np.abs(sim.read_state().commanded_tendons).max()
    assert step == pytest.approx(robot.actuation.max_tendon_speed * 0.1)


def test_nan_and_misshapen_commands_never_reach_the_device() -> None:
    _, sim, safety, clock = make()
    safety.command(np.zeros((3, 3)))  # the first command starts from the measured state
    clock.now += 1.0
    safety.command(np.full((3, 3), 0.02))
    before = sim.commands_received
    bad = np.full((3, 3), 0.03)
    bad[1, 2] = np.nan
    for command in (bad, np.full((3, 3), np.inf), np.zeros((2, 3)), np.zeros(4)):
        clock.now += 1.0
        with pytest.raises(ValueError):
            safety.command(command)
    assert sim.commands_received == before
    np.testing.assert_allclose(sim.read_state().commanded_tendons, 0.02)


def test_estop_reaches_the_device_and_restarts_from_measured() -> None:
    _, sim, safety, clock = make()
    clock.now += 1.0
    safety.command(np.full((3, 3), 0.02))
    safety.estop()
    assert sim.read_state().estopped
    safety.reset()
    clock.now += 0.01
    sent = safety.command(np.full((3, 3), 0.1))
    assert np.abs(sent - sim.read_state().measured_tendons).max() <= 0.05 * 0.01 + 1e-9
