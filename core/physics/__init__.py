"""The physics twin's model: MJCF text generated from the robot file (pure strings/numpy)."""

from core.physics.mjcf import (
    BASE_BODY,
    PAYLOAD_BODY,
    ObstacleShape,
    TwinOptions,
    arm_mjcf,
    joint_positions,
    link_body,
    plate_body,
    rest_lengths_of_valid,
    tendon_name,
    tendon_rest_lengths,
)

__all__ = [
    "BASE_BODY",
    "PAYLOAD_BODY",
    "ObstacleShape",
    "TwinOptions",
    "arm_mjcf",
    "joint_positions",
    "link_body",
    "plate_body",
    "rest_lengths_of_valid",
    "tendon_name",
    "tendon_rest_lengths",
]
