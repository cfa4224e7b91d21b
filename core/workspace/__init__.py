"""The reachable workspace of the arm: tendon samples within bounds, their tip positions and
axes, a dexterity measure per point, and voxels for display (base frame, SI units)."""

from core.workspace.dexterity import DEXTERITY_UNITS, smallest_singular_values
from core.workspace.explore import (
    DEFAULT_AXIS,
    DEFAULT_AXIS_TOLERANCE,
    WorkspaceSamples,
    WorkspaceTarget,
    sample_workspace,
)
from core.workspace.sampling import sample_tendons
from core.workspace.tip_batch import TipBatch, tip_batch
from core.workspace.voxels import VoxelGrid, Voxels, VoxelTally, shell_mask

__all__ = [
    "DEFAULT_AXIS",
    "DEFAULT_AXIS_TOLERANCE",
    "DEXTERITY_UNITS",
    "TipBatch",
    "VoxelGrid",
    "VoxelTally",
    "Voxels",
    "WorkspaceSamples",
    "WorkspaceTarget",
    "sample_tendons",
    "sample_workspace",
    "shell_mask",
    "smallest_singular_values",
    "tip_batch",
]
