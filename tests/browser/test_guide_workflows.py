"""The user guide's workflows on the simulator, in a real browser (headless Chromium).

One in-process studio on the simulator, shared by the tests of this file in order:
pick-and-place (Load, then Play: the step readout advances and the measured tip moves) and
mocap feedback (tracking reports the open-loop tip error of the mismatched arm, feedback
brings it down and the arm follows a new target). Saves ``docs/pick_and_place.png`` and
``docs/feedback.png``.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, dismiss_webgl_notice, wait_for

from app.studio.studio import Studio
from core import Target, forward_kinematics

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 900}
STEP = re.compile(r"step (\d+) / (\d+)")
POSITION_ERROR = re.compile(r"\*\*pos\*\* ([\d.]+) mm")


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def measured_tip(studio: Studio) -> np.ndarray:
    """The tip of the arm the device measures (base frame, m)."""
    tendons = np.asarray(studio.controller.state()["measured_tendons"])
    return forward_kinematics(studio.robot, tendons)[:3, 3]


def shown_step(studio: Studio) -> int:
    """The step the playback readout shows (-1 if none)."""
    match = STEP.search(studio.trajectory_panel.readout.content)
    return int(match.group(1)) if match else -1


def shown_position_error(studio: Studio) -> float:
    """The feedback readout's last-second RMS tip position error (mm; inf if none yet)."""
    match = POSITION_ERROR.search(studio.feedback_panel.readout.content)
    return float(match.group(1)) if match else np.inf


def test_pick_and_place_plays_after_load(studio: Studio, page: Any, screenshots: Path) -> None:
    before = measured_tip(studio)
    page.get_by_role("button", name="Load pick-and-place").click()
    page.get_by_text("press Play to move the arm", exact=False).wait_for(timeout=60_000)
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: shown_step(studio) >= 30, timeout=60.0, what="the step readout advancing")
    page.get_by_text(STEP).first.wait_for(timeout=10_000)  # the browser shows it too
    wait_for(
        lambda: np.linalg.norm(measured_tip(studio) - before) > 0.01,
        timeout=30.0,
        what="the measured tip moving",
    )
    page.get_by_text("Trajectory playback", exact=True).scroll_into_view_if_needed()
    dismiss_webgl_notice(page, timeout=2_000)  # shown late on a loaded machine
    page.screenshot(path=str(screenshots / "pick_and_place.png"))
    playback = studio.controller.loop.playback
    assert playback is not None
    playback.set_speed(4.0)
    wait_for(lambda: playback.status().finished, timeout=60.0, what="the end of the playback")
    wait_for(lambda: shown_step(studio) == 99, what="the readout at the last step")


def test_feedback_reports_the_tip_error_and_removes_it(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    controller = studio.controller
    start = Target(position=np.array([0.02, 0.0, 0.33]), axis=np.array([0.0, 0.0, 1.0]))
    controller.set_target(start)
    for folder in ("Tendons", "Trajectory playback", "Feedback (mocap)"):
        page.get_by_text(folder, exact=True).click()  # close two folders, open the feedback
    page.get_by_text("Mocap tracking", exact=True).click()  # the checkbox's label
    page.get_by_text("open loop · last 1 s RMS", exact=False).wait_for(timeout=30_000)
    wait_for(lambda: shown_position_error(studio) > 3.0, timeout=30.0, what="the open-loop error")
    open_loop = shown_position_error(studio)
    page.get_by_text("Feedback on", exact=True).click()
    page.get_by_text("feedback on · last 1 s RMS", exact=False).wait_for(timeout=30_000)
    wait_for(
        lambda: shown_position_error(studio) < min(1.0, open_loop / 3),
        timeout=30.0,
        what="feedback removing the tip error",
    )
    moved = Target(position=np.array([-0.02, 0.03, 0.32]), axis=np.array([0.0, 0.0, 1.0]))
    controller.set_target(moved)  # as a REST target or a gizmo drag would

    def mocap_tip_error() -> float:
        return float(
            np.linalg.norm(np.asarray(studio.feedback_panel.marker.position) - moved.position)
        )

    wait_for(lambda: mocap_tip_error() < 0.002, timeout=30.0, what="the tracked arm following")
    wait_for(lambda: shown_position_error(studio) < 1.0, timeout=30.0, what="the error down again")
    page.locator(".uplot").last.scroll_into_view_if_needed()  # the readout and error plot
    dismiss_webgl_notice(page, timeout=2_000)  # shown late on a loaded machine
    page.screenshot(path=str(screenshots / "feedback.png"))
    page.get_by_text("Mocap tracking", exact=True).click()
    page.get_by_text("Tracking off.", exact=True).wait_for(timeout=20_000)
    assert studio.feedback_panel.feedback_loop is None
