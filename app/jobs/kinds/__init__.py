"""The job kinds, one file each: IK batches, trajectories and sweeps; grow-to-shape and its
sweep; LED drawings; the reachable workspace."""

from app.jobs.kinds.draw import DRAW
from app.jobs.kinds.grow import GROW
from app.jobs.kinds.grow_sweep import GROW_SWEEP
from app.jobs.kinds.ik_batch import IK_BATCH, IkBatchParams
from app.jobs.kinds.ik_sweep import SWEEP, SweepParams
from app.jobs.kinds.ik_trajectory import IK_TRAJECTORY
from app.jobs.kinds.workspace import WORKSPACE

__all__ = [
    "DRAW",
    "GROW",
    "GROW_SWEEP",
    "IK_BATCH",
    "IK_TRAJECTORY",
    "SWEEP",
    "WORKSPACE",
    "IkBatchParams",
    "SweepParams",
]
