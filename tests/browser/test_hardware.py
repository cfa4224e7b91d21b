"""The studio on the serial link, in a real browser (headless Chromium).

One studio whose device is the serial link in its own process (as ``--device serial:<pty>``)
in front of the emulated bridge board on a real pty, with a patient watchdog and link (the
emulator shares this busy process), shared by the tests of this file in order: the
Device line says the serial link is connected and a target moves the emulated motors; E-STOP
stops the modules and shows "e-stop ACTIVE", Reset e-stop clears it; after a bridge restart the
line says "needs homing" until Confirm home pose, and only then does Reset e-stop re-arm. Saves
``docs/hardware.png``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import (
    PATIENT_LINK,
    PATIENT_WATCHDOG,
    RunningStudio,
    dismiss_webgl_notice,
    wait_for,
)

from app.devices.emulator import EmulatedBridge
from app.devices.link_process import LinkProcessDevice
from app.studio.studio import Studio
from core import Robot, Target

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]


@pytest.fixture(scope="module")
def bridge(tmp_path_factory: pytest.TempPathFactory) -> Iterator[EmulatedBridge]:
    link = tmp_path_factory.mktemp("serial") / "ttyEMU0"
    with EmulatedBridge(Robot(), link_path=link, watchdog=PATIENT_WATCHDOG) as bridge:
        yield bridge


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio, bridge: EmulatedBridge) -> Iterator[Studio]:
    robot = Robot()
    device = LinkProcessDevice(robot, port=bridge.port, **PATIENT_LINK)
    with running_studio(robot=robot, device=device, start=True) as studio:
        yield studio


def test_the_device_line_shows_the_connected_serial_link(
    studio: Studio, bridge: EmulatedBridge, page: Any
) -> None:
    page.get_by_text("serial · connected · e-stop off", exact=False).wait_for(timeout=60_000)
    before = bridge.true_tendons()
    target = Target(position=np.array([0.03, 0.0, 0.32]), axis=np.array([0.0, 0.0, 1.0]))
    studio.controller.set_target(target)  # as a gizmo drag or a REST target would
    wait_for(
        lambda: np.abs(bridge.true_tendons() - before).max() > 2e-3,
        timeout=30.0,
        what="the emulated motors moving",
    )


def test_estop_stops_the_modules_and_reset_clears_it(
    studio: Studio, bridge: EmulatedBridge, page: Any, screenshots: Path
) -> None:
    page.get_by_role("button", name="E-STOP", exact=True).click()
    page.get_by_text("serial · connected · e-stop ACTIVE", exact=False).wait_for(timeout=30_000)
    wait_for(lambda: bridge.stopped, timeout=10.0, what="the modules stopped")
    page.get_by_text("Device", exact=True).scroll_into_view_if_needed()
    dismiss_webgl_notice(page, timeout=2_000)  # shown late on a loaded machine
    page.screenshot(path=str(screenshots / "hardware.png"))
    page.get_by_role("button", name="Reset e-stop", exact=True).click()
    page.get_by_text("serial · connected · e-stop off", exact=False).wait_for(timeout=30_000)
    wait_for(lambda: not bridge.stopped, timeout=10.0, what="the modules re-armed")
    assert not studio.controller.state()["device"]["estopped"]


def test_a_restarted_bridge_asks_for_homing_and_confirm_home_pose_gives_it(
    studio: Studio, bridge: EmulatedBridge, page: Any
) -> None:
    bridge.restart()  # a power blip: the arm stays, its counts restart at 0
    page.get_by_text("e-stop ACTIVE · needs homing", exact=False).wait_for(timeout=30_000)
    page.get_by_role("button", name="Reset e-stop", exact=True).click()
    page.get_by_text("E-stop not reset: ", exact=False).wait_for(timeout=30_000)
    assert studio.controller.state()["device"]["needs_homing"]
    page.get_by_role("button", name="Confirm home pose", exact=True).click()
    wait_for(
        lambda: not studio.controller.state()["device"]["needs_homing"],
        timeout=30.0,
        what="the homing to reach the device",
    )
    page.get_by_role("button", name="Reset e-stop", exact=True).click()
    page.get_by_text("serial · connected · e-stop off", exact=False).wait_for(timeout=30_000)
    wait_for(lambda: not bridge.stopped, timeout=10.0, what="the modules re-armed")
