"""The "Workspace" panel in a real browser: open it, compute, see the coloured point cloud and
the count of samples the Samples field shows.

Headless Chromium (SwiftShader WebGL) drives the real studio in-process. Saves the screenshot
``docs/workspace.png``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, dismiss_webgl_notice, gui_input, wait_for

from app.studio.studio import Studio

playwright_sync = pytest.importorskip("playwright.sync_api")

pytestmark = [
    pytest.mark.browser,
]

VIEWPORT = {"width": 1400, "height": 800}


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:  # no control loop: nothing else moves the GUI
        yield studio


def test_compute_shows_the_workspace_coloured_by_dexterity(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    panel = studio.workspace_panel
    page.get_by_text("Workspace", exact=True).click(timeout=60_000)  # open the folder
    panel.samples.value = 30_000  # fewer points for the software renderer
    page.get_by_role("button", name="Compute workspace").wait_for(timeout=10_000)
    page.get_by_role("button", name="Compute workspace").click()
    page.get_by_text("litres", exact=False).first.wait_for(timeout=60_000)  # the readout
    shown = gui_input(page, "Samples").input_value()
    assert shown == "30,000"  # the whole count, as the readout writes it
    page.get_by_text(f"of {shown} samples", exact=False).first.wait_for(timeout=10_000)
    voxels = panel.voxels
    assert voxels is not None and len(voxels.count) > 1000
    assert panel.shown > 1000
    assert np.all(np.linalg.norm(voxels.centres, axis=1) <= studio.robot.max_reach + 0.01)
    page.get_by_text("m/m", exact=False).first.wait_for(timeout=10_000)  # the colour key
    dismiss_webgl_notice(page)
    # A cut through the middle shows the inside: fewer voxels, the cross-section among them.
    everything = panel.shown
    panel.cut.value = 0.25
    panel.draw()
    wait_for(lambda: 0 < panel.shown < everything, what="the cut applied")
    page.screenshot(path=str(screenshots / "workspace.png"))

    page.get_by_text("Show workspace", exact=True).click()  # hide it
    wait_for(lambda: panel.shown == 0, what="the cloud hidden")
