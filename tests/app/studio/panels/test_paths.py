"""The LED-paths panel in-process (no browser): text -> plan -> play with the LED on the
simulator, the long-exposure trail, refusal of out-of-reach plans, SVG, clicks and exports."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator

import numpy as np
import pytest
import viser
from origami_testing import RunningStudio, wait_for

from app.devices.simulator import SimulatorDevice
from app.live.control_loop import ControlFrame
from app.studio.panels.paths import REACH_MAP_DEPTH, REACH_MAP_NODE, PathsPanel
from app.studio.studio import Studio
from core.paths import DrawingPlane, distances_to_strokes

pytestmark = pytest.mark.processes

SQUARE_SVG = b"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 10 10">
<polyline points="1,1 9,1 9,9 1,9" fill="none"/></svg>"""


@pytest.fixture
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


def small_wpi(panel: PathsPanel) -> None:
    panel.height.value = 20.0  # mm
    panel.tip_speed.value = 30.0  # mm/s
    assert panel.set_text("WPI")
    assert len(panel.strokes) >= 3


def test_wpi_plays_with_the_led_and_leaves_a_trail_only_while_it_is_on(studio: Studio) -> None:
    panel = studio.paths_panel
    controller = studio.controller
    small_wpi(panel)
    plan = panel.plan()
    assert plan is not None and plan.reachable and plan.ik_mode == "whole"
    assert "Duration" in panel.plan_readout.content and "Smoothness" in panel.plan_readout.content
    assert not panel.play_button.disabled

    frames: list[tuple[bool, int]] = []
    lock = threading.Lock()

    def record(frame: ControlFrame) -> None:  # runs after the panel's own listener
        with lock:
            frames.append((frame.device.led, len(panel.trail.points)))

    controller.add_frame_listener(record)
    controller.start()
    panel.speed.value = 2.0
    assert panel.play()
    playback = controller.current_playback
    assert playback is not None and playback is panel.handle and playback.owner == "LED paths"
    wait_for(lambda: playback.status().finished, timeout=60.0, what="the drawing to finish")
    wait_for(lambda: panel.recording is not None, timeout=5.0, what="the recording")
    n = len(frames)
    wait_for(lambda: len(frames) > n + 2, timeout=5.0, what="frames after the end")

    with lock:
        led = np.array([f[0] for f in frames])
        counts = np.array([f[1] for f in frames])
    switched_on = np.count_nonzero(led[1:] & ~led[:-1])
    assert switched_on >= len(panel.strokes)  # on for every stroke, off on travel moves
    assert not led[-1] and not controller.state()["device"]["led"]  # off at the end
    print(f"trail RMS deviation {np.sqrt(np.mean(panel.trail_deviation() ** 2)) * 1e3:.3f} mm")
    growth = np.diff(counts)
    assert np.all(growth[~led[1:]] == 0)  # no trail while the LED is off
    assert growth[led[1:]].sum() > 20
    deviation = panel.trail_deviation()
    assert len(deviation) == len(panel.trail.points)
    assert np.sqrt(np.mean(deviation**2)) < 2e-3  # the measured tip follows the strokes
    assert "RMS" in panel.run_readout.content
    assert panel.trail.segment_count > 0

    recording = panel.recording
    assert recording is not None and len(recording) > 1000
    csv_text = panel.export_commands("csv")
    assert csv_text is not None and csv_text.startswith("t_s,led,q1_1_m")
    assert "1" in {row.split(",")[1] for row in csv_text.splitlines()[1:]}
    json_text = panel.export_commands("json")
    assert json_text is not None and json.loads(json_text)["reachable"] is True

    panel.show_trail.value = False
    assert not panel.trail.visible
    panel.trail.clear()
    assert len(panel.trail.points) == 0 and panel.trail.segment_count == 0


def test_out_of_reach_plans_are_refused_and_nothing_is_sent(studio: Studio) -> None:
    panel = studio.paths_panel
    device = studio.controller.device
    assert isinstance(device, SimulatorDevice)
    high = panel.plane.from_plane(np.array([[-0.02, 0.32], [0.02, 0.32]]))  # above the reach
    panel.set_strokes([high], source="test")
    plan = panel.plan()
    assert plan is not None and not plan.reachable
    assert "out of reach" in panel.plan_readout.content
    assert panel.play_button.disabled
    assert panel.play() is False
    assert studio.controller.loop.playback is None
    assert device.commands_received == 0 and not device.read_state().led


def test_bad_input_is_refused_without_losing_the_strokes(studio: Studio) -> None:
    panel = studio.paths_panel
    assert panel.load_svg(SQUARE_SVG)
    square = panel.strokes
    assert len(square) == 1 and len(square[0]) >= 4
    assert np.abs(panel.plane.distance(square[0])).max() < 1e-9  # on the drawing plane
    assert not panel.load_svg(b"<svg><path d='M 0 0 L")
    assert not panel.set_text("W\u00e9")  # unsupported character
    assert panel.strokes is square
    panel.set_strokes((), source="")
    assert panel.plan() is None


