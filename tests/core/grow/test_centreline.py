import numpy as np
import pytest

from core import Robot
from core.errors import InvalidInput
from core.grow import (
    ArcLimits,
    ArcPath,
    centreline_limits,
    fit_centreline,
    growable_path,
    inverted_s,
    module_curvature_limit,
)


def test_the_bend_limit_is_the_papers_maximum_bending_angle() -> None:
    robot = Robot()
    # Towards a tendon, the best module length bends 95.5 degrees (the paper's maximum).
    limit = module_curvature_limit(robot, [0.0])[0]
    assert 9.0 < limit < 12.0
    between = module_curvature_limit(robot, [np.pi / 3])[0]  # between two tendons bends more
    assert between > limit
    assert centreline_limits(robot).max_curvature == pytest.approx(between)


def test_a_gentle_curve_from_the_base_is_fitted_and_within_limits() -> None:
    path = ArcPath.from_rows([[0.12, 3.0, 0.0], [0.13, 3.0, 1.0], [0.13, 2.0, 2.0]])
    points = path.points_at(np.linspace(0.0, path.total_length, 80))
    fit = fit_centreline(Robot(), points)
    assert fit.fit.max_error < 1e-3
    assert fit.within_limits and fit.reasons == ()
    assert all(c.within_limits for c in fit.checks)
    assert growable_path(fit) is fit.path


def test_the_inverted_s_bends_too_tightly_for_the_modules_at_their_lengths() -> None:
    path = inverted_s()
    points = path.points_at(np.linspace(0.0, path.total_length, 80))
    fit = fit_centreline(Robot(), points)
    assert fit.fit.max_error < 1e-3
    # At S = 0.16 a module cannot bend 45 degrees towards pi (the paper's arcs 2 and 3).
    assert [c.within_limits for c in fit.checks] == [True, False, False]
    assert "at its length" in fit.reasons[0]
    with pytest.raises(InvalidInput):
        growable_path(fit)
    assert growable_path(fit, bend_limits=False) is fit.path  # "path_arcs"/"free" bounds


def test_too_tight_a_bend_is_reported_and_refused_for_growing() -> None:
    tight = ArcPath.from_rows([[0.1, 0.0, 0.0], [0.2, 25.0, 0.0], [0.1, 0.0, 0.0]])
    points = tight.points_at(np.linspace(0.0, tight.total_length, 80))
    fit = fit_centreline(Robot(), points, limits=ArcLimits(max_curvature=40.0))
    assert not fit.within_limits
    bad = [c for c in fit.checks if not c.within_limits]
    assert bad and "bends too tightly" in (bad[0].reason or "")
    with pytest.raises(InvalidInput) as info:
        growable_path(fit)
    assert info.value.field == "points" and "too tightly" in str(info.value)


def test_too_long_or_too_short_a_centreline_is_refused() -> None:
    robot = Robot()
    with pytest.raises(InvalidInput) as info:
        fit_centreline(robot, [[0, 0, 0.3], [0, 0, 0.7]])
    assert info.value.field == "points" and "too long for the 3 modules" in str(info.value)
    with pytest.raises(InvalidInput) as info:
        fit_centreline(robot, [[0, 0, 0.1], [0, 0, 0.2]])
    assert info.value.field == "points" and "shorter than the compressed arm" in str(info.value)
    # A base stage lengthens the reach.
    assert fit_centreline(robot, [[0, 0, 0.3], [0, 0, 0.7]], base_stage=0.2).within_limits


def test_limits_that_cannot_cover_the_centreline_are_refused() -> None:
    with pytest.raises(InvalidInput) as info:
        fit_centreline(Robot(), [[0, 0, 0.2], [0, 0, 0.4]], limits=ArcLimits(max_arcs=1))
    assert info.value.field == "limits"
