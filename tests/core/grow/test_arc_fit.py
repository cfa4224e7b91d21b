import numpy as np
import pytest

from core.errors import InvalidInput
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


def test_a_fixed_start_frame_starts_the_chain_at_the_base_along_its_axis() -> None:
    path = inverted_s()
    points = path.points_at(np.linspace(0.05, path.total_length, 60))  # not from the base
    fit = fit_arcs(points, fixed_start=np.eye(4))
    np.testing.assert_allclose(fit.T_world_start, np.eye(4))
    assert fit.max_error <= 1e-3
    np.testing.assert_allclose(fit.path.frames_at([0.0])[0], np.eye(4), atol=1e-12)
    # Free start frame: the chain starts at the first point instead, along the first segment.
    free = fit_arcs(points)
    np.testing.assert_allclose(free.T_world_start[:3, 3], points[0])


def test_a_polyline_leaving_the_start_sideways_cannot_be_fitted_from_a_fixed_frame() -> None:
    sideways = np.c_[np.linspace(0.0, 0.3, 30), np.zeros(30), np.zeros(30)]
    assert fit_arcs(sideways).max_error < 1e-6  # its own start frame: a straight line
    fixed = fit_arcs(sideways, fixed_start=np.eye(4), limits=ArcLimits(max_curvature=5.0))
    assert fixed.max_error > 0.01  # leaves along z, cannot turn 90 degrees at once


def test_bad_fixed_start_frames_are_rejected() -> None:
    with pytest.raises(InvalidInput) as info:
        fit_arcs([[0, 0, 0.1], [0, 0, 0.2]], fixed_start=np.zeros((4, 4)))
    assert info.value.field == "fixed_start"
