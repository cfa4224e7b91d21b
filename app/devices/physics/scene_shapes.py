"""A scene's obstacles, the floor and gravity, in the robot base frame the physics twin lives in."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.scenes.mounting import base_pose, scene_base_pose
from app.scenes.scene import Box, Cylinder, Scene, Sphere
from core.errors import InvalidInput
from core.physics import ObstacleShape, TwinOptions
from core.robot import Robot

GRAVITY = 9.81
"""Standard gravity (m/s²); the world's gravity points along world -z."""
FLOOR_NAME = "floor"
"""The ground's name in the twin's contacts (``ground`` if a scene's obstacle has this one)."""

_CYLINDER_AXIS = {
    "x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "z": np.eye(3),
}


def gravity_in_base(
    T_world_base: NDArray[np.float64], *, g: float = GRAVITY
) -> NDArray[np.float64]:
    """World gravity (0, 0, -g) in the base frame (3,) (m/s²)."""
    return np.asarray(T_world_base, dtype=float)[:3, :3].T @ np.array([0.0, 0.0, -g])


def obstacles_in_base(scene: Scene) -> tuple[ObstacleShape, ...]:
    """The scene's collision shapes (not its drawn-only objects) in its base frame."""
    T = scene.T_world_base
    R_base_world = T[:3, :3].T
    shapes = []
    for shape in scene.obstacles:
        center = R_base_world @ (np.asarray(shape.center, dtype=float) - T[:3, 3])
        if isinstance(shape, Box):
            kind, size, R = "box", np.asarray(shape.size, dtype=float), np.eye(3)
        elif isinstance(shape, Sphere):
            kind, size, R = "sphere", np.array([shape.radius]), np.eye(3)
        elif isinstance(shape, Cylinder):
            kind, size = "cylinder", np.array([shape.radius, shape.height])
            R = _CYLINDER_AXIS[shape.axis]
        else:  # pragma: no cover - the scene reader knows no other shapes
            raise TypeError(f"unknown shape {shape!r}")
        shapes.append(
            ObstacleShape(
                name=shape.name, kind=kind, center=center, size=size, rotation=R_base_world @ R
            )
        )
    return tuple(shapes)


def twin_base_pose(robot: Robot, scene: Scene | None) -> NDArray[np.float64]:
    """T_world_base (4, 4) of the twin: where the studio stands the arm in ``scene`` (the
    robot file's own mounting without one, or for a scene that leaves the arm upright at the
    origin with nothing to collide with)."""
    default = base_pose(robot.mounting, robot.max_reach)
    return default if scene is None else scene_base_pose(scene, default)


def floor_in_base(T_world_base: NDArray[np.float64], *, name: str = FLOOR_NAME) -> ObstacleShape:
    """The ground (the world plane z = 0, solid below) as a plane in the base frame."""
    T = np.asarray(T_world_base, dtype=float)
    R_base_world = T[:3, :3].T
    return ObstacleShape(
        name=name,
        kind="plane",
        center=R_base_world @ -T[:3, 3],
        size=np.zeros(0),
        rotation=R_base_world,
    )


def twin_options(robot: Robot, scene: Scene | None, *, payload_grams: float = 0.0) -> TwinOptions:
    """Gravity along the mounting, the floor, the scene's obstacles and a tip payload (g).

    Raises:
        InvalidInput: a payload outside [0, 5000] g (field ``payload``).
    """
    if not np.isfinite(payload_grams) or not 0.0 <= payload_grams <= 5000.0:
        raise InvalidInput("payload", f"must be in [0, 5000] g, got {payload_grams}")
    T = twin_base_pose(robot, scene)
    obstacles = obstacles_in_base(scene) if scene is not None else ()
    taken = {shape.name for shape in obstacles}
    floor = floor_in_base(T, name=FLOOR_NAME if FLOOR_NAME not in taken else "ground")
    return TwinOptions(
        gravity=gravity_in_base(T),
        payload=payload_grams / 1000.0,
        obstacles=(floor, *obstacles),
    )
