"""The region the tip can reach past a wall, once the arm has grown through its opening.

Definition. Take the growth at the first step whose tip is past the wall's far face. The
modules lying wholly on the base side of the wall's near face at that step keep that step's
configuration; the others (the module in the opening and those beyond) take any tendon
extensions within their bounds. The region is the set of tips of those configurations that are
past the far face while the whole body (a tube of the module radius along the backbone) clears
every obstacle: the body must still thread the opening. Sampled uniformly in the free modules'
tendon bounds (base frame of the arm, m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core._symbolic import backbone_function
from core.errors import InvalidInput
from core.kinematics.tip_batch import tip_batch
from core.robot import Robot
from core.workspace.obstacle_clearance import ObstacleShapes
from core.workspace.sampling import sample_tendons

BODY_POINTS_PER_MODULE = 20
"""Backbone points per module of the body check."""

_CHUNK = 5_000


@dataclass(frozen=True)
class WallPlane:
    """A wall seen from the arm (arm base frame).

    Attributes:
        point: A point of the wall's mid plane (3,) (m).
        normal: Unit normal (3,) pointing from the arm's side to the far side.
        thickness: Wall thickness (m); the faces are half of it either side of the mid plane.
    """

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    thickness: float

    @classmethod
    def of(cls, *, point: ArrayLike, normal: ArrayLike, thickness: float) -> WallPlane:
        """A checked wall plane; ``normal`` of any non-zero length."""
        p = np.asarray(point, dtype=float)
        n = np.asarray(normal, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InvalidInput("point", f"expected 3 finite numbers, got {point!r}")
        if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) < 1e-12:
            raise InvalidInput("normal", f"expected a non-zero 3-vector, got {normal!r}")
        t = float(thickness)
        if not (math.isfinite(t) and t >= 0.0):
            raise InvalidInput("thickness", f"must be >= 0 m, got {thickness!r}")
        n = n / np.linalg.norm(n)
        return cls(point=(p[0], p[1], p[2]), normal=(n[0], n[1], n[2]), thickness=t)

    def depth(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance (...,) of points (..., 3) past the far face (m); < 0 before it."""
        d = (np.asarray(points, dtype=float) - np.asarray(self.point)) @ np.asarray(self.normal)
        return d - 0.5 * self.thickness


@dataclass(frozen=True, eq=False)
class WallReach:
    """Tips reachable past one wall (arm base frame).

    Attributes:
        positions: (K, 3) tip positions (m), each past the far face.
        tendons: (K, N, 3) in-bound tendon extensions reaching them (m); the first
            ``fixed_modules`` modules equal the fixed configuration.
        depth: (K,) distance of each tip past the far face (m).
        fixed_modules: Modules kept at the growth's configuration.
        samples: Configurations drawn.
    """

    positions: NDArray[np.float64]
    tendons: NDArray[np.float64]
    depth: NDArray[np.float64]
    fixed_modules: int
    samples: int


def step_past_wall(
    backbones: ArrayLike, *, n_modules: int, wall: WallPlane
) -> tuple[int, int] | None:
    """The growth step where the tip has just passed ``wall``, and the modules fixed there.

    Args:
        backbones: (K, N*M + 1, 3) backbone points per growth step (m, arm base frame).
        n_modules: N.
        wall: The wall.

    Returns:
        (step, fixed modules): the first step whose tip is past the far face and the number of
        leading modules with every backbone point before the near face then; None when the tip
        never passes the wall.
    """
    b = np.asarray(backbones, dtype=float)
    if b.ndim != 3 or b.shape[2] != 3 or (b.shape[1] - 1) % max(n_modules, 1) or n_modules < 1:
        raise InvalidInput("backbones", f"expected shape (K, {n_modules}*M + 1, 3), got {b.shape}")
    depth = wall.depth(b)
    past = np.flatnonzero(depth[:, -1] > 0.0)
    if past.size == 0:
        return None
    step = int(past[0])
    m = (b.shape[1] - 1) // n_modules
    before = depth[step] < -wall.thickness  # before the near face
    fixed = 0
    while fixed < n_modules and np.all(before[fixed * m + 1 : (fixed + 1) * m + 1]):
        fixed += 1
    return step, fixed


def reach_past_wall(
    robot: Robot,
    *,
    tendons: ArrayLike,
    fixed_modules: int,
    wall: WallPlane,
    obstacles: ObstacleShapes,
    samples: int,
    seed: int | tuple[int, ...] = 0,
    body_radius: float | None = None,
) -> WallReach:
    """Sample the tips reachable past ``wall`` with the first modules fixed.

    Args:
        robot: The robot.
        tendons: (N, 3) the growth's configuration at the step the tip passed the wall (m);
            its first ``fixed_modules`` modules are kept.
        fixed_modules: Modules kept, in [0, N - 1].
        wall: The wall (arm base frame).
        obstacles: Every obstacle of the scene (arm base frame), the wall's boxes included.
        samples: Configurations drawn, uniform within the free modules' tendon bounds.
        seed: RNG seed.
        body_radius: Tube radius of the body (m); default the largest module radius.

    Returns:
        The tips past the far face whose whole body clears the obstacles by ``body_radius``
        plus half the backbone point spacing (so the tube between the checked points clears
        them too).
    """
    fixed = robot.check_tendons(tendons)
    n = robot.n_modules
    if isinstance(fixed_modules, bool) or not 0 <= int(fixed_modules) < n:
        raise InvalidInput("fixed_modules", f"must be in [0, {n - 1}], got {fixed_modules!r}")
    k = int(fixed_modules)
    radius = float(robot.radii.max()) if body_radius is None else float(body_radius)
    if not (math.isfinite(radius) and radius >= 0.0):
        raise InvalidInput("body_radius", f"must be >= 0 m, got {body_radius!r}")
    q = sample_tendons(robot, count=samples, seed=seed)
    q[:, :k] = fixed[:k]
    tips = tip_batch(robot, q).positions
    rows = np.flatnonzero(wall.depth(tips) > 0.0)
    m = BODY_POINTS_PER_MODULE
    spacing = max(module.max_length for module in robot.modules) / m
    needed = radius + 0.5 * spacing
    body = backbone_function(robot, m)
    # The fixed modules' body is the same for every sample: checked once, then only the rest.
    proximal = np.asarray(body(fixed.reshape(-1))).T[: k * m + 1]
    if obstacles.clearance(proximal).min() <= needed:
        rows = rows[:0]
    clear = np.zeros(rows.size, dtype=bool)
    for start in range(0, rows.size, _CHUNK):
        chunk = rows[start : start + _CHUNK]
        flat = q[chunk].reshape(len(chunk), -1)
        points = np.asarray(body.map(len(chunk))(flat.T)).T.reshape(len(chunk), -1, 3)
        distal = points[:, k * m + 1 :].reshape(-1, 3)
        gap = obstacles.clearance(distal).reshape(len(chunk), -1)
        clear[start : start + len(chunk)] = gap.min(axis=1) > needed
    kept = rows[clear]
    return WallReach(
        positions=tips[kept],
        tendons=q[kept],
        depth=wall.depth(tips[kept]),
        fixed_modules=k,
        samples=int(samples),
    )
