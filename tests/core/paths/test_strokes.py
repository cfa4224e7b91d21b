"""Strokes model: validation, self-crossings, joining."""

from __future__ import annotations

import numpy as np
import pytest

from core.paths import (
    check_strokes,
    join_connected_strokes,
    self_crossings,
    stroke_length,
    strokes_bounds,
)

pytestmark = pytest.mark.processes


def test_check_strokes_returns_float_arrays_without_repeated_points() -> None:
    (s,) = check_strokes([[[0, 0, 0], [0, 0, 0], [1, 0, 0]]])
    assert s.dtype == np.float64
    assert s.shape == (2, 3)


def test_a_list_with_one_2d_array_is_one_stroke() -> None:
    assert len(check_strokes([np.zeros((4, 2)) + np.arange(4)[:, None]], dim=2)) == 1


@pytest.mark.parametrize(
    ("strokes", "message"),
    [
        ([], "empty"),
        ([[[0, 0]]], r"strokes\[0\]: expected shape \(K, 3\)"),
        ([[[0, 0, 0]], [[0, 0, np.nan]]], r"strokes\[1\]: values must be finite"),
        ([[]], r"strokes\[0\]"),
    ],
)
def test_bad_strokes_get_clear_errors(strokes: list, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        check_strokes(strokes)


def test_too_many_points_is_rejected() -> None:
    with pytest.raises(ValueError, match="at most 10 points per stroke"):
        check_strokes([np.random.default_rng(0).random((11, 3))], max_points_per_stroke=10)


def test_length_and_bounds() -> None:
    s = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]])
    assert stroke_length(s) == pytest.approx(9.0)
    lo, hi = strokes_bounds([s])
    np.testing.assert_allclose(lo, [0, 0])
    np.testing.assert_allclose(hi, [3, 4])


def test_figure_eight_crosses_itself_but_a_square_and_a_zigzag_do_not() -> None:
    t = np.linspace(0.5 * np.pi, 2.4 * np.pi, 200)  # open, crossing at the centre
    eight = np.column_stack([np.sin(t), np.sin(t) * np.cos(t)])
    assert self_crossings(eight)
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    assert self_crossings(square) == []
    zigzag = np.column_stack([np.arange(20.0), np.arange(20) % 2])
    assert self_crossings(zigzag) == []


def test_crossing_segments_are_named() -> None:
    s = np.array([[0, 0], [2, 2], [2, 0], [0, 2]], dtype=float)  # segment 0 crosses segment 2
    assert self_crossings(s) == [(0, 2)]


def test_join_connected_strokes_merges_chains_only() -> None:
    a = np.array([[0.0, 0.0], [1.0, 0.0]])
    b = np.array([[1.0, 0.0], [1.0, 1.0]])
    c = np.array([[5.0, 5.0], [6.0, 5.0]])
    joined = join_connected_strokes([a, b, c])
    assert len(joined) == 2
    np.testing.assert_allclose(joined[0], [[0, 0], [1, 0], [1, 1]])


def test_join_connected_strokes_reverses_a_stroke_that_ends_at_the_join() -> None:
    a = np.array([[0.0, 1.0], [1.0, 0.0]])
    b = np.array([[2.0, 1.0], [1.0, 0.0]])  # a "V" drawn as two downstrokes
    (v,) = join_connected_strokes([a, b])
    np.testing.assert_allclose(v, [[0, 1], [1, 0], [2, 1]])
    assert len(join_connected_strokes([a, b], allow_reverse=False)) == 2
