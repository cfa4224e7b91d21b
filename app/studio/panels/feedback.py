"""The "Feedback (mocap)" folder: closed-loop tracking with simulated motion capture.

While tracking is on, the controller routes the control loop's plans to a
:class:`~app.live.pose_feedback_loop.PoseFeedbackLoop` instead of straight to the safety layer
(``controller.route_commands``): it streams ``plan + correction`` through the same safety layer
at the mocap rate (120 Hz). The target it holds the *true* tip to is the model tip of the plan
(FK), reduced to the teleop target kind. The simulated arm differs
from the model (:class:`core.control.ModelMismatch`: radius errors, slack, gravity sag),
so with feedback off the error plot shows the open-loop error and with it on, its decay.
An e-stop switches tracking off (no correction winds up against a stopped arm).
"""

from __future__ import annotations

import threading
import time
from typing import Literal

import numpy as np
from viser import uplot

from app.devices.mocap import SimulatedMocap
from app.devices.motion_refused import ESTOP_MESSAGE
from app.live.control_loop import ControlFrame
from app.live.pose_feedback_loop import PoseFeedbackLoop
from app.studio.context import StudioContext
from core.control import ModelMismatch

MOCAP_COLOUR = (250, 200, 40)
POSITION_COLOUR = "#d62728"
ORIENTATION_COLOUR = "#1f77b4"
AXIS_SIZE = 56
"""Width of each error axis's ticks and values (px): five digits ("1,500", "0.025") fit whole."""
AXIS_LABEL_SIZE = 18
"""Room for an error axis's name, beside its values (px)."""
TIME_AXIS_SIZE = 34
"""Height of the time axis's ticks and values (px)."""
PLOT_PADDING = (10, 6, 0, 6)
"""Margins around the plot (px; top, right, bottom, left): values at the edges stay whole."""


def _error_axis(scale: str, label: str, colour: str, *, side: Literal[1, 3]) -> uplot.Axis:
    """A y axis of the error plot (side 3 left, 1 right), its values and name in its series'
    colour."""
    return {
        "scale": scale,
        "side": side,
        "label": label,
        "labelSize": AXIS_LABEL_SIZE,
        "size": AXIS_SIZE,
        "stroke": colour,
    }


