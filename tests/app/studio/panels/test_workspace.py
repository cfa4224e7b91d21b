"""The "Workspace" panel (in-process viser server and simulator, no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio

from app.studio.panels.workspace import (
    CUSTOM_AXIS_LABEL,
    LED_AXIS_LABEL,
    PLACEMENT_NODE,
    WorkspacePanel,
)
from app.studio.studio import Studio
from core.paths import resample_strokes
from core.workspace import VoxelTally, path_placements, sample_workspace

pytestmark = pytest.mark.processes

SAMPLES = 20_000
TILTED = (0.0, 0.4, 1.0)
"""A tip axis tilted about 22 deg from the base z axis towards +y (base frame)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


@pytest.fixture(scope="module")
def panel(studio: Studio) -> WorkspacePanel:
    return studio.workspace_panel


def _compute(panel: WorkspacePanel, label: str, axis: tuple[float, float, float]) -> None:
    panel.target.value = label
    panel.axis.value = axis
    panel.samples.value = SAMPLES
    worker = panel.start_compute()
    assert worker is not None
    worker.join(timeout=120)
    assert not worker.is_alive()


def test_the_axis_field_is_editable_only_for_a_typed_axis(panel: WorkspacePanel) -> None:
    panel.target.value = "End plate level (axis +z)"
    assert panel.axis.disabled
    panel.target.value = CUSTOM_AXIS_LABEL
    assert not panel.axis.disabled


def test_a_typed_axis_gives_that_axis_workspace(panel: WorkspacePanel, studio: Studio) -> None:
    _compute(panel, CUSTOM_AXIS_LABEL, TILTED)
    tilted = panel.voxels
    assert tilted is not None and len(tilted.count) > 0
    assert "tip along (0.00, 0.40, 1.00)" in panel.readout.content

    found = sample_workspace(studio.robot, target="axis", axis=TILTED, samples=SAMPLES)
    expected = VoxelTally.of_points(panel.grid, found.positions, found.dexterity).voxels()
    np.testing.assert_array_equal(tilted.centres, expected.centres)

    _compute(panel, "End plate level (axis +z)", TILTED)  # the typed axis is not used
    level = panel.voxels
    assert level is not None and "end plate level" in panel.readout.content
    assert {tuple(c) for c in level.centres.round(4)} != {tuple(c) for c in tilted.centres.round(4)}


def test_a_zero_axis_is_refused_naming_the_field(panel: WorkspacePanel) -> None:
    _compute(panel, CUSTOM_AXIS_LABEL, TILTED)
    before = panel.voxels
    _compute(panel, CUSTOM_AXIS_LABEL, (0.0, 0.0, 0.0))
    assert "Tip axis (base)" in panel.readout.content and "non-zero" in panel.readout.content
    assert panel.voxels is before  # the last workspace stays shown
    assert not panel.compute_button.disabled


def test_the_samples_field_shows_the_count_the_readout_names(panel: WorkspacePanel) -> None:
    panel.target.value = "Position (any tip axis)"  # its default count: 100,000
    assert panel.samples.input.value == "100,000"  # whole, as the readout writes it
    worker = panel.start_compute()
    assert worker is not None
    worker.join(timeout=120)
    assert "of 100,000 samples" in panel.readout.content
    panel.samples.input.value = "250000"  # typed without separators
    assert panel.samples.checked() == 250_000
    assert panel.samples.input.value == "250000"
    panel.samples.input.value = "5"  # out of range: refused at Compute, put back
    assert panel.start_compute() is None
    assert "Samples" in panel.readout.content and "10,000 to 1,000,000" in panel.readout.content
    assert panel.samples.input.value == "250,000"


def test_the_current_drawing_s_placements_keep_all_of_it_where_the_led_reaches(
    panel: WorkspacePanel, studio: Studio
) -> None:
    paths = studio.paths_panel
    paths.set_strokes((), source="text")
    _compute(panel, "Position (any tip axis)", TILTED)
    panel.show_placements.value = True  # as a user ticking it
    nothing = panel.placements
    assert "no drawing" in panel.placement_readout.content and nothing is None

    corners = np.array(
        [[0.10, 0.0, 0.30], [0.14, 0.0, 0.30], [0.14, 0.04, 0.30], [0.10, 0.04, 0.30]]
    )
    square = [np.vstack([corners, corners[:1]])]  # its 5 vertices only
    paths.set_strokes(square, source="text")
    panel.update_placements()
    placed, led = panel.placements, panel.led_found
    assert placed is not None and len(placed.translations) > 0
    normal = paths.plane.normal  # the LED points along it as it draws
    assert led is not None and led.axis is not None
    np.testing.assert_allclose(led.axis, normal, atol=1e-12)
    grid = panel.placement_grid
    reachable = VoxelTally.of_points(grid, led.positions, led.dexterity).flat
    points = np.concatenate(resample_strokes(square, spacing=0.01))  # along the lines too
    assert len(points) == 17  # a point every centimetre of the 16 cm outline
    expected = path_placements(grid, reachable, points)
    np.testing.assert_array_equal(placed.translations, expected.translations)
    for t in placed.translations:
        assert np.isin(grid.flat(grid.ijk(points + t)), reachable).all()
    shown = panel.found  # any tip axis: far more room than with the LED along the normal
    assert shown is not None
    anywhere = VoxelTally.of_points(grid, shown.positions, shown.dexterity).flat
    assert len(path_placements(grid, anywhere, points).translations) > len(placed.translations)
    node = studio.server.scene.get_handle_by_name(PLACEMENT_NODE)
    assert node is not None
    readout = panel.placement_readout.content
    assert f"{len(placed.translations):,} placements" in readout
    assert "with the LED along the drawing plane's normal (1.00, 0.00, 0.00)" in readout

    panel.target.value = LED_AXIS_LABEL  # the workspace shown is the LED's: used as it is
    assert panel.axis.value == (1.0, 0.0, 0.0) and panel.axis.disabled  # shows the normal
    worker = panel.start_compute()
    assert worker is not None
    worker.join(timeout=120)
    assert "LED along the drawing plane's normal (1.00, 0.00, 0.00)" in panel.readout.content
    assert panel.led_found is panel.found

    paths.set_strokes([[[-0.6, 0.0, 0.2], [0.6, 0.0, 0.2]]], source="text")  # wider than reach
    panel.update_placements()
    assert "nowhere" in panel.placement_readout.content
    assert studio.server.scene.get_handle_by_name(PLACEMENT_NODE) is None
    panel.show_placements.value = False
    assert panel.placements is None and panel.placement_readout.content == ""
    paths.set_strokes((), source="text")
