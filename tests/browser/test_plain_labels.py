"""What the studio's labels say, in a real browser (headless Chromium, no emoji font).

One in-process studio on the simulator, shared by the tests of this file in order: the IK
methods are named for what they do, and picking one switches to it; warnings are words (no
emoji, which render as boxes without an emoji font) and an infinite clearance reads "no
obstacle in range"; the tip-error plot's title and values are whole; the measured arm
touching a wall no deeper than the collision guard allows reads "touching", not "COLLISION".
"""

from __future__ import annotations

import io
import re
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, snap_target_to_tip, wait_for

from app.grow.service import scene_collider
from app.studio.studio import Studio
from core import Target
from core.ik import IK_METHODS
from core.kinematics import backbone_points

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 900}
EMOJI = re.compile("[\u2300-\u23ff\u2600-\u27bf\u2b00-\u2bff\ufe0f\U0001f000-\U0001ffff]")
"""Characters drawn from an emoji font (a box without one): pictographs, dingbats, the emoji
presentation selector."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def shown_text(page: Any) -> str:
    """Everything the page shows as text."""
    return page.locator("body").inner_text()


def test_the_ik_methods_are_named_for_what_they_do(studio: Studio, page: Any) -> None:
    page.get_by_role("combobox", name="IK method").click()
    options = page.get_by_role("option")
    options.first.wait_for(timeout=10_000)
    names = options.all_inner_texts()
    assert len(names) == len(IK_METHODS)  # every method the studio switches to
    assert not set(names) & set(IK_METHODS), names  # no code names ("dls_fixed")
    assert "DLS, fixed damping" in names and "Cost 3: least tendon change" in names
    page.get_by_role("option", name="DLS, fixed damping", exact=True).click()
    wait_for(lambda: studio.controller.loop.method == "dls_fixed", what="the method switched")
    page.get_by_role("combobox", name="IK method").click()
    page.get_by_role("option", name="Cost 3: least tendon change", exact=True).click()
    wait_for(lambda: studio.controller.loop.method == "cost3", what="the method back")
    assert "dls_fixed" not in shown_text(page)


def test_warnings_are_words_and_no_clearance_is_infinite(studio: Studio, page: Any) -> None:
    studio.controller.set_target(Target(position=[0.6, 0.0, 0.1]), source="gizmo")  # a drag
    page.get_by_text("Target out of reach: the arm shows its best effort.").wait_for(timeout=30_000)
    page.get_by_text("Grow to shape", exact=True).click()  # open the folder
    page.get_by_text(
        "Plan finds how the arm grows in to reach the goal.", exact=False
    ).first.wait_for(timeout=10_000)
    page.get_by_role("button", name="Plan").click()  # the default scene has no obstacles
    page.get_by_text("no obstacle in range", exact=False).first.wait_for(timeout=60_000)
    text = shown_text(page)
    assert "∞" not in text and "plans an insertion" not in text
    assert not EMOJI.findall(text), EMOJI.findall(text)
    page.get_by_text("Grow to shape", exact=True).click()  # close it again
    snap_target_to_tip(studio, page)


def ink(page: Any, locator: Any) -> np.ndarray:
    """Where ``locator`` shows text or lines: a (H, W) mask of its pixels darker in any colour
    channel than the plot's light grid."""
    from PIL import Image

    box = locator.bounding_box()
    image = Image.open(io.BytesIO(page.screenshot(clip=box))).convert("RGB")
    return np.asarray(image).min(axis=2) < 170


