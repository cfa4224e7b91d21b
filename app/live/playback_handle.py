"""A playback as the panel that started it sees it: still the current one? playing? why not?

The :class:`~app.live.controller.StudioController` plays one playback at a time, and one source
drives the arm: the current playback or the teleop target. ``controller.play`` returns a
:class:`PlaybackHandle`; the panel keeps it and asks it what became of its playback
(:attr:`PlaybackHandle.phase`) and why (:attr:`PlaybackHandle.note`: another panel's playback
took over, a dragged gizmo took over, the e-stop).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

from app.live.playback import PlaybackStatus, TrajectoryPlayback

PlaybackPhase = Literal["playing", "paused", "done", "stopped"]
"""What a playback is doing: "playing" (it drives the arm and advances), "paused" (it is the
current one but holds its step, or a teleop target drives meanwhile), "done" (it reached its
last step), "stopped" (it is no longer the current one: replaced, stopped or dropped)."""


class PlaybackHandle:
    """One playback started through the controller.

    Args:
        playback: The playback.
        owner: Who started it, as the user knows it (a panel's name, "the REST API").
        drives: Whether ``playback`` is the current playback and drives the arm now.
        current: Whether ``playback`` is the current playback (driving or not).
    """

    def __init__(
        self,
        playback: TrajectoryPlayback,
        *,
        owner: str,
        drives: Callable[[TrajectoryPlayback], bool],
        current: Callable[[TrajectoryPlayback], bool],
    ) -> None:
        self.playback = playback
        self.owner = owner
        self._drives = drives
        self._current = current
        self.note = ""
        """Why it was paused or stopped ("you took over with the gizmo", "LED paths took
        over", ...), "" if nothing is to say."""

    @property
    def name(self) -> str:
        """What plays (e.g. "pick-and-place (100/100 reached)")."""
        return self.playback.name

    @property
    def current(self) -> bool:
        """Whether this is the controller's current playback (driving the arm or not)."""
        return self._current(self.playback)

    @property
    def drives(self) -> bool:
        """Whether this playback supplies the arm's commands now (not a teleop target)."""
        return self._drives(self.playback)

    @property
    def phase(self) -> PlaybackPhase:
        """What the playback is doing now (see :data:`PlaybackPhase`)."""
        status = self.playback.status()
        if status.finished:
            return "done"
        if not self.current:
            return "stopped"
        return "playing" if status.playing and self.drives else "paused"

    def status(self) -> PlaybackStatus:
        """Where the playback is (step, steps, speed, ...)."""
        return self.playback.status()

    def pause(self) -> None:
        """Hold the current step (a current playback keeps the arm there)."""
        self.playback.pause()

    def set_speed(self, speed: float) -> None:
        """Set the speed factor (> 0).

        Raises:
            InvalidInput: not a finite number > 0 (field ``playback``).
        """
        self.playback.set_speed(speed)

    def describe(self) -> str:
        """One line for a readout, e.g. "pick-and-place: step 42 / 99 (paused: you took over
        with the gizmo)"."""
        status = self.status()
        phase = self.phase
        why = f": {self.note}" if self.note and phase in ("paused", "stopped") else ""
        return f"{self.name}: step {status.step:.0f} / {status.steps - 1} ({phase}{why})"
