"""A scene's canvas as the LED drawing plane: where the canvas is, the LED facing it."""

from __future__ import annotations

import numpy as np

from app.paths.canvas_plane import canvas_plane


def test_the_led_faces_the_canvas_whichever_way_its_normal_points() -> None:
    T_world_base = np.eye(4)
    T_world_base[2, 3] = 0.045  # the base plate above the floor
    for normal in ([-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]):
        canvas = {
            "center": np.array([0.25, 0.0, 0.40]),
            "normal": np.array(normal),
            "size": np.array([0.3, 0.3]),
        }
        plane = canvas_plane(canvas, T_world_base)
        np.testing.assert_allclose(plane.origin, [0.25, 0.0, 0.355])
        np.testing.assert_allclose(plane.normal, [1.0, 0.0, 0.0])
        np.testing.assert_allclose(plane.up, [0.0, 0.0, 1.0])
