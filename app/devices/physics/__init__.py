"""The arm's physics twin (MuJoCo): the compiled model, the scene in its frame, the device."""

from app.devices.physics.device import PhysicsDevice, PhysicsSnapshot
from app.devices.physics.scene_shapes import (
    gravity_in_base,
    mounting_pose,
    obstacles_in_base,
    twin_base_pose,
    twin_options,
)
from app.devices.physics.twin import ArmTwin, Contact

__all__ = [
    "ArmTwin",
    "Contact",
    "PhysicsDevice",
    "PhysicsSnapshot",
    "gravity_in_base",
    "mounting_pose",
    "obstacles_in_base",
    "twin_base_pose",
    "twin_options",
]
