"""The "Trajectory playback" folder: load the pick-and-place preset, play it, and the transport
of whatever plays.

**Play** plays this folder's own trajectory (the loaded preset): it resumes it if paused, says
"already playing" if it plays, and starts it again if it is done or another playback stopped
it. **Pause**, the **Step** slider and **Speed** act on the current playback, whichever panel
started it, and the readout says what it is and what it does (playing, paused and why, done).
"""

from __future__ import annotations

import time

import numpy as np
import viser
from numpy.typing import NDArray

from app.devices.motion_refused import MotionRefused
from app.live.control_loop import ControlFrame
from app.live.playback_handle import PlaybackHandle
from app.studio.context import StudioContext

OWNER = "Trajectory playback"
"""This folder's name, as other panels' readouts name it when it takes over."""
STEP_DT = 0.1
"""Seconds per step of the pick-and-place preset at speed 1."""
READOUT_PERIOD = 0.2
"""Least time between readout updates (s)."""


class TrajectoryPanel:
    """The "Trajectory playback" GUI folder.

    Args:
        context: The studio's shared state.
    """

    def __init__(self, context: StudioContext) -> None:
        self.context = context
        self.server = context.server
        self.controller = context.controller
        self.loaded: tuple[NDArray[np.float64], str] | None = None
        """The loaded trajectory (K, N, 3) (m) and its name; Play plays it."""
        self.handle: PlaybackHandle | None = None
        """This folder's latest playback."""
        self._shown: PlaybackHandle | None = None
        self._last_readout = -np.inf
        self._build_gui()
        self.controller.add_frame_listener(self._on_frame)

    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Trajectory playback", expand_by_default=True):
            self.load_button = gui.add_button("Load pick-and-place")
            self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY, disabled=True)
            self.pause_button = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, disabled=True)
            self.scrub = gui.add_slider("Step", min=0, max=99, step=1, initial_value=0)
            self.speed = gui.add_slider("Speed", min=0.25, max=4.0, step=0.25, initial_value=1.0)
            self.readout = gui.add_markdown("No trajectory loaded.")
        self.load_button.on_click(lambda _: self.load_preset())

        @self.play_button.on_click
        def _(event: viser.GuiEvent) -> None:
            try:
                self.play(client=event.client)
            except MotionRefused as exc:
                self.readout.content = f"**Refused:** {exc.reason}"

        self.pause_button.on_click(lambda _: self.pause())

        @self.scrub.on_update
        def _(event: viser.GuiEvent) -> None:
            current = self.controller.current_playback
            if event.client is not None and current is not None:  # a user, not our echo
                try:
                    self.controller.seek_playback(current, float(self.scrub.value))
                except MotionRefused as exc:
                    self.readout.content = f"**Refused:** {exc.reason}"

        @self.speed.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            current = self.controller.current_playback
            if current is not None:
                current.set_speed(float(self.speed.value))

    def _notify(self, client: viser.ClientHandle | None, title: str, body: str) -> None:
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            c.add_notification(title, body, auto_close_seconds=6.0)

    def load_preset(self) -> None:
        """Solve the pick-and-place preset and load it (:attr:`loaded`); nothing moves until
        Play. Refused, with the reason in the readout, while the e-stop is active."""
        self.load_button.disabled = True
        try:
            self.controller.check_motion()  # before the solve: refused at once
            self.readout.content = "Solving the pick-and-place trajectory …"
            tendons, reached = self.controller.pick_and_place()
            self.loaded = (tendons, f"pick-and-place ({reached} reached)")
            if self.controller.current_playback is None:
                self._shown = None  # the readout says "Loaded" until something plays
            self.scrub.max = len(tendons) - 1
            self.scrub.value = 0
            self.play_button.disabled = False
            self.readout.content = (
                f"**Loaded** pick-and-place ({reached} reached, {len(tendons)} steps): "
                "press **Play** to move the arm."
            )
        except MotionRefused as exc:
            self.readout.content = f"**Refused:** {exc.reason}"
        except ValueError as exc:
            self.readout.content = f"Could not load the preset: {exc}"
        finally:
            self.load_button.disabled = False

    def play(self, *, client: viser.ClientHandle | None = None) -> PlaybackHandle | None:
        """Play this folder's trajectory: resume it if paused, nothing if it plays already,
        else from the start (stopping any other playback). Returns its handle (None: nothing
        is loaded).

        Raises:
            MotionRefused: the e-stop is active; nothing starts.
        """
        handle = self.handle
        phase = handle.phase if handle is not None else None
        if handle is not None and phase == "playing":
            self._notify(client, "Already playing", f"{handle.name} is already playing.")
            return handle
        if handle is not None and phase == "paused":
            self.controller.resume_playback(handle)
            return handle
        if self.loaded is None:
            return None
        tendons, name = self.loaded
        handle = self.controller.play(tendons, dt=STEP_DT, name=name, owner=OWNER)
        handle.set_speed(float(self.speed.value))
        self.handle = handle
        self.scrub.max = handle.status().steps - 1
        self.pause_button.disabled = False
        return handle

    def pause(self) -> None:
        """Hold the current playback at its step (whichever panel started it)."""
        current = self.controller.current_playback
        if current is not None:
            current.pause()

    # Per frame (control loop thread).
    def _on_frame(self, frame: ControlFrame) -> None:
        del frame
        now = time.monotonic()
        if now - self._last_readout < READOUT_PERIOD:
            return
        self._last_readout = now
        current = self.controller.current_playback
        if current is not None:
            self._shown = current
            self.pause_button.disabled = False
        shown = self._shown
        if shown is None:
            return
        status = shown.status()
        if self.scrub.max != status.steps - 1:  # e.g. an LED drawing's playback
            self.scrub.max = status.steps - 1
        self.scrub.value = round(status.step)
        lines = [shown.describe()]
        own = self.handle
        if own is not None and own is not shown and own.phase == "stopped" and own.note:
            lines.insert(0, f"{own.name} **stopped**: {own.note}.")
        if current is None and shown.phase == "stopped":  # e.g. dropped by an e-stop reset
            again = ": **Play** starts the loaded trajectory again" if self.loaded else ""
            lines.append(f"**No playback** now{again}.")
        self.readout.content = "\n\n".join(lines)


def add_trajectory_panel(context: StudioContext) -> TrajectoryPanel:
    """Add the "Trajectory playback" folder to the studio."""
    return TrajectoryPanel(context)
