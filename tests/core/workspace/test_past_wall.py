"""The region past a wall: tips of in-bound configurations with the proximal modules fixed,
past the far face, the body clear of the wall (an upright arm below a wall with a hole)."""

from __future__ import annotations

import numpy as np
import pytest

from core import Robot, forward_kinematics
from core.errors import InvalidInput
from core.kinematics import backbone_points
from core.workspace import ObstacleShapes, WallPlane, reach_past_wall, step_past_wall

WALL_Z = 0.22
"""Mid plane of the wall (base z, m): above the two compressed proximal modules (0.16 m)."""
THICKNESS = 0.02
HOLE = 0.14
"""Edge of the square hole centred on the base axis (m)."""


def _wall_boxes(*, hole: float | None) -> ObstacleShapes:
    """A 0.6 m square wall at WALL_Z, as the four boxes around a centred square hole."""
    half, h = 0.3, (hole or 0.0) / 2
    if hole is None:
        return ObstacleShapes.of(
            box_centres=[[0, 0, WALL_Z]], box_half_sizes=[[half, half, THICKNESS / 2]]
        )
    side = (half - h) / 2
    return ObstacleShapes.of(
        box_centres=[
            [h + side, 0, WALL_Z],
            [-h - side, 0, WALL_Z],
            [0, h + side, WALL_Z],
            [0, -h - side, WALL_Z],
        ],
        box_half_sizes=[
            [side, half, THICKNESS / 2],
            [side, half, THICKNESS / 2],
            [h, side, THICKNESS / 2],
            [h, side, THICKNESS / 2],
        ],
    )


@pytest.fixture(scope="module")
def wall() -> WallPlane:
    return WallPlane.of(point=[0, 0, WALL_Z], normal=[0, 0, 2.0], thickness=THICKNESS)


@pytest.fixture(scope="module")
def fixed() -> np.ndarray:
    q = Robot().straight_tendons()
    q[0] = [0.010, 0.012, 0.011]  # the first module extended 1 cm, slightly bent
    return q


def test_every_point_is_fk_of_an_in_bound_configuration_with_the_proximal_part_fixed(
    robot: Robot, wall: WallPlane, fixed: np.ndarray
) -> None:
    reach = reach_past_wall(
        robot,
        tendons=fixed,
        fixed_modules=2,
        wall=wall,
        obstacles=_wall_boxes(hole=HOLE),
        samples=4000,
    )
    assert 100 < len(reach.positions) < 4000 and reach.fixed_modules == 2
    assert np.all(reach.tendons >= robot.tendon_lower) and np.all(
        reach.tendons <= robot.tendon_upper
    )
    np.testing.assert_array_equal(
        reach.tendons[:, :2], np.broadcast_to(fixed[:2], (len(reach.tendons), 2, 3))
    )
    for q, p in zip(reach.tendons[::40], reach.positions[::40], strict=True):
        np.testing.assert_allclose(forward_kinematics(robot, q)[:3, 3], p, atol=1e-12)
    # Past the far face: the tip's base z beyond the wall, and the depth says by how much.
    assert np.all(reach.positions[:, 2] > WALL_Z + THICKNESS / 2)
    np.testing.assert_allclose(reach.depth, reach.positions[:, 2] - WALL_Z - THICKNESS / 2)


def test_no_point_collides_with_the_wall(robot: Robot, wall: WallPlane, fixed: np.ndarray) -> None:
    shapes = _wall_boxes(hole=HOLE)
    reach = reach_past_wall(
        robot, tendons=fixed, fixed_modules=2, wall=wall, obstacles=shapes, samples=3000, seed=4
    )
    radius = float(robot.radii.max())
    for q in reach.tendons[::10]:
        body = backbone_points(robot, q, points_per_module=60)
        assert shapes.clearance(body).min() > radius
    # The hole is what lets it through: 2 cm of clearance around a 4 cm tube leaves tips near
    # the axis only, and a closed wall lets nothing past.
    assert np.hypot(reach.positions[:, 0], reach.positions[:, 1]).max() < 0.2
    closed = reach_past_wall(
        robot,
        tendons=fixed,
        fixed_modules=2,
        wall=wall,
        obstacles=_wall_boxes(hole=None),
        samples=3000,
    )
    assert len(closed.positions) == 0


def test_the_step_past_the_wall_is_the_first_with_the_tip_beyond_it(
    robot: Robot, wall: WallPlane
) -> None:
    # A straight growth, module 1 extending first, then 2, then 3 (follow the leader).
    steps = []
    for k in range(31):
        q = robot.straight_tendons()
        ext = min(k, 30) * 0.01
        q[0], q[1], q[2] = min(ext, 0.1), np.clip(ext - 0.1, 0, 0.1), np.clip(ext - 0.2, 0, 0.1)
        steps.append(backbone_points(robot, q, points_per_module=10))
    backbones = np.array(steps)
    found = step_past_wall(backbones, n_modules=3, wall=wall)
    assert found is not None
    # The tip is at 0.24 + 0.01 k: past the far face 0.23 at k = 0 already, P2 (0.16) is
    # before the near face 0.21.
    assert found == (0, 2)
    far = WallPlane.of(point=[0, 0, 0.405], normal=[0, 0, 1], thickness=THICKNESS)
    step, fixed_modules = step_past_wall(backbones, n_modules=3, wall=far) or (-1, -1)
    assert backbones[step, -1, 2] > 0.415 >= backbones[step - 1, -1, 2]
    assert (step, fixed_modules) == (18, 2)  # P2 at 0.34 is before the near face 0.395
    beyond = WallPlane.of(point=[0, 0, 0.60], normal=[0, 0, 1], thickness=THICKNESS)
    assert step_past_wall(backbones, n_modules=3, wall=beyond) is None


def test_bad_input_names_the_field(robot: Robot, wall: WallPlane, fixed: np.ndarray) -> None:
    with pytest.raises(InvalidInput) as info:
        reach_past_wall(
            robot,
            tendons=fixed,
            fixed_modules=3,
            wall=wall,
            obstacles=_wall_boxes(hole=HOLE),
            samples=10,
        )
    assert info.value.field == "fixed_modules"
    with pytest.raises(InvalidInput) as info:
        WallPlane.of(point=[0, 0, 0], normal=[0, 0, 0], thickness=0.01)
    assert info.value.field == "normal"
    with pytest.raises(InvalidInput) as info:
        ObstacleShapes.of(box_centres=[[0, 0, 0]], box_half_sizes=[[0.1, 0.1, np.nan]])
    assert info.value.field == "box_half_sizes"


def test_obstacle_clearance_is_the_signed_distance() -> None:
    shapes = ObstacleShapes.of(
        box_centres=[[0, 0, 0]],
        box_half_sizes=[[0.1, 0.2, 0.3]],
        sphere_centres=[[1, 0, 0]],
        sphere_radii=[0.1],
        cylinder_centres=[[0, 1, 0]],
        cylinder_axes=[[0, 0, 3]],
        cylinder_radii=[0.1],
        cylinder_half_heights=[0.2],
    )
    points = np.array(
        [[0.15, 0, 0], [0.05, 0, 0], [0.2, 0.3, 0], [0.5, 0, 0], [0, 1, 0.5], [0, 1.05, 0]]
    )
    np.testing.assert_allclose(
        shapes.clearance(points), [0.05, -0.05, np.hypot(0.1, 0.1), 0.4, 0.3, -0.05], atol=1e-12
    )
