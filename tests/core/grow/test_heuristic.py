import numpy as np
import pytest

from core.grow import ArcPath, heuristic_arcs, interpolate_arcs, inverted_s


def seed_a2(w: float, K_i: float, P_i: float, K_n: float, P_n: float) -> tuple[float, float]:
    """Paper A2.1-A2.4 exactly as printed."""
    if abs(P_i - P_n) > np.pi / 2:
        return w * (-K_i) + (1 - w) * K_n, w * (P_i + np.pi) + (1 - w) * P_n
    return w * K_i + (1 - w) * K_n, w * P_i + (1 - w) * P_n


@pytest.mark.parametrize("w", [0.0, 0.25, 0.5, 0.8, 1.0])
@pytest.mark.parametrize(
    ("K_i", "P_i", "K_n", "P_n"),
    [
        (4.9087, 0.0, 4.9087, np.pi),
        (3.0, 0.2, 5.0, 1.2),
        (2.0, 0.0, 6.0, 3.0),
        (4.0, 1.0, 4.0, 1.0),
    ],
)
def test_matches_the_seed_formulas(
    w: float, K_i: float, P_i: float, K_n: float, P_n: float
) -> None:
    kappa, phi = interpolate_arcs(w, K_i, P_i, K_n, P_n)
    k_seed, p_seed = seed_a2(w, K_i, P_i, K_n, P_n)
    assert kappa == pytest.approx(k_seed)
    assert np.exp(1j * phi) == pytest.approx(np.exp(1j * p_seed))


def test_pi_flip_passes_through_zero_curvature() -> None:
    kappa, phi = interpolate_arcs(0.5, 4.9087, 0.0, 4.9087, np.pi)
    assert kappa == pytest.approx(0.0, abs=1e-12)
    kappa, phi = interpolate_arcs(0.75, 4.9087, 0.0, 4.9087, np.pi)
    # Mostly still in arc i: bends like arc i (towards 0), expressed as -K/2 towards pi.
    assert kappa == pytest.approx(-4.9087 / 2) and phi == pytest.approx(np.pi)


def test_directions_compare_on_the_circle() -> None:
    kappa, phi = interpolate_arcs(0.5, 3.0, np.radians(170), 3.0, np.radians(-170))
    assert kappa == pytest.approx(3.0)
    assert abs(np.exp(1j * phi) - np.exp(1j * np.pi)) < 1e-9


def test_final_inverted_s_is_exact_and_straddling_module_interpolates() -> None:
    path = inverted_s()
    arcs = heuristic_arcs(path, 0.0, np.array([0.16, 0.16, 0.16]))
    np.testing.assert_allclose(arcs[:, 0], 0.16)
    np.testing.assert_allclose(arcs[:, 1], 4.9087 * 0.16)
    np.testing.assert_allclose(np.cos(arcs[:, 2]), [1, -1, -1], atol=1e-12)
    # Module 2 half in arc 1, half in arc 2: straight.
    arcs = heuristic_arcs(path, 0.0, np.array([0.12, 0.08, 0.08]))
    assert arcs[1, 1] == pytest.approx(0.0, abs=1e-12)


def test_module_over_three_arcs_averages_curvature_vectors() -> None:
    path = ArcPath.from_rows(
        [[0.05, 2.0, 0.0], [0.05, 2.0, np.pi / 2], [0.05, 2.0, 0.0], [0.3, 0, 0]]
    )
    arcs = heuristic_arcs(path, 0.0, np.array([0.15]))
    vec = arcs[0, 1] / 0.15 * np.array([np.cos(arcs[0, 2]), np.sin(arcs[0, 2])])
    np.testing.assert_allclose(vec, [4.0 / 3.0, 2.0 / 3.0], atol=1e-12)
