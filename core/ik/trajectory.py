"""Trajectory IK: warm-started step by step (as in the paper), or one smooth whole solve."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.ik._solve_context import SolveRun
from core.ik._solvers import solve_run, target_rotation
from core.ik.types import (
    IKMethod,
    IKOptions,
    IKStatus,
    TrajectoryMode,
    TrajectorySolution,
    check_method,
)
from core.ik.whole_trajectory import smooth_whole_trajectory
from core.metrics import smoothness
from core.robot import Robot
from core.rotations import frames_with_z
from core.targets import Target

MAX_TRAJECTORY_STEPS = 10_000


def _check_targets(targets: Sequence[Target]) -> list[Target]:
    targets = list(targets)
    if not targets:
        raise InvalidInput("targets", "at least one target is required")
    if len(targets) > MAX_TRAJECTORY_STEPS:
        raise InvalidInput(
            "targets", f"at most {MAX_TRAJECTORY_STEPS} per trajectory, got {len(targets)}"
        )
    for i, t in enumerate(targets):
        if not isinstance(t, Target):
            raise InvalidInput(f"targets[{i}]", f"expected a Target, got {type(t).__name__}")
    kinds = {t.kind for t in targets}
    if len(kinds) > 1:
        raise InvalidInput("targets", f"all targets must be of one kind, got {sorted(kinds)}")
    return targets


def _rotations_colmajor(targets: list[Target]) -> NDArray[np.float64]:
    """(K, 9) target frames column-major, bit for bit :func:`target_rotation`'s."""
    K = len(targets)
    kind = targets[0].kind
    if kind == "position":
        return np.tile(np.eye(3).ravel(order="F"), (K, 1))
    if kind == "position_axis":
        axes = np.stack([t.axis for t in targets])  # type: ignore[misc]
        return frames_with_z(axes).transpose(0, 2, 1).reshape(K, 9)
    return np.stack([target_rotation(t).ravel(order="F") for t in targets])


def solve_trajectory(
    robot: Robot,
    targets: Sequence[Target],
    *,
    method: IKMethod = "cost3",
    mode: TrajectoryMode = "stepwise",
    initial: ArrayLike | None = None,
    options: IKOptions | None = None,
) -> TrajectorySolution:
    """Tendon trajectory through ``targets`` (all of one kind), starting from ``initial``.

    Args:
        robot: The robot.
        targets: Desired tip targets per step (at most 10,000).
        method: IK method for each step ("stepwise"), or the warm start of "whole".
        mode: "stepwise" solves each step warm-started from the previous one (as in the paper);
            "whole" then minimizes the sum of squared tendon changes over all steps subject to
            every step's target (its best effort where unreachable) and the bounds.
        initial: Tendons before the first step (N, 3) (m). Default: none — the first step
            starts its solve from a straight arm, and (in "whole" mode) is free to choose
            where to begin; the move to it is not counted in the smoothness.
        options: Solver settings.

    Raises:
        ValueError: bad targets, method, mode or initial tendons.
    """
    check_method(method)
    if mode not in ("stepwise", "whole"):
        raise InvalidInput("mode", f"must be 'stepwise' or 'whole', got {mode!r}")
    targets = _check_targets(targets)
    options = options or IKOptions()
    anchored = initial is not None
    q0 = (
        robot.check_tendons(initial, name="initial").reshape(-1)
        if anchored
        else robot.straight_tendons().reshape(-1)
    )
    t0 = time.perf_counter()
    K = len(targets)
    rotations = _rotations_colmajor(targets)
    runs: list[SolveRun] = []
    totals: list[int] = []
    step_times: list[float] = []
    q_prev = q0
    clock = time.perf_counter
    for target, rotation in zip(targets, rotations, strict=True):
        t_step = clock()
        run, total = solve_run(
            robot,
            target,
            method=method,
            initial=q_prev,
            previous=q_prev,
            options=options,
            rotation=rotation,
        )
        runs.append(run)
        totals.append(total)
        step_times.append(clock() - t_step)
        q_prev = run.q  # private to the run: the solver copies it into its own buffers
    Q = np.array([r.q for r in runs])
    poses = np.array([r.pose for r in runs])
    position_errors = np.array([r.position_error for r in runs])
    orientation_errors = np.array([r.orientation_error for r in runs])
    iterations = np.array(totals, dtype=np.int64)
    solve_times = np.array(step_times)
    statuses: list[IKStatus] = [r.status for r in runs]
    tendons = Q.reshape(K, robot.n_modules, 3)
    T = np.tile(np.eye(4), (K, 1, 1))
    T[:, :3, 3] = poses[:, :3]
    T[:, :3, :3] = poses[:, 3:].reshape(K, 3, 3).transpose(0, 2, 1)
    stepwise = TrajectorySolution(
        tendons=tendons,
        tip_transforms=T,
        position_errors=position_errors,
        orientation_errors=orientation_errors,
        statuses=tuple(statuses),
        solve_times=solve_times,
        iterations=iterations,
        smoothness=smoothness(tendons, initial=q0 if anchored else None),
        total_time=time.perf_counter() - t0,
        mode="stepwise",
        method=method,
    )
    if mode == "stepwise":
        return stepwise
    return smooth_whole_trajectory(
        robot, targets, stepwise, q0=q0, anchored=anchored, options=options, t0=t0
    )
