"""What the arm can hold: whether the twin holds its pose, or gravity and the payload have
taken it beyond what the arm can hold.

Beyond it, the twin has either folded onto the floor (it touches the floor with a part of its
body that, in the constant-curvature arm of its measured tendons, stays clear of it) or sags
along gravity by more than a quarter of the arm's length. On the floor, the floor may hold it
in a second rest pose that lowering the payload does not lift it out of (``docs/physics.md``,
"Payload and the floor").
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.devices.physics.twin import Contact
from core.kinematics import arc_parameters, backbone_points, forward_kinematics
from core.physics import ObstacleShape
from core.robot import Robot

FOLD_CLEARANCE = 0.02
"""How far the touching part of the constant-curvature arm must stay clear of the floor (m)
for the twin to count as folded onto it."""
SAG_FRACTION = 0.25
"""Sag along gravity, as a fraction of the arm's length, beyond which the arm does not hold
its pose (the start pose sags 0.5 mm, bent poses a few centimetres)."""


@dataclass(frozen=True)
class Holding:
    """How the twin holds its pose against the constant-curvature arm of its tendons.

    Attributes:
        sag: The twin's tip below the model's, along gravity (m); negative above it.
        sag_limit: The sag beyond which the arm does not hold its pose (m).
        fold_clearance: When the twin has folded onto the floor, how far the model's arm keeps
            the touching parts clear of it (m); None when it has not.
    """

    sag: float
    sag_limit: float
    fold_clearance: float | None

    @property
    def holds(self) -> bool:
        """Whether the pose is within what the arm can hold."""
        return self.fold_clearance is None and self.sag <= self.sag_limit


def floor_of(obstacles: Iterable[ObstacleShape]) -> ObstacleShape | None:
    """The floor plane among the twin's obstacles, or None."""
    return next((shape for shape in obstacles if shape.kind == "plane"), None)


def part_clearances(
    robot: Robot, tendons: NDArray[np.float64], floor: ObstacleShape
) -> NDArray[np.float64]:
    """Gap (m) between the floor and every part of the constant-curvature arm of ``tendons``
    (N, 3): per module (N, K + 1), its K links then its end plate, as the twin numbers them.

    A link spans its joint (at (k + 1/2) / K of the module's arc, where the twin's tangent
    polygon has its corners) to the next one or the plate; its gap is its backbone's lowest
    height above the floor less the module radius (the most the body reaches below it).
    """
    K = robot.physics.links_per_module
    points = backbone_points(robot, tendons, points_per_module=2 * K)
    normal = np.asarray(floor.rotation, dtype=float)[:, 2]
    heights = (points - np.asarray(floor.center, dtype=float)) @ normal
    gaps = np.empty((robot.n_modules, K + 1))
    for i in range(robot.n_modules):
        along = heights[i * 2 * K : (i + 1) * 2 * K + 1]  # base plate .. end plate
        for k in range(K):
            gaps[i, k] = along[2 * k + 1 : min(2 * k + 3, 2 * K) + 1].min()
        gaps[i, K] = along[2 * K]
    return gaps - robot.radii[:, None]


def clearance_when_folded(
    robot: Robot,
    contacts: Iterable[Contact],
    tendons: NDArray[np.float64],
    floor: ObstacleShape | None,
) -> float | None:
    """How far the constant-curvature arm of ``tendons`` (N, 3) keeps clear of the floor (m)
    the parts with which the twin touches it, when the twin has folded onto the floor (one of
    them more than :data:`FOLD_CLEARANCE`); None when it has not."""
    touching = [c for c in contacts if floor is not None and c.obstacle == floor.name]
    if floor is None or not touching:
        return None
    gaps = part_clearances(robot, tendons, floor)
    clear = max(float(gaps[c.module, c.link]) for c in touching)
    return clear if clear > FOLD_CLEARANCE else None


def holding(
    robot: Robot,
    *,
    T_base_tip: NDArray[np.float64],
    contacts: Iterable[Contact],
    tendons: NDArray[np.float64],
    gravity: NDArray[np.float64],
    floor: ObstacleShape | None,
) -> Holding:
    """How the twin (its tip ``T_base_tip`` (4, 4) and ``contacts``) holds the pose of
    ``tendons`` (N, 3) (m, in bounds) under ``gravity`` (3,) (base frame)."""
    g = np.asarray(gravity, dtype=float)
    down = g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.zeros(3)
    model_tip = forward_kinematics(robot, tendons)[:3, 3]
    length = float(arc_parameters(robot, tendons)[:, 0].sum())
    return Holding(
        sag=float((np.asarray(T_base_tip)[:3, 3] - model_tip) @ down),
        sag_limit=SAG_FRACTION * length,
        fold_clearance=clearance_when_folded(robot, contacts, tendons, floor),
    )
