"""A scene's canvas as the LED drawing plane in the robot base frame."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.paths import DrawingPlane


def canvas_plane(
    canvas: dict[str, NDArray[np.float64]], T_world_base: NDArray[np.float64]
) -> DrawingPlane:
    """The drawing plane (base frame) of a scene's canvas (world frame, see
    :class:`app.scenes.scene.Scene`), for an arm mounted at ``T_world_base`` (4, 4) (m).

    The plane's origin is the canvas centre; the LED (the plane normal) faces from the arm
    towards the canvas whichever way the file's normal points; "up" is the world's up (the
    world's x for a horizontal canvas), so text reads upright.
    """
    R, t = T_world_base[:3, :3], T_world_base[:3, 3]
    origin = R.T @ (np.asarray(canvas["center"], dtype=float) - t)
    normal = R.T @ np.asarray(canvas["normal"], dtype=float)
    normal /= np.linalg.norm(normal)
    if float(normal @ origin) < 0.0:  # the LED looks away from the base, at the canvas
        normal = -normal
    up = R.T @ np.array([0.0, 0.0, 1.0])
    if abs(float(up @ normal)) > 0.99:
        up = R.T @ np.array([1.0, 0.0, 0.0])
    return DrawingPlane(origin=origin, normal=normal, up=up)
