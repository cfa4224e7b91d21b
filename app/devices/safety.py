"""The one gate every tendon command passes on its way to a device."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.devices.base import Device, DeviceState
from app.devices.motion_refused import CollisionRefused, EStopActive
from core.robot import Robot

T = TypeVar("T")

MotionGuard = Callable[[NDArray[np.float64], NDArray[np.float64]], str]
"""``guard(command, previous)`` -> why ``command`` (N, 3) (m) must not be sent after
``previous`` (the last command sent), or "" to send it (e.g. a collision check)."""


class SafetyLayer:
    """Clamps tendon commands to calibrated bounds and a tendon speed limit; holds on e-stop.

    Every command is (1) refused while the e-stop is active (:class:`EStopActive`, nothing is
    sent), (2) rejected if it has the wrong shape or non-finite values, (3) clamped into
    [lower, upper], (4) rate-limited so no tendon target moves faster than ``max_speed`` from
    the previous command (the first command from the measured state), (5) refused if the
    motion guard (:meth:`set_guard`, e.g. the scene's collision check) objects
    (:class:`CollisionRefused`; the arm stays at the last command sent).

    Args:
        device: The device to protect.
        robot: Supplies the default bounds and speed limit.
        lower: Calibrated lower bounds (N, 3) (m); default the robot's.
        upper: Calibrated upper bounds (N, 3) (m); default the robot's.
        max_speed: Tendon speed limit (m/s); default ``robot.actuation.max_tendon_speed``.
        clock: Monotonic clock (s), injectable for tests.
    """

    def __init__(
        self,
        device: Device,
        robot: Robot,
        *,
        lower: ArrayLike | None = None,
        upper: ArrayLike | None = None,
        max_speed: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.device = device
        self.robot = robot
        shape = (robot.n_modules, 3)
        self.lower = (
            np.maximum(robot.tendon_lower, np.broadcast_to(np.asarray(lower, float), shape))
            if lower is not None
            else robot.tendon_lower
        )
        self.upper = (
            np.minimum(robot.tendon_upper, np.broadcast_to(np.asarray(upper, float), shape))
            if upper is not None
            else robot.tendon_upper
        )
        if np.any(self.lower > self.upper):
            raise ValueError("safety: calibrated lower bounds exceed upper bounds")
        self.max_speed = float(
            max_speed if max_speed is not None else robot.actuation.max_tendon_speed
        )
        if not np.isfinite(self.max_speed) or self.max_speed <= 0:
            raise ValueError(f"safety: max_speed must be > 0 m/s, got {self.max_speed}")
        self._clock = clock
        self._lock = threading.Lock()
        self._last: NDArray[np.float64] | None = None
        self._last_time = 0.0
        self._stopped = False
        self._guard: MotionGuard | None = None

    @property
    def estopped(self) -> bool:
        """Whether the e-stop is active (ours or the device's): every command is refused."""
        return self._stopped or self.device.read_state().estopped

    @property
    def stop_latched(self) -> bool:
        """Whether :meth:`estop` was called and not yet :meth:`reset` (whatever the device
        reports)."""
        return self._stopped

    def check_motion(self) -> None:
        """Raise :class:`EStopActive` if nothing may move now (saying so when the arm must be
        homed before the reset)."""
        state = self.device.read_state()
        if self._stopped or state.estopped:
            raise EStopActive(needs_homing=state.needs_homing)

    def set_guard(self, guard: MotionGuard | None) -> None:
        """Check every command with ``guard`` before it is sent (None: no check)."""
        with self._lock:
            self._guard = guard

    def command(self, tendons: ArrayLike) -> NDArray[np.float64]:
        """Send a tendon target after clamping; returns what was actually sent (N, 3) (m).

        Raises:
            EStopActive: the e-stop is active; nothing is sent.
            CollisionRefused: the guard refused the command; nothing is sent.
            ValueError: wrong shape or non-finite values; nothing is sent.
        """
        self.check_motion()
        arr = np.asarray(tendons, dtype=float)
        n = self.robot.n_modules
        if arr.shape == (3 * n,):
            arr = arr.reshape(n, 3)
        if arr.shape != (n, 3):
            raise ValueError(f"tendon command: expected shape ({n}, 3), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("tendon command: values must be finite (got NaN or inf)")
        with self._lock:
            now = self._clock()
            if self._last is None:
                self._last = np.clip(
                    self.device.read_state().measured_tendons, self.lower, self.upper
                )
                self._last_time = now
            step = self.max_speed * max(now - self._last_time, 0.0)
            safe = np.clip(arr, self.lower, self.upper)
            safe = np.clip(safe, self._last - step, self._last + step)
            reason = self._guard(safe, self._last) if self._guard is not None else ""
            if reason:
                self._last_time = now  # the next command is rate-limited from here, too
                raise CollisionRefused(reason)
            self.device.send_tendon_targets(safe)
            self._last, self._last_time = safe, now
            return safe.copy()

    def estop(self) -> None:
        """Stop the device now; the next command restarts from the measured state."""
        with self._lock:
            self._stopped = True
            self.device.stop()
            self._last = None

    def reset(self) -> None:
        """Clear an e-stop; commands resume, rate-limited from the measured state."""
        with self._lock:
            self.device.reset_stop()
            self._stopped = False
            self._last = None

    def restart(self, reset: Callable[[], T]) -> T:
        """Run ``reset`` (a simulator putting its state back, e.g. the physics twin's reset)
        with no command in flight and return what it returns; the next command is
        rate-limited from the measured state it leaves, as after an e-stop reset, so nothing
        is sent far from where the motors are."""
        with self._lock:
            result = reset()
            self._last = None
            return result

    def state(self) -> DeviceState:
        """The device's latest state."""
        return self.device.read_state()
