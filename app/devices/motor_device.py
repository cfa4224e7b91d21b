"""What every simulated device with motors shares: the command latch and the e-stop.

A subclass owns the motors (``_motors``), steps them in its own thread (``_worker``) and keeps
the latest encoder reading (``_measured``, ``_timestamp``); this base accepts targets, reports
the state and holds the motors on an e-stop.
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import NDArray

from app.devices.base import Device, DeviceState
from app.devices.stop_reason import StopReason
from app.process.threads import StoppableThread
from core.control import MotorState
from core.robot import Robot

MAX_FAULTS = 20
"""Fault lines kept (oldest dropped)."""

ESTOP_PRESSED = StopReason("estop", "E-stop pressed; reset the e-stop to move again.")


class MotorDevice(Device):
    """A :class:`Device` whose tendons are driven by simulated motors.

    Subclasses set, in ``__init__``: ``robot``, ``_lock``, ``_motors``, ``_target``,
    ``_measured``, ``_timestamp``, ``_connected``, ``_estopped``, ``_led``, ``_faults``,
    ``commands_received`` and ``_worker``.
    """

    robot: Robot
    commands_received: int
    _lock: threading.Lock
    _motors: MotorState
    _target: NDArray[np.float64]
    _measured: NDArray[np.float64]
    _timestamp: float
    _connected: bool
    _estopped: bool
    _led: bool
    _faults: list[str]
    _worker: StoppableThread

    def send_tendon_targets(self, tendons: NDArray[np.float64]) -> None:
        """Accept new targets (N, 3) (m); ignored (and logged as a fault) while e-stopped.

        Raises:
            ValueError: wrong shape, non-finite or out-of-bound targets; nothing changes.
        """
        target = self.robot.check_tendons(tendons, name="tendon targets")
        with self._lock:
            if self._estopped:
                self._add_fault("command ignored: e-stop is active")
                return
            self._target = target
            self.commands_received += 1

    def read_state(self) -> DeviceState:
        """The latest encoder measurement."""
        with self._lock:
            return DeviceState(
                measured_tendons=self._measured.copy(),
                commanded_tendons=self._target.copy(),
                timestamp=self._timestamp,
                connected=self._connected,
                estopped=self._estopped,
                led=self._led,
                faults=tuple(self._faults),
                why=(ESTOP_PRESSED,) if self._estopped else (),
            )

    def set_led(self, on: bool) -> None:
        """Switch the tip LED."""
        with self._lock:
            self._led = bool(on)

    def stop(self) -> None:
        """E-stop: the motors halt where they are; targets are refused until reset."""
        with self._lock:
            self._estopped = True
            self._motors = MotorState.at_rest(self._motors.position)
            self._target = self._motors.position.copy()

    def reset_stop(self) -> None:
        """Clear the e-stop; the target becomes the current motor position."""
        with self._lock:
            self._estopped = False
            self._target = np.clip(
                self._motors.position, self.robot.tendon_lower, self.robot.tendon_upper
            )

    def close(self) -> None:
        """Halt the motors and stop the device's thread."""
        self.stop()
        self._worker.stop()
        with self._lock:
            self._connected = False

    def _add_fault(self, message: str) -> None:
        if not self._faults or self._faults[-1] != message:
            self._faults.append(message)
            del self._faults[:-MAX_FAULTS]