class FeedbackPanel:
    """Mocap tracking and feedback toggles with a live error plot.

    Args:
        context: The studio's shared state (its controller's device must be the simulator).
        mismatch: How the simulated arm differs from the model; default a fixed random one
            (5% radius errors, up to 3 mm slack, gravity sag).
        window: Seconds of error history plotted.
        push_period: Least time between plot updates (s).
    """

    def __init__(
        self,
        context: StudioContext,
        *,
        mismatch: ModelMismatch | None = None,
        window: float = 10.0,
        push_period: float = 0.25,
    ) -> None:
        self.context = context
        self.server = context.server
        self.controller = context.controller
        self.robot = context.robot
        self.mismatch = mismatch or ModelMismatch.random(
            self.robot, max_slack=0.003, sag_compliance=0.08, seed=5
        )
        self.window = float(window)
        self.push_period = float(push_period)
        self._lock = threading.RLock()
        self._mocap: SimulatedMocap | None = None
        self._loop: PoseFeedbackLoop | None = None
        self._last_push = -np.inf
        self.simulated = self.controller.device_kind in ("sim", "physics")
        self._build()
        self.controller.add_frame_listener(self._on_frame)

    def _build(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Feedback (mocap)", expand_by_default=False):
            gui.add_markdown(
                "Simulated motion capture (120 Hz, noise, latency) of an arm that differs from "
                "the model; feedback corrects the tendons on top of the IK."
                if self.simulated
                else "Simulated mocap needs the simulator device (`--device sim`)."
            )
            self.tracking = gui.add_checkbox(
                "Mocap tracking", initial_value=False, disabled=not self.simulated
            )
            self.feedback = gui.add_checkbox(
                "Feedback on", initial_value=False, disabled=not self.simulated
            )
            self.readout = gui.add_markdown("Tracking off.")
            series: tuple[uplot.Series, ...] = (
                {"label": "t (s)"},
                {"label": "position (mm)", "stroke": POSITION_COLOUR, "width": 1.5, "scale": "mm"},
                {
                    "label": "orientation (deg)",
                    "stroke": ORIENTATION_COLOUR,
                    "width": 1.5,
                    "scale": "deg",
                },
            )
            self.plot = gui.add_uplot(
                data=tuple(np.zeros(2) for _ in range(3)),
                series=series,
                title=f"Tip error over the last {self.window:g} s",
                scales={
                    "x": {"time": False, "auto": False, "range": (-self.window, 0.0)},
                    "mm": {"auto": True},
                    "deg": {},
                },
                axes=(
                    {"size": TIME_AXIS_SIZE},
                    _error_axis("mm", "position (mm)", POSITION_COLOUR, side=3),
                    _error_axis("deg", "orientation (deg)", ORIENTATION_COLOUR, side=1),
                ),
                legend={"show": False},
                aspect=1.4,
                padding=PLOT_PADDING,
            )
        self.marker = self.server.scene.add_icosphere(
            "/robot/mocap_tip",
            radius=0.006,
            color=MOCAP_COLOUR,
            visible=False,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.tracking.on_update(lambda _: self.set_tracking(self.tracking.value))
        self.feedback.on_update(lambda _: self.set_feedback(self.feedback.value))

    # Toggles.
    @property
    def feedback_loop(self) -> PoseFeedbackLoop | None:
        """The running feedback loop (None while tracking is off)."""
        return self._loop

    def set_tracking(self, on: bool) -> None:
        """Start or stop mocap tracking; off also switches feedback off (refused while stopped)."""
        if on and self.controller.estopped:
            self.readout.content = f"**Refused:** {ESTOP_MESSAGE}"
            on = False
        with self._lock:
            if on and self._loop is None and self.simulated:
                mocap = SimulatedMocap().start(self.controller.mocap_truth(self.mismatch))
                loop = self.controller.feedback_loop(mocap)
                self.controller.route_commands(loop)  # its target is set before it starts
                self._mocap, self._loop = mocap, loop.start()
                self.marker.visible = True
                self.readout.content = "Tracking (open loop) …"
            elif not on and self._loop is not None:
                self.controller.route_commands(None)
                self._loop.close()
                if self._mocap is not None:
                    self._mocap.close()
                self._loop = self._mocap = None
                self.marker.visible = False
                self.readout.content = "Tracking off."
        if self.tracking.value != (self._loop is not None):
            self.tracking.value = self._loop is not None
        if self._loop is None and self.feedback.value:
            self.feedback.value = False

    def set_feedback(self, on: bool) -> None:
        """Switch the feedback correction on (starting tracking if needed) or off."""
        if on:
            self.set_tracking(True)
        with self._lock:
            if self._loop is not None:
                self._loop.set_enabled(on)
        if self.feedback.value != (on and self._loop is not None):
            self.feedback.value = on and self._loop is not None

    # Per frame (control loop thread).
    def _on_frame(self, frame: ControlFrame) -> None:
        loop, mocap = self._loop, self._mocap
        if loop is None or mocap is None:
            return
        if frame.held:
            self.set_tracking(False)
            self.readout.content = f"Tracking switched off. {ESTOP_MESSAGE}"
            for client in self.server.get_clients().values():
                client.add_notification(
                    "Feedback off", f"Mocap tracking was switched off. {ESTOP_MESSAGE}", color="red"
                )
            return
        sample = mocap.latest()
        if sample is not None:
            self.marker.position = sample.T_base_tip[:3, 3]
        now = time.monotonic()
        if now - self._last_push < self.push_period:
            return
        self._last_push = now
        history = loop.error_history()
        recent = history[history[:, 0] >= now - self.window]
        if len(recent) < 2:
            return
        last = recent[recent[:, 0] >= now - 1.0]
        last = last if len(last) else recent[-1:]
        state = "feedback **on**" if loop.enabled else "open loop"
        error = f" · **error**: {loop.last_error}" if loop.last_error else ""
        readout = (
            f"{state} · last 1 s RMS: **pos** {1e3 * np.sqrt(np.mean(last[:, 1] ** 2)):.2f} mm · "
            f"**orient** {np.degrees(np.sqrt(np.mean(last[:, 2] ** 2))):.2f} deg · "
            f"correction max {1e3 * np.abs(loop.offset).max():.2f} mm{error}"
        )
        with self._lock:  # tracking may have been switched off since this frame began
            if self._loop is not loop:
                return
            self.plot.data = (recent[:, 0] - now, 1e3 * recent[:, 1], np.degrees(recent[:, 2]))
            self.readout.content = readout

    def close(self) -> None:
        """Stop tracking (threads)."""
        self.set_tracking(False)


def add_feedback_panel(context: StudioContext) -> FeedbackPanel:
    """Add the "Feedback (mocap)" folder to the studio."""
    return FeedbackPanel(context)
