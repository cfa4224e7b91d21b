"""The arm's physics twin (MuJoCo): the compiled model, the scene in its frame, the device."""

from app.devices.physics.device import PhysicsDevice, PhysicsSnapshot
from app.devices.physics.scene_shapes import (
    FLOOR_NAME,
    floor_in_base,
    gravity_in_base,
    obstacles_in_base,
    twin_base_pose,
    twin_options,
)
from app.devices.physics.twin import ArmTwin, Contact

__all__ = [
    "FLOOR_NAME",
    "ArmTwin",
    "Contact",
    "PhysicsDevice",
    "PhysicsSnapshot",
    "floor_in_base",
    "gravity_in_base",
    "obstacles_in_base",
    "twin_base_pose",
    "twin_options",
]
