"""Trajectory IK: step by step with warm start (the seed), or one smooth whole-trajectory solve."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.ik_solvers import solve_checked
from core.ik_types import IKMethod, IKOptions, IKSolution, IKStatus, check_method
from core.metrics import smoothness
from core.robot import Robot
from core.targets import Target

TrajectoryMode = Literal["stepwise", "whole"]

MAX_TRAJECTORY_STEPS = 10_000


@dataclass(frozen=True, eq=False)
class TrajectorySolution:
    """Per-step IK results of a trajectory.

    Attributes:
        tendons: Tendon extensions per step (K, N, 3) (m).
        tip_transforms: Achieved T_base_tip per step (K, 4, 4).
        position_errors: (K,) (m). orientation_errors: (K,) (rad).
        statuses: Status per step.
        solve_times: Wall time per step (K,) (s); for "whole" the total divided evenly.
        iterations: Solver iterations per step (K,).
        smoothness: Sum of |tendon change| between steps (m); includes the move from
            ``initial`` when one was given.
        total_time: Wall time of the whole solve (s).
        mode: "stepwise" or "whole". method: The IK method.
    """

    tendons: NDArray[np.float64]
    tip_transforms: NDArray[np.float64]
    position_errors: NDArray[np.float64]
    orientation_errors: NDArray[np.float64]
    statuses: tuple[IKStatus, ...]
    solve_times: NDArray[np.float64]
    iterations: NDArray[np.int64]
    smoothness: float
    total_time: float
    mode: TrajectoryMode
    method: IKMethod


def _check_targets(targets: Sequence[Target]) -> list[Target]:
    targets = list(targets)
    if not targets:
        raise ValueError("targets: at least one target is required")
    if len(targets) > MAX_TRAJECTORY_STEPS:
        raise ValueError(
            f"targets: at most {MAX_TRAJECTORY_STEPS} per trajectory, got {len(targets)}"
        )
    for i, t in enumerate(targets):
        if not isinstance(t, Target):
            raise ValueError(f"targets[{i}]: expected a Target, got {type(t).__name__}")
    kinds = {t.kind for t in targets}
    if len(kinds) > 1:
        raise ValueError(f"targets: all targets must be of one kind, got {sorted(kinds)}")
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
        mode: "stepwise" solves each step warm-started from the previous one (the seed);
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
        raise ValueError(f"mode: must be 'stepwise' or 'whole', got {mode!r}")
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
    from core.ik_whole_trajectory import smooth_whole_trajectory

    return smooth_whole_trajectory(
        robot, targets, stepwise, q0=q0, anchored=anchored, options=options, t0=t0
    )
