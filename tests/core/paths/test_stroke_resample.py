"""Arc-length resampling."""

from __future__ import annotations

import math

import numpy as np
import pytest

from core.paths import resample_stroke, resample_strokes


def test_straight_line_is_evenly_spaced_with_both_ends() -> None:
    s = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    out = resample_stroke(s, spacing=0.003)
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert steps.max() <= 0.003 + 1e-12
    assert np.ptp(steps) < 1e-12
    np.testing.assert_allclose(out[[0, -1]], s)


def test_sharp_corners_are_kept_exactly() -> None:
    s = np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.0101]])
    out = resample_stroke(s, spacing=0.003)
    assert np.any(np.all(np.isclose(out, [0.01, 0.0]), axis=1))
    assert np.linalg.norm(np.diff(out, axis=0), axis=1).max() <= 0.003 + 1e-12


def test_smooth_curve_keeps_its_length() -> None:
    t = np.linspace(0, math.pi, 400)
    arc = np.column_stack([np.cos(t), np.sin(t)])
    out = resample_stroke(arc, spacing=0.05)
    length = np.linalg.norm(np.diff(out, axis=0), axis=1).sum()
    assert length == pytest.approx(math.pi, rel=1e-3)


def test_a_single_point_stays_a_point() -> None:
    out = resample_stroke(np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]), spacing=0.01)
    np.testing.assert_allclose(out, [[1, 2, 3]])


def test_bad_spacing_is_rejected() -> None:
    with pytest.raises(ValueError, match="spacing"):
        resample_stroke(np.zeros((2, 3)), spacing=0.0)


def test_resample_strokes_maps_every_stroke() -> None:
    out = resample_strokes(
        (np.array([[0.0, 0], [1, 0]]), np.array([[0.0, 1], [0, 3]])), spacing=0.5
    )
    assert [len(s) for s in out] == [3, 5]
