import numpy as np
import pytest

from core.grow import ArcLimits, fit_arcs, inverted_s


def test_fits_an_arc_chain_closely() -> None:
    path = inverted_s()
    fit = fit_arcs(path.points_at(np.linspace(0, path.total_length, 60)), tolerance=1e-3)
    assert fit.max_error <= 1e-3
    assert fit.path.n_segments <= 4
    assert np.all(fit.path.curvatures <= 10.0 + 1e-9)


def test_a_helix_within_limits_and_error_reported_when_limits_bind() -> None:
    t = np.linspace(0, 2 * np.pi, 80)
    helix = np.c_[0.05 * np.cos(t) - 0.05, 0.05 * np.sin(t), 0.03 * t]
    fit = fit_arcs(helix, tolerance=2e-3, limits=ArcLimits(max_curvature=20.0))
    assert fit.max_error <= 2e-3
    tight = fit_arcs(helix, tolerance=2e-3, limits=ArcLimits(max_curvature=5.0, max_arcs=3))
    assert tight.max_error > 2e-3  # the helix curvature (14.7 1/m) is beyond the limit
    assert np.all(tight.path.curvatures <= 5.0 + 1e-9)


def test_bad_polylines_are_rejected() -> None:
    with pytest.raises(ValueError, match="points"):
        fit_arcs([[0, 0, 0]])
    with pytest.raises(ValueError, match="length"):
        fit_arcs([[0, 0, 0], [0, 0, 5.0]])
