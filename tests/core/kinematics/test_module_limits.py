import numpy as np
import pytest

from core import Robot, tendons_from_arcs
from core.kinematics import clamp_arcs, max_bend_angle


def test_max_bend_is_the_largest_in_bound_bend() -> None:
    robot = Robot()
    rng = np.random.default_rng(1)
    for _ in range(50):
        S = rng.uniform(0.08, 0.18, 3)
        phi = rng.uniform(-np.pi, np.pi, 3)
        theta = max_bend_angle(robot, S, phi)
        l = tendons_from_arcs(robot, np.stack([S, theta, phi], 1))
        assert np.all(l >= -1e-12) and np.all(l <= 0.1 + 1e-12)
        l_more = tendons_from_arcs(robot, np.stack([S, theta * 1.01 + 1e-6, phi], 1))
        assert np.all(np.any((l_more < 0) | (l_more > 0.1), axis=1))


def test_compressed_module_cannot_bend_and_seed_max_bend_is_reached() -> None:
    robot = Robot()
    assert max_bend_angle(robot, np.full(3, 0.08), np.zeros(3)) == pytest.approx(0.0)
    # Largest bend over all lengths is the paper's 95.5 degrees (S = L0 + 2E/3, phi = 0).
    S = np.full(3, 0.08 + 2 * 0.1 / 3)
    assert np.degrees(max_bend_angle(robot, S, np.zeros(3))[0]) == pytest.approx(95.49, abs=0.01)


def test_clamp_keeps_length_and_direction() -> None:
    robot = Robot()
    arcs = np.array([[0.16, 2.0, 0.0], [0.2, -0.3, 1.0], [0.12, 0.1, 0.5]])
    out = clamp_arcs(robot, arcs)
    assert out[0, 0] == pytest.approx(0.16) and out[0, 2] == pytest.approx(0.0)
    assert out[0, 1] < 2.0
    assert out[1, 0] == pytest.approx(0.18)
    assert out[1, 2] == pytest.approx(1.0 - np.pi)
    np.testing.assert_allclose(out[2], arcs[2])
