"""Playback of a tendon trajectory: play / pause / scrub / speed over (K, N, 3) samples."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput


@dataclass(frozen=True)
class PlaybackStatus:
    """Where a playback is.

    Attributes:
        step: Current (fractional) step index in [0, K - 1].
        steps: Number of samples K.
        playing: Whether time advances the step.
        speed: Playback speed factor (1 = real time).
        dt: Seconds per step at speed 1.
        name: What is playing.
    """

    step: float
    steps: int
    playing: bool
    speed: float
    dt: float
    name: str

    @property
    def finished(self) -> bool:
        """Whether the last sample is reached."""
        return self.step >= self.steps - 1


class TrajectoryPlayback:
    """A tendon trajectory sampled in time with linear interpolation between steps.

    Thread-safe: the GUI scrubs and pauses while the control loop advances it.

    Args:
        tendons: Samples (K, N, 3) (m), K >= 1.
        dt: Seconds per step at speed 1 (> 0).
        name: A label for the GUI and the REST state.
    """

    def __init__(self, tendons: ArrayLike, *, dt: float, name: str = "trajectory") -> None:
        samples = np.asarray(tendons, dtype=float)
        if samples.ndim != 3 or samples.shape[0] < 1 or samples.shape[2] != 3:
            raise InvalidInput(
                "playback", f"tendons must have shape (K, N, 3), got {samples.shape}"
            )
        if not np.all(np.isfinite(samples)):
            raise InvalidInput("playback", "tendons must be finite (got NaN or inf)")
        if not np.isfinite(dt) or dt <= 0:
            raise InvalidInput("playback", f"dt must be a finite number > 0 s, got {dt}")
        self.tendons = samples
        self.dt = float(dt)
        self.name = name
        self._lock = threading.Lock()
        self._step = 0.0
        self._playing = True
        self._speed = 1.0

    @property
    def steps(self) -> int:
        """Number of samples K."""
        return len(self.tendons)

    def advance(self, elapsed: float) -> None:
        """Move on by ``elapsed`` seconds of wall time if playing; stops at the end."""
        with self._lock:
            if self._playing:
                self._step = min(self._step + elapsed * self._speed / self.dt, self.steps - 1.0)
                if self._step >= self.steps - 1:
                    self._playing = False

    def sample(self) -> NDArray[np.float64]:
        """Tendons (N, 3) (m) at the current step, interpolated."""
        with self._lock:
            step = self._step
        lo = int(np.floor(step))
        hi = min(lo + 1, self.steps - 1)
        w = step - lo
        return (1.0 - w) * self.tendons[lo] + w * self.tendons[hi]

    def play(self) -> None:
        """Resume; from the start if at the end."""
        with self._lock:
            if self._step >= self.steps - 1:
                self._step = 0.0
            self._playing = True

    def pause(self) -> None:
        """Hold the current step."""
        with self._lock:
            self._playing = False

    def seek(self, step: float) -> None:
        """Jump to ``step`` (clamped into [0, K - 1])."""
        if not np.isfinite(step):
            raise InvalidInput("playback", f"step must be finite, got {step}")
        with self._lock:
            self._step = float(np.clip(step, 0.0, self.steps - 1.0))

    def set_speed(self, speed: float) -> None:
        """Set the speed factor (> 0)."""
        if not np.isfinite(speed) or speed <= 0:
            raise InvalidInput("playback", f"speed must be a finite number > 0, got {speed}")
        with self._lock:
            self._speed = float(speed)

    def led_on(self) -> bool | None:
        """LED state this playback asks for now; None: it does not drive the LED."""
        return None

    def status(self) -> PlaybackStatus:
        """A snapshot of where the playback is."""
        with self._lock:
            return PlaybackStatus(
                step=self._step,
                steps=self.steps,
                playing=self._playing,
                speed=self._speed,
                dt=self.dt,
                name=self.name,
            )
