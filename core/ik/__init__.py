"""Inverse kinematics: single targets, batches and trajectories (the paper's DLS and Costs 1-3)."""

from core.ik.batch import BatchSolution, TargetBatch, solve_ik_batch
from core.ik.solve import solve_ik
from core.ik.trajectory import MAX_TRAJECTORY_STEPS, solve_trajectory
from core.ik.types import (
    IK_METHODS,
    IKMethod,
    IKOptions,
    IKSolution,
    IKStatus,
    TrajectoryMode,
    TrajectorySolution,
    check_method,
)

__all__ = [
    "IK_METHODS",
    "MAX_TRAJECTORY_STEPS",
    "BatchSolution",
    "IKMethod",
    "IKOptions",
    "IKSolution",
    "IKStatus",
    "TargetBatch",
    "TrajectoryMode",
    "TrajectorySolution",
    "check_method",
    "solve_ik",
    "solve_ik_batch",
    "solve_trajectory",
]