def test_clicks_on_the_plane_add_waypoints_and_the_draw_page_hook_shows_strokes(
    studio: Studio,
) -> None:
    panel = studio.paths_panel
    plane = panel.plane
    scene = studio.server.scene
    before = len(scene._scene_pointer_cb)
    panel.set_draw_mode(True)
    panel.set_draw_mode(True)  # idempotent: one callback
    assert len(scene._scene_pointer_cb) == before + 1
    origin = plane.origin + 0.3 * plane.normal + 0.01 * plane.up
    hit = plane.intersect_ray(origin, -plane.normal)
    assert hit is not None
    np.testing.assert_allclose(hit, plane.origin + 0.01 * plane.up, atol=1e-12)
    assert plane.intersect_ray(origin, plane.normal) is None  # pointing away
    panel.add_waypoint(hit)
    panel.add_waypoint(hit + 0.02 * plane.right)
    panel.start_new_stroke()
    panel.add_waypoint(hit - 0.02 * plane.up)
    assert [len(s) for s in panel.strokes] == [2, 1]
    panel.set_draw_mode(False)
    assert len(scene._scene_pointer_cb) == before and not panel.draw_mode.value

    drawing = [plane.from_plane(np.array([[0.0, 0.0], [0.03, 0.01], [0.05, 0.0]]))]
    panel.show_drawing(drawing)
    assert len(panel.strokes) == 1
    assert "**1 stroke** (3 points) from the drawing page" in panel.plan_readout.content
    d = distances_to_strokes(drawing[0], panel.strokes)
    assert d.max() < 1e-12


def test_the_led_canvas_scene_draws_on_its_canvas(running_studio: RunningStudio) -> None:
    with running_studio(scene_name="led_canvas") as studio:
        panel = studio.paths_panel
        np.testing.assert_allclose(panel.plane.origin, [0.25, 0.0, 0.355], atol=1e-9)
        assert panel.half_size == (0.15, 0.15)
        assert panel.set_text("WPI")
        uv = panel.plane.to_plane(np.concatenate(panel.strokes))
        assert np.abs(uv).max() <= 0.15  # "WPI" inside the 30 cm canvas
        state = studio.controller.state()["led_drawing"]
        np.testing.assert_allclose(state["plane"]["origin"], panel.plane.origin)
        assert state["canvas"]["area"] == pytest.approx([-0.15, 0.15, -0.15, 0.15])
        assert panel.plane_label.text == state["canvas"]["label"] == "LED canvas 0.30 × 0.30 m"
        assert panel.plane_label.visible  # the text is LED work
        studio.grow_panel.select_scene("default")
        assert panel.half_size[0] > 0.15 and panel.strokes == ()
        assert studio.controller.state()["led_drawing"]["canvas"] is None
        assert panel.plane_label.text == "LED drawing plane 0.49 × 0.49 m"
        assert not panel.plane_label.visible and not panel.plane_node.visible  # nothing open


def test_the_reach_heat_map_shows_where_the_led_reaches_on_the_plane(studio: Studio) -> None:
    panel = studio.paths_panel
    panel.set_draw_mode(True)  # LED work: the plane and its heat map show
    worker = panel.show_reach_map()
    if worker is not None:
        worker.join(timeout=120)
    heat_map = wait_for(lambda: panel.reach_map, timeout=120, what="the heat map")
    region = panel.region()
    bins = panel.reach_map_bins
    assert sum(len(b.faces) for b in bins) == 2 * int(region.reachable.sum())  # 1 square each
    centres = np.concatenate([b.vertices.reshape(-1, 4, 3).mean(axis=1) for b in bins])
    np.testing.assert_allclose(region.plane.distance(centres), -REACH_MAP_DEPTH, atol=1e-9)
    uv = region.plane.to_plane(centres)
    j = np.rint((uv[:, 0] - region.u[0]) / region.spacing).astype(int)
    i = np.rint((uv[:, 1] - region.v[0]) / region.spacing).astype(int)
    assert region.reachable[i, j].all()  # a square on each reachable grid point, none else
    margins = [b.margin for b in bins]
    assert margins == sorted(margins) and margins[0][0] == pytest.approx(region.spacing)
    scene = studio.server.scene
    meshes = [scene.get_handle_by_name(f"{REACH_MAP_NODE}/bin_{k}") for k in range(len(bins))]
    brightness = [sum(m.color) for m in meshes if isinstance(m, viser.MeshHandle)]
    assert len(brightness) == len(bins) and brightness[-1] > brightness[0]  # deep is bright
    assert "distance to the edge of reach" in panel.reach_readout.content

    panel.show_reach.value = False
    assert not heat_map.visible
    panel.show_reach.value = True
    assert heat_map.visible
    panel.set_draw_mode(False)  # no strokes, no drawing playing: no LED work shown
    assert not heat_map.visible and not panel.plane_node.visible
    panel.set_draw_mode(True)
    assert heat_map.visible and panel.plane_node.visible

    old = region.plane
    lower = DrawingPlane(origin=old.origin - 0.05 * old.up, normal=old.normal, up=old.up)
    panel.set_plane(lower, half_size=panel.half_size)  # a new plane: a new heat map for it
    wait_for(
        lambda: panel.reach_map is not None and panel.reach_map_bins is not bins,
        timeout=120,
        what="the new plane's heat map",
    )
    moved = panel.reach_map_bins[0].vertices
    np.testing.assert_allclose(lower.distance(moved), -REACH_MAP_DEPTH, atol=1e-9)
