"""Grow-to-shape in a real browser: choose ``wall_two_holes``, plan, play; the arm gets through.

Headless Chromium (SwiftShader WebGL) drives the real studio in-process on a free port. The
heuristic method keeps the test clear of the full/selective kernel compile. Saves the
screenshot ``docs/grow.png``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, dismiss_webgl_notice, wait_for

from app.scenes.scene import load_scene
from app.studio.studio import Studio
from core import forward_kinematics

playwright_sync = pytest.importorskip("playwright.sync_api")

pytestmark = [
    pytest.mark.browser,
]

VIEWPORT = {"width": 1400, "height": 800}
WALL_B_BACK = 0.43
"""World x of the back face of the second wall (m)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def measured_tip_world(studio: Studio) -> np.ndarray:
    measured = np.asarray(studio.controller.state()["measured_tendons"])
    tip = forward_kinematics(studio.robot, measured)[:3, 3]
    return (studio.T_world_base @ np.append(tip, 1.0))[:3]


def test_plan_and_play_wall_two_holes_ends_beyond_the_wall(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    panel = studio.grow_panel
    page.get_by_text("Grow to shape", exact=True).click()  # open the folder
    page.get_by_role("combobox", name="Scene").click()
    page.get_by_role("option", name="wall_two_holes", exact=True).click()
    wait_for(lambda: panel.obstacles.n_obstacles == 16, what="the two walls drawn")
    assert panel.method_dropdown.value == "heuristic"
    page.get_by_role("button", name="Plan").click()
    page.get_by_text("collision-free", exact=False).wait_for(timeout=30_000)
    plan = panel.plan
    assert plan is not None and plan.status == "ok"
    # Speed 1 is the highest the tendon speed limit allows (faster, the arm lags the plan).
    assert panel.speed.value == 1.0
    page.get_by_role("button", name="Play growth").click()
    playback = wait_for(lambda: panel.playback, what="the growth to start")
    wait_for(lambda: playback.status().finished, timeout=30.0, what="the growth to finish")
    goal = load_scene("wall_two_holes").goal
    assert goal is not None
    wait_for(
        lambda: np.linalg.norm(measured_tip_world(studio) - goal) < 0.005,
        timeout=20.0,
        what="the measured (actual) tip at the goal",
    )
    assert measured_tip_world(studio)[0] > WALL_B_BACK  # beyond the second wall
    page.get_by_text("no collision", exact=False).wait_for(timeout=10_000)
    assert "COLLISION" not in panel.readout.content
    assert panel.collision_checks == 0  # none during the whole growth either
    assert not panel.obstacles.highlighted
    dismiss_webgl_notice(page, timeout=500)  # in case it came late
    time.sleep(1.0)  # let the last frames render
    page.screenshot(path=str(screenshots / "grow.png"))
    assert (screenshots / "grow.png").stat().st_size > 10_000


def test_the_reach_past_each_wall_appears_and_hides_with_its_checkbox(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    panel = studio.grow_panel
    assert panel.plan is not None  # the growth planned above
    page.get_by_text("Show reach past each wall", exact=True).click()  # the checkbox's label
    wait_for(lambda: len(panel.wall_nodes) == 2, timeout=60.0, what="both walls' regions")
    page.get_by_text("wall_b (pink)", exact=False).wait_for(timeout=20_000)
    assert all(node.visible for node in panel.wall_nodes.values())
    page.screenshot(path=str(screenshots / "grow_reach.png"))
    page.get_by_text("Show reach past each wall", exact=True).click()
    wait_for(
        lambda: not any(node.visible for node in panel.wall_nodes.values()),
        timeout=60.0,
        what="the clouds hidden again",
    )
