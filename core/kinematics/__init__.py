"""Constant-curvature kinematics: tendons <-> arcs, forward kinematics, Jacobian, backbone.

Frames: the robot base frame has z along the unbent arm; SI units (m, rad).
"""

from core._symbolic import KinematicModel, kinematic_model
from core.kinematics.arc_backbone import arc_backbone_points
from core.kinematics.arcs import (
    arc_parameters,
    arc_parameters_unchecked,
    arcs_within_bounds,
    bending_coordinates,
    tendons_from_arcs,
)
from core.kinematics.forward import (
    backbone_points,
    forward_kinematics,
    jacobian,
    module_frames,
    segment_transform,
)
from core.kinematics.module_limits import clamp_arcs, max_bend_angle

__all__ = [
    "KinematicModel",
    "arc_backbone_points",
    "arc_parameters",
    "arc_parameters_unchecked",
    "arcs_within_bounds",
    "backbone_points",
    "bending_coordinates",
    "clamp_arcs",
    "forward_kinematics",
    "jacobian",
    "kinematic_model",
    "max_bend_angle",
    "module_frames",
    "segment_transform",
    "tendons_from_arcs",
]
