"""Retraction: the arm drawn back from a shape to the straight, compressed arm, tip first.

A growth along the arm's own shape (its module arcs as the path, heuristic method, paper A2)
played backwards. A growth extends the base module first; reversed, the tip module shortens and
straightens first while the modules behind it keep their arcs, then the next one, down to the
base. Near a wall the arm is threaded through, this keeps the base modules where they lie while
the tip withdraws, where a straight line in tendon space swings every module at once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.grow.arc_path import ArcPath
from core.grow.growth import grow_to_shape
from core.kinematics import arc_parameters
from core.robot import Robot

RETRACTION_STEPS = 30
"""States of a retraction, the shape and the compressed arm included."""


def retraction(
    robot: Robot, tendons: ArrayLike, *, steps: int = RETRACTION_STEPS
) -> NDArray[np.float64]:
    """Tendons (K, N, 3) (m) from ``tendons`` (N, 3) back to the straight, compressed arm
    (every tendon at 0), one module after the other from the tip.

    Raises:
        InvalidInput: tendons of the wrong shape or outside the bounds, or ``steps`` < 2.
    """
    start = robot.check_tendons(tendons)
    if isinstance(steps, bool) or int(steps) < 2:
        raise InvalidInput("steps", f"a retraction needs at least 2 states, got {steps}")
    arcs = arc_parameters(robot, start)
    path = ArcPath.from_rows(np.column_stack([arcs[:, 0], arcs[:, 1] / arcs[:, 0], arcs[:, 2]]))
    growth = grow_to_shape(robot, path, method="heuristic", steps=int(steps))
    way = growth.tendons[::-1].copy()
    way[0] = start  # the growth's last state is the shape up to rounding
    return way
