"""The simulated arm: per-tendon motor model stepped in a background thread."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from app.devices.motor_device import MotorDevice
from app.process.threads import StoppableThread
from core.control import MotorParams, MotorState, encoder_reading, motor_step
from core.robot import Robot


class SimulatorDevice(MotorDevice):
    """A tendon-driven arm simulated by :func:`core.control.motor_model.motor_step`.

    After :meth:`connect`, a daemon thread steps every tendon motor towards the latest accepted
    target at ``rate_hz`` and publishes encoder-quantized measurements. An e-stop halts the
    motors where they are and refuses targets until :meth:`reset_stop`.

    Args:
        robot: Supplies tendon bounds and the actuation parameters.
        rate_hz: Simulation and reporting rate (Hz).
        initial: Starting tendon extensions (N, 3) (m); default a straight, compressed arm.
        clock: Monotonic clock (s).
    """

    kind = "sim"

    def __init__(
        self,
        robot: Robot,
        *,
        rate_hz: float = 200.0,
        initial: NDArray[np.float64] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not np.isfinite(rate_hz) or rate_hz <= 0:
            raise ValueError(f"simulator: rate_hz must be > 0, got {rate_hz}")
        self.robot = robot
        self.rate_hz = float(rate_hz)
        self.params = MotorParams.from_actuation(robot.actuation)
        start = robot.check_tendons(
            robot.straight_tendons() if initial is None else initial, name="initial"
        )
        self._clock = clock
        self._lock = threading.Lock()
        self._motors = MotorState.at_rest(start)
        self._target = start.copy()
        self._measured = self._read_encoders(start)
        self._timestamp = clock()
        self._connected = False
        self._estopped = False
        self._led = False
        self._faults: list[str] = []
        self.commands_received = 0
        self._worker = StoppableThread(self._run, name="simulator-device")

    def _read_encoders(self, position: NDArray[np.float64]) -> NDArray[np.float64]:
        return encoder_reading(position, metres_per_count=self.params.metres_per_count)

    def connect(self) -> None:
        """Start the simulation thread (idempotent)."""
        with self._lock:
            if self._worker.running:
                return
            self._connected = True
            self._timestamp = self._clock()
            self._worker.start()

    def _run(self, stop: threading.Event) -> None:
        period = 1.0 / self.rate_hz
        last = self._clock()
        while not stop.wait(period):
            now = self._clock()
            self.step(min(now - last, 10 * period))
            last = now

    def step(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds and publish a measurement."""
        with self._lock:
            target = self._motors.position if self._estopped else self._target
            self._motors = motor_step(
                self._motors,
                target,
                dt,
                params=self.params,
                lower=self.robot.tendon_lower,
                upper=self.robot.tendon_upper,
            )
            self._measured = self._read_encoders(self._motors.position)
            self._timestamp = self._clock()
