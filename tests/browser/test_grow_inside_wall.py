"""Play growth with the arm inside a wall, in a real browser (headless Chromium).

One in-process studio in ``wall_one_hole`` on the simulator whose arm starts 15 mm inside the
wall, as a real arm powered on bent where the scene has a wall (the start-up move towards the
straight arm is refused by the collision guard: the arm stays inside). Play growth is refused
with the wall and the clearance; "Go to the scene's start pose" takes the arm out, never deeper
in, to the start pose, and Play growth then starts.
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator
from itertools import pairwise
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.devices.simulator import SimulatorDevice
from app.live.control_loop import ControlFrame
from app.studio.studio import Studio
from core import Robot

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 900}
INSIDE = np.array([[0.032, 0.049, 0.005], [0.004, 0.053, 0.048], [0.083, 0.002, 0.056]])
"""15 mm into wall_one_hole's wall (m)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    robot = Robot()
    device = SimulatorDevice(robot, initial=INSIDE)
    with running_studio(
        robot=robot, device=device, scene_name="wall_one_hole", start=True
    ) as studio:
        yield studio


def test_play_growth_is_refused_while_the_arm_is_inside_the_wall(studio: Studio, page: Any) -> None:
    panel = studio.grow_panel
    seen: list[float] = []
    lock = threading.Lock()

    def record(frame: ControlFrame) -> None:
        if frame.contact is not None:
            with lock:
                seen.append(frame.contact.check.min_clearance)

    page.get_by_text("the arm touches wall", exact=False).first.wait_for(timeout=60_000)
    page.get_by_text("Grow to shape", exact=True).click()  # open the folder
    page.get_by_role("button", name="Plan", exact=True).click()
    page.get_by_text("collision-free", exact=False).first.wait_for(timeout=60_000)
    page.get_by_role("button", name="Play growth").click()
    page.get_by_text("Play growth refused", exact=False).first.wait_for(timeout=20_000)
    page.get_by_text(
        re.compile(r"the arm is inside wall \(clearance -1\d\.\d mm\)")
    ).first.wait_for(timeout=10_000)
    assert panel.playback is None and studio.controller.current_playback is None
    contact = studio.controller.state()["contact"]
    assert contact["collides"] and contact["obstacles"] == ["wall"]

    studio.controller.add_frame_listener(record)
    page.get_by_role("button", name="Go to the scene's start pose").click()
    page.get_by_text("The arm is at the start pose", exact=False).first.wait_for(timeout=90_000)
    with lock:
        clearances = list(seen)
    assert clearances and clearances[0] < 0.0 < clearances[-1]
    inside = [c for c in clearances if c <= 0.0]
    assert all(b >= a - 1e-4 for a, b in pairwise(inside))  # never deeper in
    out = next(i for i, c in enumerate(clearances) if c > 0.0)
    assert min(clearances[out:]) > 0.0  # out of the wall, and it stays out
    assert np.abs(studio.controller.measured_tendons()).max() < 2e-3  # the compressed arm

    page.get_by_role("button", name="Play growth").click()  # now the growth starts
    wait_for(lambda: panel.playback is not None, what="the growth loaded")
    assert "Play growth refused" not in panel.readout.content
