"""The reachable workspace for the studio, REST and jobs: requests as dicts, exports."""

from app.workspace.exports import workspace_npz, workspace_ply, workspace_png
from app.workspace.service import run_workspace, voxel_result

__all__ = ["run_workspace", "voxel_result", "workspace_npz", "workspace_ply", "workspace_png"]
