"""Options and results shared by every IK solver."""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.kinematics.arcs import arc_parameters_unchecked
from core.robot import Robot

IKMethod = Literal["dls", "dls_fixed", "cost1", "cost2", "cost3"]
IKStatus = Literal["converged", "unreachable", "failed"]

IK_METHODS: tuple[IKMethod, ...] = ("dls", "dls_fixed", "cost1", "cost2", "cost3")

FirstGuess = Literal["initial", "table"]
FIRST_GUESSES: tuple[FirstGuess, ...] = ("initial", "table")


def check_method(method: object) -> None:
    """Raise ValueError unless ``method`` is one of :data:`IK_METHODS`."""
    if method not in IK_METHODS:
        raise InvalidInput("method", f"must be one of {', '.join(IK_METHODS)}; got {method!r}")


ORIENTATION_LENGTH_SCALE = 0.1
"""Metres per radian used to weigh orientation against position residuals."""


@dataclass(frozen=True)
class IKOptions:
    """Solver settings. Defaults follow the paper where it gives them.

    Attributes:
        tolerance: Stop when sqrt((e_p / 1 mm)² + (e_o / 1 deg)²) < tolerance — the paper's
            0.01, read in millimetres and degrees.
        max_iterations: Iteration cap (paper: 5000).
        dls_epsilon: Chiaverini singular-region size epsilon_lambda (A1.5).
        dls_lambda_max: Chiaverini lambda_max (A1.5).
        dls_fixed_lambda: Damping of the fixed-damping DLS variant ("dls_fixed"). The
            default 5 is deliberately untuned (large against the Jacobian's position
            singular values, ~1) to reproduce the paper's slow untuned case (Fig. 4D).
        trust_radius: Largest tendon change per iteration (m).
        restarts: Extra starts tried when the first start does not converge (0 = none).
        position_weight: w_p of Cost 1 (w_p + w_o = 1).
        orientation_weight: w_o of Cost 1, on (0.1 m/rad · e_o)².
        stall_iterations: Stop as unreachable after this many iterations without progress.
        first_guess: Where the first start begins: "initial" (the given ``initial`` tendons,
            else ``previous``, else a straight arm) or "table" (the tendons of the nearest tip
            in a fixed table of sampled configurations, :mod:`core.ik.first_guess`; Cost 3
            still measures change from ``previous``). Restarts are the same either way.
    """

    tolerance: float = 0.01
    max_iterations: int = 5000
    dls_epsilon: float = 0.05
    dls_lambda_max: float = 0.05
    dls_fixed_lambda: float = 5.0
    trust_radius: float = 0.02
    restarts: int = 6
    position_weight: float = 0.5
    orientation_weight: float = 0.5
    stall_iterations: int = 25
    first_guess: FirstGuess = "initial"

    def __post_init__(self) -> None:
        if self.first_guess not in FIRST_GUESSES:
            raise InvalidInput(
                "options.first_guess",
                f"must be one of {', '.join(FIRST_GUESSES)}; got {self.first_guess!r}",
            )
        positive = {
            "tolerance": self.tolerance,
            "dls_epsilon": self.dls_epsilon,
            "trust_radius": self.trust_radius,
        }
        for name, value in positive.items():
            if not np.isfinite(value) or value <= 0:
                raise InvalidInput(f"options.{name}", f"must be a finite number > 0, got {value}")
        for name, value in {
            "dls_lambda_max": self.dls_lambda_max,
            "dls_fixed_lambda": self.dls_fixed_lambda,
        }.items():
            if not np.isfinite(value) or value < 0:
                raise InvalidInput(f"options.{name}", f"must be a finite number >= 0, got {value}")
        if not 1 <= self.max_iterations <= 100_000:
            raise InvalidInput(
                "options.max_iterations", f"must be in [1, 100000], got {self.max_iterations}"
            )
        if not 0 <= self.restarts <= 64:
            raise InvalidInput("options.restarts", f"must be in [0, 64], got {self.restarts}")
        if not 1 <= self.stall_iterations <= 100_000:
            raise InvalidInput(
                "options.stall_iterations", f"must be in [1, 100000], got {self.stall_iterations}"
            )
        w = (self.position_weight, self.orientation_weight)
        if min(w) < 0 or abs(sum(w) - 1.0) > 1e-9:
            raise ValueError(
                "options.position_weight + options.orientation_weight must be 1, both >= 0"
            )


@dataclass(frozen=True, eq=False)
class IKSolution:
    """What every IK solve returns. Unreachable targets return the best effort.

    Attributes:
        tendons: Tendon extensions (N, 3) (m).
        arcs: Arc parameters (N, 3): S (m), theta (rad), phi (rad).
        T_base_tip: Achieved tip pose (4, 4) in the base frame.
        position_error: |p_desired - p| (m).
        orientation_error: Angle to the desired orientation (rad); for position + axis
            targets the angle between tip axis and desired axis; 0 for position targets.
        iterations: Solver iterations over all starts.
        solve_time: Wall time (s).
        status: "converged", "unreachable" (best effort) or "failed" (numerical trouble).
        method: The method that produced it.
        robot: The robot it was solved for.
    """

    tendons: NDArray[np.float64]
    T_base_tip: NDArray[np.float64]
    position_error: float
    orientation_error: float
    iterations: int
    solve_time: float
    status: IKStatus
    method: IKMethod
    robot: Robot = field(repr=False)

    @functools.cached_property
    def arcs(self) -> NDArray[np.float64]:
        """Arc parameters (N, 3) of :attr:`tendons` (computed on first use)."""
        return arc_parameters_unchecked(self.robot, self.tendons)


TrajectoryMode = Literal["stepwise", "whole"]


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
