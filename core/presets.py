"""Built-in task presets: the paper's pick-and-place motion (Fig. 5)."""

from __future__ import annotations

import numpy as np

from core.errors import InvalidInput
from core.robot import Robot
from core.targets import Target


def pick_and_place_targets(robot: Robot, *, steps: int = 100) -> list[Target]:
    """The paper's pick-and-place task as position + axis targets (base frame, m).

    The tip descends towards an object, transports it to another place with the end plate
    parallel to the ground (tip axis along the base z axis), and descends again. Targets are
    in the base frame, whose z axis runs along the unbent arm: up for an upright arm, down
    for a hanging one, so "descending" moves along -z or +z respectively. Dimensions scale
    with the robot's reach.

    Args:
        robot: The robot (its reach and mounting set the geometry).
        steps: Number of targets (>= 6).
    """
    if steps < 6:
        raise InvalidInput("steps", f"must be >= 6, got {steps}")
    reach = sum(m.min_length + 0.55 * m.max_extension for m in robot.modules)
    down = -1.0 if robot.mounting == "upright" else 1.0  # world "down" along base z
    axis = np.array([0.0, 0.0, 1.0])
    mid = 0.75 * reach
    hover = mid - down * 0.05 * reach
    low = mid + down * 0.05 * reach
    lateral = 0.22 * reach
    a = np.array([lateral, -0.6 * lateral, 0.0])
    b = np.array([-0.5 * lateral, lateral, 0.0])
    n_desc = steps // 4
    n_move = steps - 2 * n_desc
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n_desc))
    m = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n_move + 2)[1:-1])
    points = []
    for si in s:  # descend onto the object
        points.append(a + np.array([0.0, 0.0, hover + (low - hover) * si]))
    for mi in m:  # lift, transport, lower on an arc
        lift = np.sin(np.pi * mi) * (hover - low)
        points.append(a + (b - a) * mi + np.array([0.0, 0.0, low + lift]))
    for si in s:  # descend at the drop-off place
        points.append(b + np.array([0.0, 0.0, low + 0.25 * (low - hover) * si]))
    return [Target(position=p, axis=axis) for p in points]
