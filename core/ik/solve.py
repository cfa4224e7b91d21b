"""Single-target inverse kinematics: the entry point for every method."""

from __future__ import annotations

from numpy.typing import ArrayLike

from core.errors import InvalidInput
from core.ik._solvers import solve_checked
from core.ik.types import IKMethod, IKOptions, IKSolution, check_method
from core.robot import Robot
from core.targets import Target

_DEFAULT_OPTIONS = IKOptions()


def solve_ik(
    robot: Robot,
    target: Target,
    *,
    method: IKMethod = "cost3",
    initial: ArrayLike | None = None,
    previous: ArrayLike | None = None,
    options: IKOptions | None = None,
) -> IKSolution:
    """Tendon extensions that put the tip on ``target``.

    Args:
        robot: The robot.
        target: Desired tip pose, position + axis, or position (base frame, m).
        method: "dls" (Chiaverini variable damping), "dls_fixed" (fixed damping),
            "cost1" (weighted pose error), "cost2" (curvature, pose equality) or
            "cost3" (change from ``previous``, pose equality; the paper's choice).
        initial: Start tendons (N, 3) or (3N,) (m); default ``previous`` or a straight arm.
        previous: The previous solution for Cost 3 (and Cost 2's tie-break); default
            ``initial``.
        options: Solver settings.

    Returns:
        The solution. Unreachable targets return the best effort with status "unreachable".

    Raises:
        ValueError: unknown method, or tendons of the wrong shape, non-finite or out of bounds.
    """
    check_method(method)
    if not isinstance(target, Target):
        raise InvalidInput("target", f"expected a Target, got {type(target).__name__}")
    if options is None:
        options = _DEFAULT_OPTIONS
    elif not isinstance(options, IKOptions):
        raise InvalidInput("options", f"expected IKOptions, got {type(options).__name__}")
    if initial is None and previous is None:
        q0 = robot.straight_tendons().reshape(-1)
        q_prev = q0
    else:
        q0 = robot.check_tendons(initial if initial is not None else previous, name="initial")
        q0 = q0.reshape(-1)
        q_prev = (
            robot.check_tendons(previous, name="previous").reshape(-1)
            if previous is not None
            else q0
        )
    return solve_checked(robot, target, method=method, initial=q0, previous=q_prev, options=options)
