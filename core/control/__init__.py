"""Control: motor model, encoder counts, pose feedback and the hand-made plant mismatch."""

from core.control.encoder_counts import counts_to_tendons, tendons_to_counts
from core.control.motor_model import (
    MotorParams,
    MotorState,
    encoder_reading,
    motor_params,
    motor_step,
)
from core.control.plant_mismatch import ModelMismatch, true_tip_transform
from core.control.pose_feedback import (
    FeedbackGains,
    feedback_step,
    pose_errors,
    task_error,
    task_jacobian,
)

__all__ = [
    "FeedbackGains",
    "ModelMismatch",
    "MotorParams",
    "MotorState",
    "counts_to_tendons",
    "encoder_reading",
    "feedback_step",
    "motor_params",
    "motor_step",
    "pose_errors",
    "task_error",
    "task_jacobian",
    "tendons_to_counts",
    "true_tip_transform",
]
