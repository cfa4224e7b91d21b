"""The scene-click mode shared by the LED-paths and centreline panels: one click callback while
on, the teleop gizmo hidden while any panel's mode is on."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from origami_testing import RunningStudio

from app.studio.studio import Studio

pytestmark = pytest.mark.processes


@pytest.fixture
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


def test_the_teleop_gizmo_comes_back_only_when_no_mode_is_on(studio: Studio) -> None:
    paths, curve = studio.paths_panel, studio.centreline_panel
    scene = studio.server.scene
    before = len(scene._scene_pointer_cb)
    paths.set_draw_mode(True)
    curve.set_draw_mode(True)
    assert len(scene._scene_pointer_cb) == before + 2
    assert not studio.gizmo.visible
    paths.set_draw_mode(False)
    assert not studio.gizmo.visible  # the curve panel still takes the clicks
    assert not paths.draw_mode.value and curve.draw_mode.value
    curve.set_draw_mode(False)
    assert studio.gizmo.visible
    assert len(scene._scene_pointer_cb) == before


def test_the_checkbox_switches_the_mode(studio: Studio) -> None:
    panel = studio.centreline_panel
    panel.draw_mode.value = True  # as the GUI does
    assert panel.click_mode.on and not studio.gizmo.visible
    panel.draw_mode.value = False
    assert not panel.click_mode.on and studio.gizmo.visible
