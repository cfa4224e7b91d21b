"""Origami Studio core: pure numerics for tendon-driven extensible continuum arms.

Frames: the robot base frame has z along the unbent arm; everything is SI (m, rad, s).
"""

from core.arcs import arc_parameters, bending_coordinates, tendons_from_arcs
from core.ik import solve_ik
from core.ik_batch import BatchSolution, TargetBatch, solve_ik_batch
from core.ik_trajectory import TrajectorySolution, solve_trajectory
from core.ik_types import IK_METHODS, IKMethod, IKOptions, IKSolution, IKStatus
from core.kinematics import (
    backbone_points,
    forward_kinematics,
    jacobian,
    module_frames,
    segment_transform,
)
from core.metrics import smoothness
from core.presets import pick_and_place_targets
from core.robot import Actuation, ModuleSpec, Robot, robot_from_dict, robot_to_dict
from core.targets import Target, TargetKind

__all__ = [
    "IK_METHODS",
    "Actuation",
    "BatchSolution",
    "IKMethod",
    "IKOptions",
    "IKSolution",
    "IKStatus",
    "ModuleSpec",
    "Robot",
    "Target",
    "TargetBatch",
    "TargetKind",
    "TrajectorySolution",
    "arc_parameters",
    "backbone_points",
    "bending_coordinates",
    "forward_kinematics",
    "jacobian",
    "module_frames",
    "pick_and_place_targets",
    "robot_from_dict",
    "robot_to_dict",
    "segment_transform",
    "smoothness",
    "solve_ik",
    "solve_ik_batch",
    "solve_trajectory",
    "tendons_from_arcs",
]
