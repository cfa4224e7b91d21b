"""Live closed-loop tracking: IK feed-forward + pose feedback, streamed through the safety layer.

A daemon thread waits for each new pose sample (e.g. 120 Hz motion capture), updates the
tendon offset with :func:`core.control.pose_feedback.feedback_step` and sends ``feed_forward +
offset`` through :class:`app.devices.safety.SafetyLayer`. With feedback disabled it streams
the feed-forward alone (open loop), so the toggle is bumpless. Every sample's errors go to a
ring buffer for a live error plot (:meth:`PoseFeedbackLoop.error_history`).
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.devices.base import Device
from app.devices.measurements import MeasuresTip
from app.devices.mocap import PoseSource
from app.devices.safety import SafetyLayer
from app.process.threads import PeriodicThread
from core.control import (
    FeedbackGains,
    ModelMismatch,
    feedback_step,
    pose_errors,
    true_tip_transform,
)
from core.robot import Robot
from core.targets import Target


def mismatched_truth(
    robot: Robot, mismatch: ModelMismatch, device: Device
) -> Callable[[], NDArray[np.float64]]:
    """The true tip pose of a simulated device's arm under ``mismatch`` (for SimulatedMocap)."""

    def truth() -> NDArray[np.float64]:
        return true_tip_transform(robot, mismatch, device.read_state().measured_tendons)

    return truth


def device_truth(
    robot: Robot, mismatch: ModelMismatch, device: Device
) -> Callable[[], NDArray[np.float64]]:
    """What simulated mocap sees: the tip a device measures (the physics twin), else the
    simulated arm under the hand-made ``mismatch`` (the fallback without MuJoCo)."""
    if isinstance(device, MeasuresTip):
        return device.measured_tip
    return mismatched_truth(robot, mismatch, device)


class PoseFeedbackLoop:
    """Tracks a target with IK feed-forward and optional pose feedback.

    Args:
        safety: The safety layer in front of the device; every command goes through it.
        robot: The model robot (the IK's).
        source: Measured tip poses.
        gains: Feedback gains.
        history: Number of error samples kept for plotting.
        clock: Monotonic clock (s), the same as the source's.
    """

    def __init__(
        self,
        safety: SafetyLayer,
        robot: Robot,
        source: PoseSource,
        *,
        gains: FeedbackGains | None = None,
        history: int = 2400,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.safety = safety
        self.robot = robot
        self.source = source
        self.gains = gains or FeedbackGains()
        self._clock = clock
        self._lock = threading.Lock()
        self._target: Target | None = None
        self._feed_forward: NDArray[np.float64] | None = None
        self._offset = np.zeros((robot.n_modules, 3))
        self._enabled = False
        self._last_capture: float | None = None
        self._history: deque[tuple[float, float, float]] = deque(maxlen=history)
        self._worker: PeriodicThread | None = None
        self.last_error: str | None = None

    def set_target(self, target: Target, feed_forward: ArrayLike) -> None:
        """Track ``target``; ``feed_forward`` are its IK tendons (N, 3) (m). Keeps the offset.

        Raises:
            ValueError: bad feed-forward tendons.
        """
        ff = self.robot.check_tendons(feed_forward, name="feed_forward")
        with self._lock:
            self._target, self._feed_forward = target, ff

    @property
    def enabled(self) -> bool:
        """Whether the feedback correction is applied."""
        return self._enabled

    def set_enabled(self, on: bool) -> None:
        """Switch feedback on or off; off clears the correction (pure feed-forward)."""
        with self._lock:
            self._enabled = bool(on)
            if not on:
                self._offset = np.zeros_like(self._offset)
            self._last_capture = None

    @property
    def offset(self) -> NDArray[np.float64]:
        """The current tendon correction (N, 3) (m)."""
        with self._lock:
            return self._offset.copy()

    def error_history(self) -> NDArray[np.float64]:
        """(K, 3) rows of [capture time (s), position error (m), orientation error (rad)]."""
        with self._lock:
            return np.array(self._history, dtype=float).reshape(-1, 3)

    def step(self) -> bool:
        """Process the newest pose sample if there is one; returns whether a command was sent."""
        sample = self.source.latest()
        with self._lock:
            target, ff = self._target, self._feed_forward
            if target is None or ff is None or sample is None:
                return False
            if self._last_capture is not None and sample.captured <= self._last_capture:
                return False
            e_p, e_o = pose_errors(sample.T_base_tip, target)
            self._history.append((sample.captured, e_p, e_o))
            if self._enabled:
                dt = (
                    1.0 / 120.0
                    if self._last_capture is None
                    else min(sample.captured - self._last_capture, 0.1)
                )
                self._offset = feedback_step(
                    self.robot,
                    feed_forward=ff,
                    offset=self._offset,
                    T_measured=sample.T_base_tip,
                    target=target,
                    dt=dt,
                    gains=self.gains,
                )
            self._last_capture = sample.captured
            command = ff + self._offset
        self.safety.command(command)
        return True

    def start(self, *, poll_period: float = 0.002) -> PoseFeedbackLoop:
        """Run :meth:`step` in a daemon thread every ``poll_period`` seconds; returns self."""
        if self._worker is None:

            def keep(exc: Exception) -> None:  # keep serving; the error is shown to the user
                self.last_error = str(exc)

            self._worker = PeriodicThread(
                self.step,
                period=poll_period,
                name="pose-feedback-loop",
                skip=(ValueError,),
                on_error=keep,
            )
        self._worker.start()
        return self

    def close(self) -> None:
        """Stop the thread (the device keeps its last command)."""
        if self._worker is not None:
            self._worker.stop()
