"""Trajectory IK: warm-started step by step (as in the paper), or one smooth whole solve."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.ik._solvers import solve_checked
from core.ik.types import (
    IKMethod,
    IKOptions,
    IKSolution,
    TrajectoryMode,
    TrajectorySolution,
    check_method,
)
from core.ik.whole_trajectory import smooth_whole_trajectory
from core.metrics import smoothness
from core.robot import Robot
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


def _pack(
    robot: Robot,
    steps: list[IKSolution],
    *,
    q0: NDArray[np.float64] | None,
    total: float,
    mode: TrajectoryMode,
    method: IKMethod,
) -> TrajectorySolution:
    tendons = np.stack([s.tendons for s in steps])
    return TrajectorySolution(
        tendons=tendons,
        tip_transforms=np.stack([s.T_base_tip for s in steps]),
        position_errors=np.array([s.position_error for s in steps]),
        orientation_errors=np.array([s.orientation_error for s in steps]),
        statuses=tuple(s.status for s in steps),
        solve_times=np.array([s.solve_time for s in steps]),
        iterations=np.array([s.iterations for s in steps], dtype=np.int64),
        smoothness=smoothness(tendons, initial=q0),
        total_time=total,
        mode=mode,
        method=method,
    )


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
    steps: list[IKSolution] = []
    q_prev = q0
    for target in targets:
        sol = solve_checked(
            robot, target, method=method, initial=q_prev, previous=q_prev, options=options
        )
        steps.append(sol)
        q_prev = sol.tendons.reshape(-1)
    stepwise = _pack(
        robot,
        steps,
        q0=q0 if anchored else None,
        total=time.perf_counter() - t0,
        mode="stepwise",
        method=method,
    )
    if mode == "stepwise":
        return stepwise
    return smooth_whole_trajectory(
        robot, targets, stepwise, q0=q0, anchored=anchored, options=options, t0=t0
    )
