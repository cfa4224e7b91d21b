"""A scene's obstacles and gravity, in the robot base frame the physics twin lives in."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from app.scenes.scene import Box, Cylinder, Scene, Sphere
from core.errors import InvalidInput
from core.physics import ObstacleShape, TwinOptions
from core.robot import Robot

GRAVITY = 9.81
"""Standard gravity (m/s²); the world's gravity points along world -z."""

_CYLINDER_AXIS = {
    "x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "z": np.eye(3),
}


def mounting_pose(robot: Robot) -> NDArray[np.float64]:
    """T_world_base (4, 4) of the robot file's mounting: upright, or hanging (base z down)."""
    T = np.eye(4)
    if robot.mounting == "hanging":
        T[:3, :3] = np.diag([1.0, -1.0, -1.0])
    return T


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
    """T_world_base (4, 4) of the twin: the scene's base, or the robot file's mounting.

    As in the studio, a scene that leaves the arm upright at the origin with nothing to
    collide with keeps the robot file's own mounting (upright or hanging).
    """
    if scene is None:
        return mounting_pose(robot)
    T = scene.T_world_base
    if np.allclose(T, np.eye(4)) and not scene.obstacles:
        return mounting_pose(robot)
    return T


def twin_options(robot: Robot, scene: Scene | None, *, payload_grams: float = 0.0) -> TwinOptions:
    """Gravity along the mounting, the scene's obstacles and a tip payload (g) for the twin.

    Raises:
        InvalidInput: a payload outside [0, 5000] g (field ``payload``).
    """
    if not np.isfinite(payload_grams) or not 0.0 <= payload_grams <= 5000.0:
        raise InvalidInput("payload", f"must be in [0, 5000] g, got {payload_grams}")
    return TwinOptions(
        gravity=gravity_in_base(twin_base_pose(robot, scene)),
        payload=payload_grams / 1000.0,
        obstacles=obstacles_in_base(scene) if scene is not None else (),
    )
