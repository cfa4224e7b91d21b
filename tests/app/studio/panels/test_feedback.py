"""The feedback panel in-process (no browser): mocap tracking shows the open-loop error of the
mismatched simulated arm, feedback removes it, the plot updates and an e-stop switches it off."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.studio.panels.feedback import FeedbackPanel
from app.studio.studio import Studio
from core import Target

pytestmark = pytest.mark.processes

TARGET = Target(position=np.array([0.02, 0.0, 0.33]), axis=np.array([0.0, 0.0, 1.0]))


@pytest.fixture
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def recent_position_error(panel: FeedbackPanel, seconds: float = 0.3) -> float:
    loop = panel.feedback_loop
    assert loop is not None
    history = loop.error_history()
    if len(history) == 0:
        return np.inf
    recent = history[history[:, 0] >= history[-1, 0] - seconds]
    return float(np.median(recent[:, 1]))


def test_feedback_toggle_removes_the_open_loop_error_and_plots_it(studio: Studio) -> None:
    panel = studio.feedback_panel
    controller = studio.controller
    controller.set_target(TARGET)
    wait_for(
        lambda: (
            np.abs(
                np.asarray(controller.state()["measured_tendons"])
                - np.asarray(controller.state()["planned_tendons"])
            ).max()
            < 1e-4
        ),
        timeout=20.0,
        what="the arm to reach the IK solution",
    )
    panel.tracking.value = True  # the GUI toggle
    assert panel.feedback_loop is not None
    assert controller.loop.command_route is not None
    # The mismatched arm misses by millimetres without feedback.
    wait_for(
        lambda: 0.004 < recent_position_error(panel) < np.inf, what="the open-loop error measured"
    )
    panel.feedback.value = True
    assert panel.feedback_loop.enabled
    wait_for(
        lambda: recent_position_error(panel) < 0.001, timeout=10.0, what="feedback to converge"
    )
    assert np.abs(panel.feedback_loop.offset).max() > 0.0
    wait_for(lambda: len(panel.plot.data[0]) > 50, timeout=5.0, what="the error plot")
    assert "feedback **on**" in panel.readout.content
    assert panel.feedback_loop.last_error is None

    controller.stop()  # e-stop: tracking and feedback switch off
    wait_for(
        lambda: (
            panel.feedback_loop is None and not panel.tracking.value and not panel.feedback.value
        ),
        timeout=5.0,
        what="tracking off, its toggles unticked",
    )
    assert controller.loop.command_route is None
    controller.reset_estop()


def test_feedback_alone_starts_tracking_and_off_stops_streaming(studio: Studio) -> None:
    panel = studio.feedback_panel
    panel.set_feedback(True)
    loop = panel.feedback_loop
    assert loop is not None and loop.enabled and panel.tracking.value
    panel.set_tracking(False)
    assert panel.feedback_loop is None and not panel.feedback.value
    assert studio.controller.loop.command_route is None


def test_tracking_switched_off_while_a_frame_draws_the_error_stays_off(studio: Studio) -> None:
    panel = studio.feedback_panel
    panel.tracking.value = True
    wait_for(lambda: "last 1 s RMS" in panel.readout.content, what="the error readout")
    loop = panel.feedback_loop
    assert loop is not None
    history = loop.error_history
    switched = threading.Event()

    def history_then_switch_off() -> np.ndarray:
        rows = history().copy()  # as read before the switch
        if not switched.is_set():  # the user switches tracking off in the middle of a frame
            switched.set()
            panel.set_tracking(False)
        return rows

    loop.error_history = history_then_switch_off
    frames_after: list[float] = []
    studio.controller.add_frame_listener(
        lambda frame: frames_after.append(frame.time) if switched.is_set() else None
    )
    wait_for(lambda: len(frames_after) >= 2, what="the frames after the switch")
    assert panel.feedback_loop is None
    assert panel.readout.content == "Tracking off."  # not the frame's stale error readout
