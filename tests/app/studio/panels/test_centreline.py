"""The "Grow along a curve" panel (in-process viser server and simulator, no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.studio.panels.centreline import CentrelinePanel
from app.studio.studio import Studio

pytestmark = pytest.mark.processes

WAYPOINTS = np.array(
    [
        [0.0, 0.0, 0.12],
        [0.01, 0.0, 0.2],
        [0.03, 0.0, 0.28],
        [0.06, 0.01, 0.35],
        [0.09, 0.03, 0.41],
        [0.11, 0.05, 0.46],
    ]
)
"""A climbing, gently curving centreline (base frame, m)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


@pytest.fixture(scope="module")
def panel(studio: Studio) -> CentrelinePanel:
    return studio.centreline_panel


def test_a_click_ray_lands_on_the_plane_at_the_waypoint_height(
    studio: Studio, panel: CentrelinePanel
) -> None:
    panel.height.value = 300.0
    T = studio.T_world_base
    target_base = np.array([0.05, -0.02, 0.3])
    target_world = (T @ np.append(target_base, 1.0))[:3]
    origin_world = target_world + np.array([0.4, 0.3, 0.5])
    point = panel.click_point(origin_world, target_world - origin_world)
    assert point is not None
    np.testing.assert_allclose(point, target_base, atol=1e-9)
    assert panel.click_point(origin_world, origin_world - target_world) is None  # away


def test_fit_grow_and_play_ends_the_tip_at_the_last_waypoint(
    studio: Studio, panel: CentrelinePanel
) -> None:
    panel.set_waypoints([])
    for p in WAYPOINTS:
        panel.add_waypoint(p)
    assert len(panel._handles) == 6  # one drag gizmo each
    fit = panel.fit()
    assert fit is not None and fit.within_limits
    assert "within limits" in panel.fit_table.content and "| 1 |" in panel.fit_table.content
    assert len(panel._arc_nodes) == fit.path.n_segments
    worker = panel.start_grow()
    assert worker is not None
    worker.join(timeout=60.0)
    plan = wait_for(lambda: panel.plan, what="the growth")
    playback = panel.play()
    assert playback is not None
    wait_for(lambda: playback.status().finished, timeout=60.0, what="the growth played")
    allowed = fit.fit.max_error + plan.tip_errors[-1] + 1e-3
    wait_for(
        lambda: np.linalg.norm(panel.measured_tip() - WAYPOINTS[-1]) < allowed,
        timeout=10.0,
        what="the measured tip at the last waypoint",
    )
    wait_for(lambda: "measured tip to the last waypoint" in panel.readout.content, what="readout")


def test_dragging_a_waypoint_clears_the_fit_and_refits_elsewhere(panel: CentrelinePanel) -> None:
    panel.set_waypoints(WAYPOINTS)
    first = panel.fit()
    assert first is not None
    panel.move_waypoint(5, WAYPOINTS[5] + [0.0, 0.03, 0.0])  # as its gizmo does
    assert panel.fit_result is None and panel.grow_button.disabled
    second = panel.fit()
    assert second is not None
    assert not np.allclose(second.path.points_at([second.path.total_length]), 0.0)
    end = second.path.points_at([second.path.total_length])[0]
    assert end[1] > first.path.points_at([first.path.total_length])[0][1] + 0.01


def test_an_out_of_reach_centreline_is_refused_with_the_reason(panel: CentrelinePanel) -> None:
    panel.set_waypoints([[0.0, 0.0, 0.3], [0.0, 0.0, 0.9]])
    assert panel.fit() is None
    assert "too long for the 3 modules" in panel.fit_table.content
    assert panel.grow_button.disabled


def test_a_scene_path_becomes_the_centreline(panel: CentrelinePanel) -> None:
    names = panel.scene_dropdown.options
    panel.use_scene_path(names[0])
    assert len(panel.waypoints) > 10 and len(panel._handles) == 0  # too many for gizmos
    fit = panel.fit()
    assert fit is not None and fit.fit.max_error < 2e-3
