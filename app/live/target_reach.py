"""Whether the arm can put its tip on a target, and if not, how near it gets.

A REST target (``POST /api/v1/studio/target``) is checked before it moves the teleop target,
so a caller learns at once that the arm cannot get there, instead of watching it stop short.
The gizmo is not checked: a drag shows the arm's best effort as it goes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.ik import IKOptions, IKSolution, solve_ik
from core.kinematics import forward_kinematics
from core.robot import Robot
from core.targets import Target

REACH_OPTIONS = IKOptions()
"""Settings of the reach check: the defaults, restarts included, so that a target is called
out of reach only when no start comes near it."""
POSITION_TOLERANCE = 1e-3
"""A target is out of reach when the tip gets no nearer to it than this (m)..."""
ANGLE_TOLERANCE = np.radians(1.0)
"""... or its axis or rotation no nearer than this (rad). Closer than both, the arm's best
effort is as good as the target (a target on the edge of the workspace, which IK meets to
within micrometres or not, is not refused)."""
DECIMALS = 4
"""Decimals of the metres in the messages (0.1 mm)."""
NEAREST_CHECKS = 3
"""Most re-checks of the nearest point named: rounded, it must itself be within reach."""


class TargetOutOfReach(InvalidInput):
    """The arm cannot put its tip on a target.

    Attributes:
        field: The part of the target out of reach: "position", or "axis" / "rotation" when
            the position is reachable but not with that orientation.
        message: What is out of reach and the nearest the arm gets.
        nearest_position: The reachable tip position nearest to the target (3,) (base frame,
            m); None once the error crossed a process boundary.
        nearest_axis: The tip axis there (3,) (base frame, unit), or None likewise.
    """

    def __init__(
        self,
        field: str,
        message: str,
        *,
        nearest_position: NDArray[np.float64] | None = None,
        nearest_axis: NDArray[np.float64] | None = None,
    ) -> None:
        super().__init__(field, message)
        self.nearest_position = nearest_position
        self.nearest_axis = nearest_axis


def check_reach(robot: Robot, target: Target, *, initial: NDArray[np.float64]) -> None:
    """Raise unless the arm can put its tip on ``target`` (as IK meets its kind), within
    :data:`POSITION_TOLERANCE` and :data:`ANGLE_TOLERANCE`.

    Args:
        robot: The robot.
        target: The target (base frame, m).
        initial: Tendons (N, 3) (m) the first start begins from (e.g. the arm's plan now).

    Raises:
        TargetOutOfReach: no IK start comes near the target; the field says which part of
            it, the message the nearest the arm gets (for the position, a point that passes
            this check from ``initial``).
    """
    solution = _solve(robot, target, initial)
    if _near(solution):
        return
    if target.kind != "position":
        position = _solve(robot, Target(position=target.position), initial)
        if _near(position):
            raise _orientation_out_of_reach(robot, target, solution)
        solution = position
    nearest = _nearest_reachable(robot, solution, initial)
    distance = float(np.linalg.norm(_tip(robot, solution)[:3, 3] - target.position))
    message = (
        f"the target is out of reach: the tip gets no nearer than {distance * 1e3:.1f} mm to "
        f"{_vector(target.position)} m; the nearest reachable point is {_vector(nearest)} m"
    )
    axis = _tip(robot, solution)[:3, 2]
    raise TargetOutOfReach("position", message, nearest_position=nearest, nearest_axis=axis)


def _solve(robot: Robot, target: Target, initial: NDArray[np.float64]) -> IKSolution:
    return solve_ik(robot, target, method="dls", initial=initial, options=REACH_OPTIONS)


def _near(solution: IKSolution) -> bool:
    return (
        solution.position_error <= POSITION_TOLERANCE
        and solution.orientation_error <= ANGLE_TOLERANCE
    )


def _tip(robot: Robot, solution: IKSolution) -> NDArray[np.float64]:
    return forward_kinematics(robot, solution.tendons)


def _nearest_reachable(
    robot: Robot, solution: IKSolution, initial: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The best effort's tip, rounded as the message shows it, moved to where a check from
    ``initial`` gets (a rounded point on the edge of the workspace may lie just beyond it)."""
    point = np.round(_tip(robot, solution)[:3, 3], DECIMALS)
    for _ in range(NEAREST_CHECKS):
        check = _solve(robot, Target(position=point), initial)
        if check.position_error <= POSITION_TOLERANCE:
            break
        point = np.round(_tip(robot, check)[:3, 3], DECIMALS)
    return point


def _orientation_out_of_reach(
    robot: Robot, target: Target, solution: IKSolution
) -> TargetOutOfReach:
    tip = _tip(robot, solution)
    position, axis = tip[:3, 3], tip[:3, 2]
    angle = np.degrees(solution.orientation_error)
    where = f"{_vector(target.position)} m"
    nearest = f"the tip at {_vector(position)} m with its axis along {_vector(axis)}"
    if target.kind == "pose":
        field = "rotation"
        message = (
            f"the target is out of reach with this rotation at {where}: the tip turns no "
            f"nearer than {angle:.1f} deg to it there (the arm cannot twist about its own "
            f"axis); the nearest it gets is {nearest}"
        )
    else:
        field = "axis"
        message = (
            f"the target is out of reach with this axis at {where}: the tip axis turns no "
            f"nearer than {angle:.1f} deg to it there; the nearest it gets is {nearest}"
        )
    return TargetOutOfReach(field, message, nearest_position=position, nearest_axis=axis)


def _vector(v: NDArray[np.float64]) -> str:
    text = (f"{x:.{DECIMALS}f}" for x in v)
    return "[" + ", ".join("0." + "0" * DECIMALS if float(t) == 0 else t for t in text) + "]"
