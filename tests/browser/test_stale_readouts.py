"""No readout outlives its cause, in a real browser (headless Chromium).

One in-process studio on the simulator, shared by the tests of this file; each puts the state
it needs first. After E-STOP and Reset e-stop, Teleop no longer says e-stop and Trajectory
playback says its playback was dropped.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
from origami_testing import RunningStudio, wait_for

from app.devices.motion_refused import ESTOP_MESSAGE
from app.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def armed(studio: Studio) -> None:
    """No e-stop and no playback, whatever an earlier test left."""
    controller = studio.controller
    if controller.state()["device"]["estopped"]:
        controller.reset_estop()
    current = controller.current_playback
    if current is not None:
        controller.stop_playback(current)


def test_after_an_estop_reset_no_readout_says_e_stop(studio: Studio, page: Any) -> None:
    armed(studio)
    controller, trajectory = studio.controller, studio.trajectory_panel
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: trajectory.loaded, timeout=60.0, what="the preset loaded")
    page.get_by_role("button", name="Play", exact=True).click()
    handle = wait_for(lambda: trajectory.handle, what="the playback")
    wait_for(lambda: handle.status().step >= 3, timeout=30.0, what="a few steps played")
    page.get_by_role("button", name="E-STOP", exact=True).click()
    wait_for(lambda: ESTOP_MESSAGE in studio.readout.content, what="Teleop: e-stop")
    wait_for(lambda: "E-STOP" in trajectory.readout.content, what="Trajectory: e-stop")
    page.get_by_role("button", name="Reset e-stop").click()
    wait_for(lambda: not controller.state()["device"]["estopped"], what="the reset")
    wait_for(lambda: "e-stop **off**" in studio.device_readout.content, what="Device: off")
    wait_for(lambda: "E-stop" not in studio.readout.content, what="Teleop without the e-stop")
    wait_for(
        lambda: "the e-stop reset dropped it" in trajectory.readout.content,
        what="Trajectory: dropped by the reset",
    )
    assert "paused" not in trajectory.readout.content
    assert "No playback" in trajectory.readout.content
    page.get_by_text("the e-stop reset dropped it", exact=False).first.wait_for(timeout=10_000)
