"""The physics twin's panel in a real browser (headless Chromium), the studio on the twin as
``serve --device physics`` builds it: bent over with the payload slider at its maximum, the twin
folds onto the floor and the readout says so; "Reset twin" brings it back to its start state.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.devices.physics import PhysicsDevice, twin_options
from app.scenes.scene import load_scene
from app.studio.physics_arm import PAYLOAD_SLIDER_MAX
from app.studio.studio import Studio
from core import Robot

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 1000}


def shipped(robot: Robot) -> PhysicsDevice:
    """The twin as ``python -m app serve --device physics`` builds it."""
    options = twin_options(robot, load_scene("default"))
    return PhysicsDevice(robot, options=options, initial=robot.straight_tendons(extension=0.05))


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    robot = Robot()
    with running_studio(robot=robot, device=shipped(robot), start=True) as studio:
        yield studio


def test_reset_twin_brings_the_folded_twin_back_to_its_start(studio: Studio, page: Any) -> None:
    robot = studio.robot
    device = studio.controller.device
    assert isinstance(device, PhysicsDevice)
    fresh = shipped(robot).measured_tip()
    page.get_by_role("button", name="Reset twin").scroll_into_view_if_needed()
    page.get_by_text("No contact.", exact=False).wait_for(timeout=30_000)
    bent = robot.straight_tendons(extension=0.05)
    bent[:, 0] -= 0.02  # bent over by about 1 rad, as the gizmo could
    studio.controller.play(np.array([bent]), dt=0.1)
    wait_for(
        lambda: np.allclose(studio.controller.state()["measured_tendons"], bent, atol=2e-5),
        timeout=60,
        what="the arm to bend over",
    )
    slider = page.locator(f'[role="slider"][aria-valuemax="{PAYLOAD_SLIDER_MAX}"]')
    slider.focus()
    page.keyboard.press("End")  # the payload slider's maximum
    page.get_by_text(f"Payload {PAYLOAD_SLIDER_MAX} g", exact=False).wait_for(timeout=30_000)
    beyond = page.get_by_text("Beyond what the arm can hold", exact=False)
    beyond.wait_for(timeout=120_000)
    page.get_by_text("on floor (module", exact=False).wait_for(timeout=10_000)

    page.get_by_role("button", name="Reset twin").click()
    page.get_by_text("No contact.", exact=False).wait_for(timeout=30_000)
    page.get_by_text("Payload 0 g", exact=False).wait_for(timeout=30_000)
    beyond.wait_for(state="detached", timeout=30_000)
    wait_for(lambda: slider.get_attribute("aria-valuenow") == "0", what="the slider at 0 g")
    tip = device.measured_tip()
    assert np.linalg.norm(tip[:3, 3] - fresh[:3, 3]) < 1e-3
    state = studio.controller.state()
    assert np.allclose(state["measured_tendons"], robot.straight_tendons(extension=0.05), atol=2e-5)
