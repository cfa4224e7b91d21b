"""Rotation helpers: axis-angle errors and frames with a given z axis."""

import numpy as np
import pytest

from core.rotations import (
    frame_with_z,
    frames_with_z,
    rotation_angle_between,
)


@pytest.mark.parametrize(
    "z", [[0, 0, 1], [1, 0, 0], [0, -1, 0], [0.95, 0.1, 0.3], [-0.2, 0.7, -0.68]]
)
def test_frame_with_z_is_a_proper_rotation_with_that_z_column(z: list[float]) -> None:
    axis = np.asarray(z, dtype=float) / np.linalg.norm(z)
    R = frame_with_z(axis)
    np.testing.assert_allclose(R[:, 2], axis, atol=1e-15)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_batched_frames_are_the_single_frames_bit_for_bit() -> None:
    rng = np.random.default_rng(5)
    axes = rng.normal(size=(4000, 3))
    axes[:1000, 0] = np.sign(axes[:1000, 0]) * 4.0  # near the x axis: the other helper
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    axes = np.vstack([axes, [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    batched = frames_with_z(axes)  # computed separately, vectorized
    # Bit for bit: the IK iterates depend on the last bit of the target frame, and a batch
    # must return what single solves return.
    for axis, R in zip(axes, batched, strict=True):
        np.testing.assert_array_equal(R, frame_with_z(axis))


def test_angle_between_frames() -> None:
    R = frame_with_z([0.0, 0.0, 1.0])
    turned = frame_with_z([1.0, 0.0, 0.0])
    assert rotation_angle_between(R, R) == pytest.approx(0.0, abs=1e-12)
    assert rotation_angle_between(R, turned) > 0.5
