"""Origami Studio core: pure numerics for tendon-driven extensible continuum arms.

Frames: the robot base frame has z along the unbent arm; everything is SI (m, rad, s).
Subpackages: ``kinematics``, ``ik``, ``grow``, ``paths``, ``control``; this module lists the
names most callers need.
"""

from core.grow import GrowthResult, fit_arcs, grow_to_shape, plan_insertion
from core.ik import (
    IK_METHODS,
    BatchSolution,
    IKMethod,
    IKOptions,
    IKSolution,
    IKStatus,
    TargetBatch,
    TrajectorySolution,
    solve_ik,
    solve_ik_batch,
    solve_trajectory,
)
from core.kinematics import (
    arc_parameters,
    backbone_points,
    bending_coordinates,
    forward_kinematics,
    jacobian,
    module_frames,
    segment_transform,
    tendons_from_arcs,
)
from core.metrics import smoothness
from core.paths import DrawingPlane, LedPathPlan, plan_led_path
from core.presets import pick_and_place_targets
from core.robot import Actuation, ModuleSpec, Robot, robot_from_dict, robot_to_dict
from core.targets import Target, TargetKind

__all__ = [
    "IK_METHODS",
    "Actuation",
    "BatchSolution",
    "DrawingPlane",
    "GrowthResult",
    "IKMethod",
    "IKOptions",
    "IKSolution",
    "IKStatus",
    "LedPathPlan",
    "ModuleSpec",
    "Robot",
    "Target",
    "TargetBatch",
    "TargetKind",
    "TrajectorySolution",
    "arc_parameters",
    "backbone_points",
    "bending_coordinates",
    "fit_arcs",
    "forward_kinematics",
    "grow_to_shape",
    "jacobian",
    "module_frames",
    "pick_and_place_targets",
    "plan_insertion",
    "plan_led_path",
    "robot_from_dict",
    "robot_to_dict",
    "segment_transform",
    "smoothness",
    "solve_ik",
    "solve_ik_batch",
    "solve_trajectory",
    "tendons_from_arcs",
]
