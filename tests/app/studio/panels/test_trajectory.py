"""The "Trajectory playback" panel in-process (no browser), its control loop running on the
simulator: Play plays its own trajectory and only that, the transport follows whatever plays."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.studio.studio import Studio

pytestmark = pytest.mark.processes


@pytest.fixture
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def test_play_plays_the_loaded_trajectory_once_and_again_after_another_took_over(
    studio: Studio,
) -> None:
    panel, controller = studio.trajectory_panel, studio.controller
    assert panel.play() is None  # nothing loaded: nothing plays
    panel.load_preset()
    assert panel.loaded is not None and controller.current_playback is None
    assert "press **Play**" in panel.readout.content
    first = panel.play()
    assert first is not None and first.owner == "Trajectory playback"
    assert first.phase == "playing" and controller.current_playback is first
    assert panel.play() is first and first.phase == "playing"  # again: nothing new
    wait_for(lambda: "(playing)" in panel.readout.content, what="the readout playing")

    robot = studio.robot
    rest = controller.play(np.repeat(robot.straight_tendons()[None], 20, axis=0), dt=0.1)
    assert first.phase == "stopped" and first.note == "the REST API took over"
    wait_for(
        lambda: "**stopped**: the REST API took over" in panel.readout.content,
        what="the readout saying who took over",
    )
    assert "trajectory: step" in panel.readout.content  # and what plays now

    again = panel.play()  # its own trajectory from the start, not the REST one resumed
    assert again is not None and again is not first and again.phase == "playing"
    assert again.status().step < 5 and rest.phase == "stopped"


def test_pause_step_and_speed_act_on_whatever_plays(studio: Studio) -> None:
    panel, controller = studio.trajectory_panel, studio.controller
    robot = studio.robot
    samples = np.linspace(robot.straight_tendons(extension=0.0), robot.tendon_upper * 0.5, 30)
    rest = controller.play(samples, dt=0.1, name="from REST")
    panel.speed.value = 2.0
    assert rest.status().speed == 2.0
    panel.pause()
    assert rest.phase == "paused" and rest.drives
    wait_for(lambda: "from REST: step" in panel.readout.content, what="the transport readout")
    wait_for(lambda: panel.scrub.max == 29, what="the step slider spanning it")
    assert panel.play() is None  # nothing of its own loaded: Play plays nothing
    assert rest.phase == "paused"
