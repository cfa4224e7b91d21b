"""Live loop: simulator + mismatched plant seen by simulated mocap; feedback removes the error."""

from __future__ import annotations

import time

import numpy as np
from origami_testing import wait_for

from app.devices.mocap import SimulatedMocap
from app.devices.safety import SafetyLayer
from app.devices.simulator import SimulatorDevice
from app.live.pose_feedback_loop import PoseFeedbackLoop, mismatched_truth
from core import Robot, Target, solve_ik
from core.control import ModelMismatch

ROBOT = Robot()
TARGET = Target(position=np.array([0.02, 0.0, 0.33]), axis=np.array([0.0, 0.0, 1.0]))


def recent_position_error(loop: PoseFeedbackLoop, seconds: float = 0.3) -> float:
    history = loop.error_history()
    recent = history[history[:, 0] >= history[-1, 0] - seconds]
    return float(np.median(recent[:, 1]))


def history_span(loop: PoseFeedbackLoop) -> float:
    """The capture time the loop's error history covers (s)."""
    history = loop.error_history()
    return float(history[-1, 0] - history[0, 0]) if len(history) else 0.0


def test_feedback_toggle_removes_the_open_loop_error() -> None:
    ff = solve_ik(ROBOT, TARGET).tendons
    device = SimulatorDevice(ROBOT, initial=ff)
    device.connect()
    mismatch = ModelMismatch.random(ROBOT, max_slack=0.003, sag_compliance=0.08, seed=5)
    mocap = SimulatedMocap().start(mismatched_truth(ROBOT, mismatch, device))
    loop = PoseFeedbackLoop(SafetyLayer(device, ROBOT), ROBOT, mocap)
    try:
        loop.set_target(TARGET, ff)
        loop.start()
        wait_for(lambda: history_span(loop) >= 0.6, what="0.6 s of pose samples")
        open_loop = recent_position_error(loop)
        assert open_loop > 0.004
        loop.set_enabled(True)
        end = time.monotonic() + 8.0
        while time.monotonic() < end and recent_position_error(loop) > 0.001:
            time.sleep(0.05)
        assert recent_position_error(loop) < 0.001
        assert np.abs(loop.offset).max() > 0.0
        loop.set_enabled(False)
        assert np.all(loop.offset == 0.0)
        assert loop.last_error is None
    finally:
        loop.close()
        mocap.close()
        device.close()
