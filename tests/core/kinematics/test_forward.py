"""Forward kinematics (A1.2, A1.4), backbone and Jacobian."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.kinematics import (
    arc_parameters,
    backbone_points,
    forward_kinematics,
    jacobian,
    module_frames,
    segment_transform,
)
from core.robot import ModuleSpec, Robot
from core.rotations import rotation_vector

ROBOT = Robot()


def seed_segment(s: float, theta: float, phi: float) -> np.ndarray:
    """Paper A1.2 with T11 = cos²(phi) cos(theta) + sin²(phi) (the printed T11 is a typo)."""
    cp, sp, ct, st = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta)
    r = s / theta  # 1 / kappa
    return np.array(
        [
            [cp**2 * ct + sp**2, cp * sp * (ct - 1), cp * st, cp * (1 - ct) * r],
            [cp * sp * (ct - 1), sp**2 * ct + cp**2, sp * st, sp * (1 - ct) * r],
            [-cp * st, -sp * st, ct, st * r],
            [0, 0, 0, 1],
        ]
    )


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0.08, 0.18),
    st.floats(1e-3, math.radians(95.5)),
    st.floats(-math.pi, math.pi),
)
def test_segment_transform_matches_seed_closed_form(s: float, theta: float, phi: float) -> None:
    np.testing.assert_allclose(
        segment_transform(s, theta, phi), seed_segment(s, theta, phi), atol=1e-12
    )


def test_segment_transform_exact_and_continuous_through_straight() -> None:
    T0 = segment_transform(0.1, 0.0, 0.3)
    assert np.all(np.isfinite(T0))
    np.testing.assert_allclose(T0[:3, :3], np.eye(3), atol=1e-15)
    np.testing.assert_allclose(T0[:3, 3], [0, 0, 0.1], atol=1e-15)
    # Both sides of the series switch (theta² = 1e-3) agree with the closed form.
    for theta in (1e-3, 0.0316, 0.0317, 0.1):
        np.testing.assert_allclose(
            segment_transform(0.1, theta, 0.3), seed_segment(0.1, theta, 0.3), atol=1e-12
        )
    # Far below where the closed form loses its digits, the first-order expansion holds.
    theta, phi = 1e-9, 0.3
    T = segment_transform(0.1, theta, phi)
    np.testing.assert_allclose(
        T[:3, 3], [0.05 * theta * math.cos(phi), 0.05 * theta * math.sin(phi), 0.1], atol=1e-18
    )
    np.testing.assert_allclose(T[0, 2], theta * math.cos(phi), rtol=1e-9)


def test_forward_kinematics_is_the_product_of_segment_transforms() -> None:
    tendons = np.array([[0.0, 0.1, 0.1], [0.05, 0.02, 0.03], [0.01, 0.01, 0.01]])
    T = np.eye(4)
    for S, theta, phi in arc_parameters(ROBOT, tendons):
        T = T @ segment_transform(S, theta, phi)
    np.testing.assert_allclose(forward_kinematics(ROBOT, tendons), T, atol=1e-12)
    frames = module_frames(ROBOT, tendons)
    assert frames.shape == (4, 4, 4)
    np.testing.assert_allclose(frames[0], np.eye(4))
    np.testing.assert_allclose(frames[-1], T, atol=1e-12)


def test_straight_arm_points_up_with_its_full_length() -> None:
    T = forward_kinematics(ROBOT, np.full((3, 3), 0.1))
    np.testing.assert_allclose(T[:3, 3], [0, 0, 0.54], atol=1e-12)
    np.testing.assert_allclose(T[:3, :3], np.eye(3), atol=1e-12)


def test_backbone_follows_the_arc_and_ends_at_module_tips() -> None:
    tendons = np.array([[0.0, 0.1, 0.1], [0.05, 0.0, 0.03], [0.02, 0.04, 0.0]])
    M = 10
    pts = backbone_points(ROBOT, tendons, points_per_module=M)
    assert pts.shape == (3 * M + 1, 3)
    frames = module_frames(ROBOT, tendons)
    for i in range(3):
        np.testing.assert_allclose(pts[(i + 1) * M], frames[i + 1][:3, 3], atol=1e-12)
    # Points on one module lie on a circle arc: equal chords between consecutive points.
    chords = np.linalg.norm(np.diff(pts[: M + 1], axis=0), axis=1)
    S, theta, _ = arc_parameters(ROBOT, tendons)[0]
    np.testing.assert_allclose(chords, 2 * (S / theta) * math.sin(theta / (2 * M)), rtol=1e-9)


def _finite_difference_jacobian(robot: Robot, q: np.ndarray, h: float = 1e-7) -> np.ndarray:
    T0 = forward_kinematics(robot, q)
    J = np.zeros((6, q.size))
    for k in range(q.size):
        dq = np.zeros(q.size)
        dq[k] = h
        Tp, Tm = forward_kinematics(robot, q + dq), forward_kinematics(robot, q - dq)
        J[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, k] = (
            rotation_vector(Tp[:3, :3] @ T0[:3, :3].T) - rotation_vector(Tm[:3, :3] @ T0[:3, :3].T)
        ) / (2 * h)
    return J


@pytest.mark.parametrize(
    "q",
    [
        np.array([0.03, 0.07, 0.05, 0.02, 0.04, 0.09, 0.06, 0.01, 0.03]),
        np.full(9, 0.05),  # straight: theta = 0 in every module
        np.array([0.05, 0.05, 0.05, 0.02, 0.04, 0.09, 0.05, 0.05, 0.05]),
    ],
)
def test_jacobian_matches_finite_differences(q: np.ndarray) -> None:
    np.testing.assert_allclose(jacobian(ROBOT, q), _finite_difference_jacobian(ROBOT, q), atol=2e-6)


def test_jacobian_is_continuous_through_straight() -> None:
    base = np.full(9, 0.05)
    J0 = jacobian(ROBOT, base)
    # Second derivatives are O(1/r²) ~ 1e3; the Jacobian changes at most that fast.
    for eps in (1e-4, 1e-6, 1e-8):
        q = base.copy()
        q[0] -= eps
        J = jacobian(ROBOT, q)
        assert np.all(np.isfinite(J))
        assert np.abs(J - J0).max() < 1e3 * eps


@pytest.mark.parametrize("n_modules", [1, 2, 5])
def test_any_number_of_modules(n_modules: int) -> None:
    robot = Robot(modules=(ModuleSpec(min_length=0.05, max_length=0.12, radius=0.03),) * n_modules)
    q = np.linspace(0.01, 0.06, 3 * n_modules)
    J = jacobian(robot, q)
    assert J.shape == (6, 3 * n_modules)
    np.testing.assert_allclose(J, _finite_difference_jacobian(robot, q), atol=2e-6)
    assert backbone_points(robot, q, points_per_module=4).shape == (4 * n_modules + 1, 3)


def test_bad_inputs_raise_clear_errors() -> None:
    with pytest.raises(ValueError, match="shape"):
        forward_kinematics(ROBOT, np.zeros(8))
    with pytest.raises(ValueError, match="finite"):
        jacobian(ROBOT, np.full(9, np.nan))
    with pytest.raises(ValueError, match="outside"):
        forward_kinematics(ROBOT, np.full(9, 0.2))
    with pytest.raises(ValueError, match="points_per_module"):
        backbone_points(ROBOT, np.zeros(9), points_per_module=0)
    with pytest.raises(ValueError, match="finite"):
        segment_transform(0.1, float("nan"), 0.0)