def test_the_tip_error_plot_shows_its_title_and_values_whole(studio: Studio, page: Any) -> None:
    panel = studio.feedback_panel
    for folder in ("Tendons", "Trajectory playback", "Feedback (mocap)"):
        page.get_by_text(folder, exact=True).click()  # the panel scrolls, as in the guide
    page.get_by_text("Mocap tracking", exact=True).click()
    page.get_by_text("open loop · last 1 s RMS", exact=False).wait_for(timeout=30_000)
    plot = page.locator(".uplot").last
    plot.scroll_into_view_if_needed()
    plot.hover()  # shows the plot's full-screen button over its top right corner
    button = page.locator("button:has(svg.tabler-icon-maximize)").last
    button.wait_for(timeout=10_000)
    title = plot.locator(".u-title")
    text_box = title.evaluate(
        "e => { const r = document.createRange(); r.selectNodeContents(e);"
        " const t = r.getBoundingClientRect(), b = e.getBoundingClientRect();"
        " return [t.left, t.right, b.left, b.right]; }"
    )
    left, right, box_left, box_right = text_box
    assert box_left <= left and right <= box_right, text_box  # the title is not cut
    assert right < button.bounding_box()["x"], "the full-screen button covers the title"
    page.get_by_text("Mocap tracking", exact=True).click()
    page.get_by_text("Tracking off.", exact=True).wait_for(timeout=20_000)
    # The widest values the axes are sized for, shown as tracking would show them.
    t = np.linspace(-panel.window, 0.0, 200)
    panel.plot.data = (t, 1500.0 * np.abs(np.sin(t)), 0.0125 * np.abs(np.cos(t)))
    canvas = plot.locator("canvas")

    def values_drawn() -> bool:
        return bool(ink(page, canvas)[:, : canvas.bounding_box()["width"] // 3].any())

    wait_for(values_drawn, what="the plot redrawn")
    mask = ink(page, canvas)
    edges = {"left": mask[:, :2], "right": mask[:, -2:], "top": mask[:2], "bottom": mask[-2:]}
    assert not any(edge.any() for edge in edges.values()), {
        side: int(edge.sum()) for side, edge in edges.items()
    }
    page.get_by_text("Feedback (mocap)", exact=True).click()  # close it again


def test_touching_within_the_guard_s_tolerance_reads_touching(studio: Studio, page: Any) -> None:
    studio.grow_panel.select_scene("wall_one_hole")
    guard, robot, controller = studio.collision_guard, studio.robot, studio.controller
    here = np.asarray(controller.state()["measured_tendons"])
    clear = guard.contact(here)
    assert clear is not None and clear.check.min_clearance > 0
    collider, T = scene_collider("wall_one_hole"), studio.T_world_base
    rng = np.random.default_rng(7)
    deep = None
    for _ in range(400):  # a configuration whose body is in the wall
        q = rng.uniform(robot.tendon_lower, robot.tendon_upper)
        world = backbone_points(robot, q, points_per_module=5) @ T[:3, :3].T + T[:3, 3]
        check = collider.check_body(world, float(robot.radii.max()))
        if check.min_clearance < -2 * guard.tolerance:
            deep = q
            break
    assert deep is not None
    low, high = 0.0, 1.0  # along here -> deep: half the guard's tolerance into the wall
    for _ in range(60):
        middle = 0.5 * (low + high)
        contact = guard.contact(here + middle * (deep - here))
        assert contact is not None
        low, high = (
            (low, middle)
            if contact.check.min_clearance < -0.5 * guard.tolerance
            else (
                middle,
                high,
            )
        )
    touching = here + high * (deep - here)
    contact = guard.contact(touching)
    assert contact is not None and -guard.tolerance < contact.check.min_clearance < 0
    within = f"(within {guard.tolerance * 1e3:g} mm"  # the guard's own tolerance
    controller.set_collision_guard(None)  # the way there may pass deeper
    try:
        controller.play(np.repeat(touching[None], 40, axis=0), dt=0.1, name="to the wall")
        page.get_by_text(f"Touching wall {within}", exact=False).first.wait_for(timeout=40_000)
    finally:
        controller.set_collision_guard(guard)
    wait_for(lambda: "**Touching** wall" in studio.device_readout.content, what="Device")
    assert "COLLISION" not in studio.device_readout.content + studio.readout.content
    wait_for(
        lambda: f"Actual arm touching** wall {within}" in studio.grow_panel.readout.content,
        what="the Grow panel's readout",
    )
    assert "COLLISION" not in studio.grow_panel.readout.content
    studio.grow_panel.select_scene("default")
    wait_for(lambda: "Touching" not in studio.device_readout.content, what="the line gone")
