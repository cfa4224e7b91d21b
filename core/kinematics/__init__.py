"""Constant-curvature kinematics: tendons <-> arcs, forward kinematics, Jacobian, backbone,
and the tips and dexterity of many configurations in one compiled call.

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
from core.kinematics.dexterity import DEXTERITY_UNITS, smallest_singular_values
from core.kinematics.forward import (
    backbone_points,
    forward_kinematics,
    jacobian,
    module_frames,
    segment_transform,
)
from core.kinematics.module_limits import clamp_arcs, max_bend_angle
from core.kinematics.tip_batch import TipBatch, tip_batch

__all__ = [
    "DEXTERITY_UNITS",
    "KinematicModel",
    "TipBatch",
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
    "smallest_singular_values",
    "tendons_from_arcs",
    "tip_batch",
]
