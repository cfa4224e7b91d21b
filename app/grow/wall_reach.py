"""The region the tip can reach past each wall of a scene, given a planned growth (no viser).

For every wall of the scene (``"type": "wall"`` in its file) the growth's step at which the tip
has just passed the wall fixes the modules wholly on the arm's side of it; the other modules
range over their tendon bounds, and the tips past the wall whose body clears every obstacle of
the scene form the region (:func:`core.workspace.reach_past_wall`). Positions are returned in
the plan's frame (the stage base frame, m) so they draw next to the plan's traces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.grow.plan import GrowPlan
from app.scenes.scene import Box, Cylinder, Scene, Sphere
from core.robot import Robot
from core.workspace import ObstacleShapes, WallPlane, reach_past_wall, step_past_wall

REGION_SAMPLES = 20_000
"""Configurations of the free modules sampled per wall."""

_AXES = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True, eq=False)
class WallRegion:
    """The region past one wall.

    Attributes:
        wall: The wall's name in the scene file.
        positions: (K, 3) reachable tips past it (m, stage base frame).
        tendons: (K, N, 3) configurations reaching them (m).
        depth: (K,) distance of each tip past the wall's far face (m).
        step: The growth step whose configuration fixes the proximal modules, or None.
        fixed_modules: Modules kept at that step (0 when ``step`` is None).
        stage: Stage insertion at that step (m).
        reason: Why there is no region (e.g. the tip never passes the wall), else "".
    """

    wall: str
    positions: NDArray[np.float64]
    tendons: NDArray[np.float64]
    depth: NDArray[np.float64]
    step: int | None
    fixed_modules: int
    stage: float
    reason: str


def scene_walls(scene: Scene) -> list[tuple[str, WallPlane]]:
    """The scene's walls as planes in its base frame, normals pointing away from the arm."""
    T = scene.T_world_base
    R, t = T[:3, :3], T[:3, 3]
    walls = []
    for i, raw in enumerate(scene.data.get("obstacles", [])):
        if raw.get("type") != "wall":
            continue
        normal = np.zeros(3)
        normal[_AXES[raw["axis"]]] = 1.0
        centre = np.asarray(raw["center"], dtype=float)
        if normal @ (centre - scene.base_position) < 0.0:
            normal = -normal
        walls.append(
            (
                str(raw.get("name", f"wallobstacles[{i}]")),
                WallPlane.of(
                    point=R.T @ (centre - t), normal=R.T @ normal, thickness=raw["thickness"]
                ),
            )
        )
    return walls


def scene_obstacle_shapes(scene: Scene, *, offset: float = 0.0) -> ObstacleShapes:
    """The scene's obstacles in its base frame moved by ``-offset`` along base z (m): the arm's
    base frame on a stage inserted by ``offset``."""
    T = scene.T_world_base
    R, t = T[:3, :3], T[:3, 3] + T[:3, 2] * offset
    boxes = [s for s in scene.obstacles if isinstance(s, Box)]
    spheres = [s for s in scene.obstacles if isinstance(s, Sphere)]
    cylinders = [s for s in scene.obstacles if isinstance(s, Cylinder)]
    return ObstacleShapes.of(
        box_centres=[R.T @ (b.center - t) for b in boxes],
        box_half_sizes=[0.5 * b.size for b in boxes],
        box_rotations=[R.T for _ in boxes] if boxes else None,
        sphere_centres=[R.T @ (s.center - t) for s in spheres],
        sphere_radii=[s.radius for s in spheres],
        cylinder_centres=[R.T @ (c.center - t) for c in cylinders],
        cylinder_axes=[R.T @ np.eye(3)[_AXES[c.axis]] for c in cylinders],
        cylinder_radii=[c.radius for c in cylinders],
        cylinder_half_heights=[0.5 * c.height for c in cylinders],
    )


def _shifted(wall: WallPlane, offset: float) -> WallPlane:
    return WallPlane.of(
        point=np.asarray(wall.point) - np.array([0.0, 0.0, offset]),
        normal=wall.normal,
        thickness=wall.thickness,
    )


def wall_regions(
    robot: Robot, scene: Scene, plan: GrowPlan, *, samples: int = REGION_SAMPLES, seed: int = 0
) -> list[WallRegion]:
    """The region past each wall of ``scene`` for the growth ``plan`` (planned in it)."""
    regions = []
    n = robot.n_modules
    empty = np.zeros((0, 3))
    for name, wall in scene_walls(scene):
        found = step_past_wall(plan.backbones, n_modules=n, wall=wall)
        if found is None:
            regions.append(
                WallRegion(
                    name,
                    empty,
                    np.zeros((0, n, 3)),
                    np.zeros(0),
                    None,
                    0,
                    0.0,
                    "the planned tip does not pass this wall",
                )
            )
            continue
        step, fixed = found  # fixed < n: the tip module is past the wall
        stage = float(plan.stages[step])
        reach = reach_past_wall(
            robot,
            tendons=plan.tendons[step],
            fixed_modules=fixed,
            wall=_shifted(wall, stage),
            obstacles=scene_obstacle_shapes(scene, offset=stage),
            samples=samples,
            seed=seed,
        )
        lift = np.array([0.0, 0.0, stage])
        regions.append(
            WallRegion(
                wall=name,
                positions=reach.positions + lift,
                tendons=reach.tendons,
                depth=reach.depth,
                step=step,
                fixed_modules=fixed,
                stage=stage,
                reason="" if len(reach.positions) else "no free configuration clears the walls",
            )
        )
    return regions
