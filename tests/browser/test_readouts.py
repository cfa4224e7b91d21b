"""Honest readouts in a real browser (headless Chromium): what the studio shows means one thing.

One in-process studio on the simulator, shared by the tests of this file in order: the tendon
chart and the 3D tendons share one colour key (picked in the GUI), with a legend and units;
"Load pick-and-place" moves nothing until Play; a fault from before an e-stop reset is not
shown after it; the ghost is drawn only while the plan and the arm are apart; a collision of
the measured arm is reported in Teleop and Device (by the obstacle's own name), not only in
the Grow panel; the default scene's goal is drawn. Saves ``docs/tendon_chart.png``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, control_frames, wait_for

from app.grow.service import scene_collider
from app.studio.colour_key import hex_colour
from app.studio.studio import Studio
from core import Target
from core.kinematics import backbone_points

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 900}


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def measured(studio: Studio) -> np.ndarray:
    return np.asarray(studio.controller.state()["measured_tendons"])


def test_chart_and_3d_tendons_share_one_colour_key(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    title = "Tendon extension (mm) vs time (s, 0 = now)"  # both units (the axes repeat them)
    page.get_by_text(title, exact=False).wait_for(timeout=20_000)
    page.get_by_text("m3 t2 meas", exact=True).wait_for(timeout=5_000)  # the legend
    tendons = studio.actual.tendons
    assert tendons is not None

    def same_key() -> bool:
        # Tendon k's first 3D segment has the chart's colour of tendon k, for every k.
        colours = np.asarray(tendons.colors)[:, 0]
        starts = np.cumsum([0] + [(k // 3 + 1) * 8 for k in range(studio.robot.n_tendons)])
        return all(
            hex_colour(colours[starts[k]]) == studio.chart.stroke_of(k)
            for k in range(studio.robot.n_tendons)
        )

    assert same_key()
    by_tendon = [studio.chart.stroke_of(k) for k in range(studio.robot.n_tendons)]
    assert len(set(by_tendon)) == studio.robot.n_tendons  # nine lines, nine colours
    page.get_by_role("combobox", name="Colour by").click()
    page.get_by_role("option", name="Module", exact=True).click()
    page.get_by_text("Colour = module", exact=False).wait_for(timeout=10_000)
    assert studio.chart.key == "module"
    assert same_key()
    assert [studio.chart.stroke_of(k) for k in range(3)] != by_tendon[:3]
    page.get_by_text("Tendons", exact=True).scroll_into_view_if_needed()
    page.screenshot(path=str(screenshots / "tendon_chart.png"))


def test_loading_pick_and_place_moves_nothing_until_play(studio: Studio, page: Any) -> None:
    before = measured(studio)
    page.get_by_role("button", name="Load pick-and-place").click()
    page.get_by_text("press Play to move the arm", exact=False).wait_for(timeout=60_000)
    for frame in control_frames(studio, 30):  # a playing trajectory would move the arm
        np.testing.assert_allclose(frame.measured, before, atol=1e-6)
    assert studio.controller.loop.playback is None
    assert studio.trajectory_panel.scrub.max == 99
    page.get_by_role("button", name="Play", exact=True).click()
    wait_for(lambda: np.abs(measured(studio) - before).max() > 1e-4, timeout=20.0, what="motion")
    playback = studio.controller.loop.playback
    assert playback is not None and playback.status().playing
    page.get_by_role("button", name="Pause", exact=True).click()
    wait_for(lambda: not playback.status().playing, what="paused")


def test_a_reset_clears_the_old_fault_lines(studio: Studio, page: Any) -> None:
    page.get_by_role("button", name="E-STOP", exact=True).click()
    wait_for(lambda: studio.controller.safety.estopped, what="the e-stop")
    device = studio.controller.device
    device.send_tendon_targets(measured(studio).clip(0.0))  # the device logs a fault
    page.get_by_text("last event: command ignored", exact=False).wait_for(timeout=10_000)
    page.get_by_role("button", name="Reset e-stop", exact=True).click()
    wait_for(lambda: not studio.controller.safety.estopped, what="the reset")
    wait_for(lambda: "last event" not in studio.device_readout.content, what="the fault line gone")
    page.get_by_text("e-stop off", exact=False).wait_for(timeout=10_000)
    assert page.get_by_text("last event", exact=False).count() == 0


def test_the_ghost_shows_only_while_the_plan_is_ahead(studio: Studio, page: Any) -> None:
    del page
    controller = studio.controller
    wait_for(lambda: not studio.ghost.visible, timeout=30.0, what="the ghost on the arm hidden")
    controller.set_target(Target(position=[0.09, 0.03, 0.33], axis=[0.0, 0.0, 1.0]))
    wait_for(lambda: studio.ghost.visible, what="the ghost ahead of the arm")
    wait_for(lambda: not studio.ghost.visible, timeout=30.0, what="the ghost hidden on arrival")


def test_a_collision_shows_outside_the_grow_panel(studio: Studio, page: Any) -> None:
    assert studio.grow_panel.goal_marker.visible  # the default scene's goal is drawn
    straight = studio.controller.robot.straight_tendons(extension=0.05)
    studio.controller.reset_to_straight()  # a bent arm would be inside the wall: not shown
    wait_for(lambda: np.abs(measured(studio) - straight).max() < 1e-3, what="a straight arm")
    assert studio.grow_panel.select_scene("wall_one_hole") is not None
    collider = scene_collider("wall_one_hole")
    T = studio.T_world_base
    rng = np.random.default_rng(7)
    robot = studio.robot
    colliding = None
    for _ in range(400):  # a configuration whose body is in the wall
        q = rng.uniform(robot.tendon_lower, robot.tendon_upper)
        world = backbone_points(robot, q, points_per_module=5) @ T[:3, :3].T + T[:3, 3]
        if collider.check_body(world, float(robot.radii.max())).collides:
            colliding = q
            break
    assert colliding is not None
    studio.controller.set_collision_guard(None)  # let the arm into the wall on purpose
    try:
        studio.controller.play(np.repeat(colliding[None], 40, axis=0), dt=0.1, name="into")
        page.get_by_text("the arm touches wall", exact=False).first.wait_for(timeout=40_000)
        assert "COLLISION" in studio.device_readout.content
        assert "COLLISION" in studio.readout.content
        assert "wall/" not in studio.device_readout.content
    finally:
        studio.controller.set_collision_guard(studio.collision_guard)
        studio.grow_panel.select_scene("default")
    wait_for(lambda: "COLLISION" not in studio.device_readout.content, what="the warning gone")
