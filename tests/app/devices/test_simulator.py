"""The simulator device: it moves towards commands under its motor limits and reports encoders."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.devices.simulator import SimulatorDevice
from core import Robot


def settle(sim: SimulatorDevice, seconds: float, dt: float = 0.005) -> None:
    for _ in range(round(seconds / dt)):
        sim.step(dt)


def test_moves_to_the_command_and_reports_quantized_measurements() -> None:
    robot = Robot()
    sim = SimulatorDevice(robot)
    target = np.array([[0.01, 0.02, 0.03]] * 3)
    sim.send_tendon_targets(target)
    settle(sim, 3.0)
    state = sim.read_state()
    mpc = robot.actuation.metres_per_count
    np.testing.assert_allclose(state.measured_tendons, target, atol=mpc)
    counts = state.measured_tendons / mpc
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-6)
    np.testing.assert_allclose(state.commanded_tendons, target)


def test_motion_respects_the_speed_limit() -> None:
    robot = Robot()
    sim = SimulatorDevice(robot)
    sim.send_tendon_targets(np.full((3, 3), 0.1))
    settle(sim, 0.5)
    moved = sim.read_state().measured_tendons
    assert np.all(moved <= robot.actuation.max_tendon_speed * 0.5 + 1e-4)
    assert np.all(moved > 0.0)


def test_estop_halts_and_refuses_commands_until_reset() -> None:
    sim = SimulatorDevice(Robot())
    sim.send_tendon_targets(np.full((3, 3), 0.05))
    settle(sim, 0.2)
    sim.stop()
    held = sim.read_state().measured_tendons
    sim.send_tendon_targets(np.full((3, 3), 0.1))
    settle(sim, 1.0)
    state = sim.read_state()
    assert state.estopped
    np.testing.assert_allclose(state.measured_tendons, held)
    assert any("e-stop" in f for f in state.faults)
    sim.reset_stop()
    sim.send_tendon_targets(np.full((3, 3), 0.1))
    settle(sim, 0.2)
    assert np.all(sim.read_state().measured_tendons > held)


def test_background_thread_reports_at_its_rate() -> None:
    sim = SimulatorDevice(Robot(), rate_hz=200.0)
    sim.connect()
    try:
        sim.send_tendon_targets(np.full((3, 3), 0.02))
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and sim.read_state().measured_tendons.max() < 0.005:
            time.sleep(0.02)
        state = sim.read_state()
        assert state.connected
        assert state.measured_tendons.max() >= 0.005
    finally:
        sim.close()
    assert not sim.read_state().connected


def test_led_flag_and_bad_commands() -> None:
    sim = SimulatorDevice(Robot())
    sim.set_led(True)
    assert sim.read_state().led
    with pytest.raises(ValueError, match="outside"):
        sim.send_tendon_targets(np.full((3, 3), 0.5))
    with pytest.raises(ValueError, match="shape"):
        sim.send_tendon_targets(np.zeros((2, 3)))
    np.testing.assert_allclose(sim.read_state().commanded_tendons, 0.0)
