"""Where the arm's base stands in the world: on its motor block on the ground, hanging above
it, or where a scene puts it. The ground is the world plane z = 0 (the studio's grid)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.scenes.scene import Scene

HANGING_CLEARANCE = 0.15
"""Height of a hanging arm's base above its fully extended tip (m)."""
UPRIGHT_BASE_HEIGHT = 0.045
"""Height of an upright arm's base plane above the ground: the motor block sits below (m)."""


def base_pose(mounting: str, max_reach: float) -> NDArray[np.float64]:
    """T_world_base (4, 4): upright on the ground, or hanging with the arm pointing down."""
    T = np.eye(4)
    if mounting == "hanging":
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])  # half turn about x: base z points down
        T[2, 3] = max_reach + HANGING_CLEARANCE
    else:
        T[2, 3] = UPRIGHT_BASE_HEIGHT
    return T


def scene_base_pose(scene: Scene, default: NDArray[np.float64]) -> NDArray[np.float64]:
    """T_world_base (4, 4) of the arm in ``scene`` (the stage base where there is a stage).

    A scene that leaves the arm upright at the origin with nothing to collide with keeps the
    studio's own ``default`` mounting (standing on its motor block, or hanging); any other
    scene places the base exactly where the scene says, so drawings and collision checks agree.
    """
    T = scene.T_world_base
    if np.allclose(T, np.eye(4)) and not scene.obstacles:
        return np.array(default, dtype=np.float64)
    return T
