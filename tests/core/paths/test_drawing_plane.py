"""The drawing plane, its reachable region, and fitting strokes into it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from core import Robot, Target, forward_kinematics, solve_ik
from core.paths import (
    DrawingPlane,
    ReachableRegion,
    default_drawing_plane,
    place_strokes,
    reachable_region,
)


@pytest.fixture(scope="module")
def region(robot: Robot) -> ReachableRegion:
    return reachable_region(robot, default_drawing_plane(robot))


def test_plane_axes_are_orthonormal_and_round_trip() -> None:
    plane = DrawingPlane(
        origin=np.array([0.2, 0, 0.1]), normal=np.array([2.0, 0, 0]), up=np.array([0.3, 0, 1])
    )
    R = np.column_stack([plane.right, plane.up, plane.normal])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    uv = np.array([[0.01, 0.02], [-0.05, 0.3]])
    np.testing.assert_allclose(plane.to_plane(plane.from_plane(uv)), uv, atol=1e-12)
    np.testing.assert_allclose(plane.distance(plane.from_plane(uv)), 0.0, atol=1e-12)


def test_bad_planes_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"plane\.normal"):
        DrawingPlane(origin=np.zeros(3), normal=np.zeros(3), up=np.array([0, 0, 1.0]))
    with pytest.raises(ValueError, match="parallel"):
        DrawingPlane(origin=np.zeros(3), normal=np.array([0, 0, 1.0]), up=np.array([0, 0, 2.0]))


def test_default_plane_is_vertical_in_front_of_the_arm(robot: Robot) -> None:
    plane = default_drawing_plane(robot)
    assert plane.origin[0] > 0.1 and plane.origin[2] > 0.1
    np.testing.assert_allclose(plane.normal, [1, 0, 0])
    np.testing.assert_allclose(plane.up, [0, 0, 1])
    # A camera beyond the plane looking back at the arm sees +y as "right".
    np.testing.assert_allclose(plane.right, [0, 1, 0])
    hanging = default_drawing_plane(Robot(mounting="hanging"))
    # A hanging arm still grows along base +z; the world's up is base -z.
    assert hanging.origin[2] > 0.1 and hanging.up[2] < 0
    np.testing.assert_allclose(hanging.right, [0, -1, 0])


def test_region_corners_are_reachable_with_the_led_facing_the_plane(
    robot: Robot, region: ReachableRegion
) -> None:
    u0, u1, v0, v1 = region.rectangle
    assert (u1 - u0) > 0.2 and (v1 - v0) > 0.1  # room for "WPI" several cm high
    plane = region.plane
    for u, v in [(u0, v0), (u1, v1), (u0, v1), (u1, v0), (0.5 * (u0 + u1), 0.5 * (v0 + v1))]:
        p = plane.from_plane(np.array([[u, v]]))[0]
        sol = solve_ik(robot, Target(position=p, axis=plane.normal))
        T = forward_kinematics(robot, sol.tendons)
        assert sol.status == "converged"
        assert np.linalg.norm(T[:3, 3] - p) < 1e-4
        assert np.dot(T[:3, 2], plane.normal) > np.cos(np.radians(0.1))


def test_contains_tells_inside_from_outside(region: ReachableRegion) -> None:
    plane = region.plane
    u0, u1, v0, v1 = region.rectangle
    inside = plane.from_plane(np.array([[0.5 * (u0 + u1), 0.5 * (v0 + v1)]]))
    far = plane.from_plane(np.array([[0.0, 2.0]]))
    assert region.contains(inside)[0]
    assert not region.contains(far)[0]


def test_place_strokes_fits_the_largest_rectangle_keeping_proportions(
    region: ReachableRegion,
) -> None:
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    wide = np.array([[0, 0], [4, 0], [4, 1], [0, 1]], dtype=float)
    for shape in (square, wide):
        (placed,) = place_strokes(region, [shape])
        uv = region.plane.to_plane(placed)
        size = np.ptp(uv, axis=0)
        assert size[0] / size[1] == pytest.approx(np.ptp(shape[:, 0]) / np.ptp(shape[:, 1]))
        assert region.contains(placed).all()
        np.testing.assert_allclose(region.plane.distance(placed), 0.0, atol=1e-12)
        u0, u1, v0, v1 = region.best_rectangle(aspect=float(size[0] / size[1]))
        # Fills the rectangle less the 5 % margin in its tight direction.
        assert max(size[0] / (u1 - u0), size[1] / (v1 - v0)) == pytest.approx(0.9)


def test_place_strokes_with_a_fixed_scale_flags_what_does_not_fit(region: ReachableRegion) -> None:
    line = np.array([[0.0, 0.0], [1.0, 0.0]])
    (small,) = place_strokes(region, [line], scale=0.05)
    assert np.linalg.norm(small[1] - small[0]) == pytest.approx(0.05)
    assert region.contains(small).all()
    (huge,) = place_strokes(region, [line], scale=3.0)
    assert not region.contains(huge).all()


def test_bad_region_requests_are_rejected(robot: Robot) -> None:
    with pytest.raises(ValueError, match="spacing"):
        reachable_region(robot, default_drawing_plane(robot), spacing=0.0001)


def test_edge_margin_is_the_distance_to_the_nearest_unreachable_point(
    region: ReachableRegion,
) -> None:
    reachable = np.zeros((7, 9), dtype=bool)
    reachable[1:6, 1:8] = True  # a 5 x 7 block inside an unreachable rim
    reachable[6, 4] = True  # one reachable point on the grid's edge
    block = dataclasses.replace(
        region,
        u=np.arange(9) * 0.02,
        v=np.arange(7) * 0.02,
        reachable=reachable,
        spacing=0.02,
    )
    margin = block.edge_margin()
    assert margin.shape == (7, 9)
    assert (margin[~reachable] == 0).all()
    assert margin[3, 4] == pytest.approx(3 * 0.02)  # the block's centre: 3 points from the rim
    assert margin[1, 1] == pytest.approx(0.02)  # a corner of the block touches the rim
    assert margin[6, 4] == pytest.approx(0.02)  # beyond the sampled grid counts as unreachable
    full = region.edge_margin()
    assert (full[region.reachable] >= region.spacing - 1e-12).all()
    assert (full[~region.reachable] == 0).all()
