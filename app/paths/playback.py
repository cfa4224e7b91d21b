"""Playback of an LED drawing plan: the timed tendon trajectory plus the LED switching.

The plan's non-uniform samples are re-timed for the chosen speed (never faster than the tendon
speed limit), resampled at a fixed step for the control loop (linear interpolation), and carry
the plan's LED state per step. The LED is switched ``led_delay`` seconds of wall time after the
path says (the motors' lag), and is off whenever the playback is paused or finished. Play it at
playback speed 1: the speed is built into the timing.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike

from app.live.playback import TrajectoryPlayback
from app.paths.exports import led_at
from core.errors import InvalidInput
from core.paths import LedPathPlan, uniform_samples

PLAYBACK_DT = 0.02
"""Resampling step of a plan for playback (s): finer than the 30 Hz control loop."""
MAX_ADVANCE = 0.05
"""Most wall time one control-loop iteration may advance a drawing by (s): 1.5 periods at
30 Hz."""
SPEED_MARGIN = 0.9
"""Fraction of the tendon speed limit a sped-up playback may use (the safety layer clamps at
the limit itself, and a clamped command would put the arm behind the LED)."""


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
            raise InvalidInput(
                "playback", f"led must have shape ({self.steps},), got {track.shape}"
            )
        if not (math.isfinite(led_delay) and 0.0 <= led_delay <= 1.0):
            raise InvalidInput("playback", f"led_delay must be in [0, 1] s, got {led_delay}")
        self.led = track.astype(bool)
        self.led_delay = float(led_delay)

    @classmethod
    def from_plan(
        cls,
        plan: LedPathPlan,
        *,
        max_tendon_speed: float,
        speed: float = 1.0,
        start: ArrayLike | None = None,
        dt: float = PLAYBACK_DT,
        name: str = "LED drawing",
    ) -> LedPlayback:
        """Resample ``plan`` every ``dt`` s, re-timed for ``speed`` (1 = as planned).

        Every segment takes ``1 / speed`` of its planned time but never less than the tendon
        speed limit allows, so the commands stay feasible and the LED stays in step with the
        arm at any speed. With ``start`` (N, 3) (m), a tendon-space move (LED off) from there
        to the plan's first sample is put in front.

        Raises:
            ValueError: a bad speed, speed limit or start.
        """
        if not (math.isfinite(speed) and 0.0 < speed <= 100.0):
            raise InvalidInput("playback", f"speed must be in (0, 100], got {speed}")
        if not (math.isfinite(max_tendon_speed) and max_tendon_speed > 0):
            raise InvalidInput("playback", f"max_tendon_speed must be > 0, got {max_tendon_speed}")
        v = SPEED_MARGIN * max_tendon_speed
        q = plan.tendons
        steps = np.abs(np.diff(q, axis=0)).reshape(len(q) - 1, -1).max(axis=1, initial=0.0)
        durations = np.maximum(np.diff(plan.times) / speed, steps / v)
        times = np.concatenate([[0.0], np.cumsum(durations)])
        t, tendons = uniform_samples(times, q, dt=dt)
        led = led_at(dataclasses.replace(plan, times=times), t)
        if start is not None:
            q0 = np.asarray(start, dtype=float)
            if q0.shape != q.shape[1:] or not np.all(np.isfinite(q0)):
                raise InvalidInput("playback", f"start must be finite of shape {q.shape[1:]}")
            travel = float(np.abs(q[0] - q0).max()) / v
            if travel > dt:
                count = math.ceil(travel / dt)
                w = np.linspace(0.0, 1.0, count + 1)[:-1, None, None]
                tendons = np.concatenate([(1 - w) * q0 + w * q[0], tendons])
                led = np.concatenate([np.zeros(count, dtype=bool), led])
        return cls(tendons, led=led, dt=dt, led_delay=plan.led_delay, name=name)

    def advance(self, elapsed: float) -> None:
        """Move on by ``elapsed`` s of wall time, at most :data:`MAX_ADVANCE` per call.

        A stalled control loop (a busy machine) then slows the drawing down instead of making
        the commands jump ahead of the arm, which would put the LED trace off the path.
        """
        super().advance(min(elapsed, MAX_ADVANCE))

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
