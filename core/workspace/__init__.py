"""The reachable workspace of the arm: tendon samples within bounds, their tip positions and
axes, a dexterity measure per point, voxels for display, the placements of a path in them and
the region reachable past a wall (base frame, SI units)."""

from core.kinematics import DEXTERITY_UNITS, TipBatch, smallest_singular_values, tip_batch
from core.workspace.explore import (
    DEFAULT_AXIS,
    DEFAULT_AXIS_TOLERANCE,
    WorkspaceSamples,
    WorkspaceTarget,
    sample_workspace,
)
from core.workspace.obstacle_clearance import ObstacleShapes
from core.workspace.past_wall import (
    BODY_POINTS_PER_MODULE,
    WallPlane,
    WallReach,
    reach_past_wall,
    step_past_wall,
)
from core.workspace.placements import MAX_PATH_POINTS, PathPlacements, check_path, path_placements
from core.workspace.sampling import sample_tendons
from core.workspace.voxels import VoxelGrid, Voxels, VoxelTally, shell_mask

__all__ = [
    "BODY_POINTS_PER_MODULE",
    "DEFAULT_AXIS",
    "DEFAULT_AXIS_TOLERANCE",
    "DEXTERITY_UNITS",
    "MAX_PATH_POINTS",
    "ObstacleShapes",
    "PathPlacements",
    "TipBatch",
    "VoxelGrid",
    "VoxelTally",
    "Voxels",
    "WallPlane",
    "WallReach",
    "WorkspaceSamples",
    "WorkspaceTarget",
    "check_path",
    "path_placements",
    "reach_past_wall",
    "sample_tendons",
    "sample_workspace",
    "shell_mask",
    "smallest_singular_values",
    "step_past_wall",
    "tip_batch",
]
