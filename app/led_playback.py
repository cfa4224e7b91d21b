"""Playback of an LED drawing plan: the timed tendon trajectory plus the LED switching.

The plan's non-uniform samples are resampled at a fixed step for the control loop (linear
interpolation); the LED track is the plan's LED state per resampled step. The LED is switched
``led_delay`` seconds of *wall time* after the path says (the motors' lag does not scale with
the playback speed), and is off whenever the playback is paused or finished.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from app.led_exports import led_at
from app.playback import TrajectoryPlayback
from core.led_path_plan import LedPathPlan
from core.path_timing import uniform_samples

PLAYBACK_DT = 0.02
"""Resampling step of a plan for playback (s): finer than the 30 Hz control loop."""


class LedPlayback(TrajectoryPlayback):
    """A tendon trajectory with an LED track.

    Args:
        tendons: Samples (K, N, 3) (m) every ``dt`` seconds.
        led: LED state per sample (K,) as the path says (no delay applied).
        dt: Seconds per step at speed 1 (> 0).
        led_delay: How much later than the path the LED switches (s of wall time), in [0, 1].
        name: A label for the GUI and the REST state.
    """

    def __init__(
        self,
        tendons: ArrayLike,
        *,
        led: ArrayLike,
        dt: float,
        led_delay: float = 0.0,
        name: str = "LED drawing",
    ) -> None:
        super().__init__(tendons, dt=dt, name=name)
        track = np.asarray(led)
        if track.shape != (self.steps,):
            raise ValueError(f"playback: led must have shape ({self.steps},), got {track.shape}")
        if not (math.isfinite(led_delay) and 0.0 <= led_delay <= 1.0):
            raise ValueError(f"playback: led_delay must be in [0, 1] s, got {led_delay}")
        self.led = track.astype(bool)
        self.led_delay = float(led_delay)

    @classmethod
    def from_plan(
        cls, plan: LedPathPlan, *, dt: float = PLAYBACK_DT, name: str = "LED drawing"
    ) -> LedPlayback:
        """Resample ``plan`` every ``dt`` s; the LED delay is the plan's ``led_delay``."""
        t, tendons = uniform_samples(plan.times, plan.tendons, dt=dt)
        return cls(tendons, led=led_at(plan, t), dt=dt, led_delay=plan.led_delay, name=name)

    @property
    def duration(self) -> float:
        """Length of the trajectory at speed 1 (s)."""
        return (self.steps - 1) * self.dt

    def led_on(self) -> bool:
        """Whether the LED should be on now: playing, and on at ``led_delay`` s ago."""
        status = self.status()
        if not status.playing:
            return False
        step = status.step - self.led_delay * status.speed / self.dt
        if step < 0.0:
            return False
        return bool(self.led[min(math.floor(step), self.steps - 1)])
