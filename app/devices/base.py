"""The interface every tendon device implements (simulator, serial hardware link)."""

from __future__ import annotations

import abc
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from app.devices.stop_reason import StopReason


@dataclass(frozen=True, eq=False)
class DeviceState:
    """A snapshot of what a device reports.

    Attributes:
        measured_tendons: Measured tendon extensions (N, 3) (m).
        commanded_tendons: Last tendon targets the device accepted (N, 3) (m).
        timestamp: Monotonic time of the measurement (s).
        connected: Whether the link is up.
        estopped: Whether the device is stopped and refusing motion.
        led: LED state at the tip.
        faults: Human-readable fault descriptions, newest last.
        why: Why the device refuses motion (empty unless ``estopped``).
        needs_homing: Whether the encoders' zero must be confirmed (the arm homed) before
            the device may move again: its bridge restarted since the first connection.
    """

    measured_tendons: NDArray[np.float64]
    commanded_tendons: NDArray[np.float64]
    timestamp: float
    connected: bool
    estopped: bool
    led: bool = False
    faults: tuple[str, ...] = field(default_factory=tuple)
    why: tuple[StopReason, ...] = field(default_factory=tuple)
    needs_homing: bool = False


class Device(abc.ABC):
    """A tendon-driven arm, real or simulated.

    Commands must reach a device only through :class:`app.devices.safety.SafetyLayer`, which
    clamps them to the robot's calibrated bounds and tendon speed limit.
    """

    kind: str = "device"

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link and start reporting state."""

    @abc.abstractmethod
    def send_tendon_targets(self, tendons: NDArray[np.float64]) -> None:
        """Send new tendon targets (N, 3) (m); already clamped by the safety layer."""

    @abc.abstractmethod
    def read_state(self) -> DeviceState:
        """The latest reported state."""

    @abc.abstractmethod
    def set_led(self, on: bool) -> None:
        """Switch the tip LED."""

    @abc.abstractmethod
    def stop(self) -> None:
        """E-stop: hold position and refuse motion until :meth:`reset_stop`."""

    @abc.abstractmethod
    def reset_stop(self) -> None:
        """Clear an e-stop; motion resumes from the measured position."""

    @abc.abstractmethod
    def close(self) -> None:
        """Stop the device and release the link."""
