"""Strokes: the model of a drawing as a list of polylines, and checks on it.

A drawing is a sequence of strokes; each stroke is a (K_i, D) array of points traced with the
LED on, in order. D = 3 for strokes in the robot base frame (m); D = 2 for strokes in a plane's
2D coordinates (see :mod:`core.paths.drawing_plane`). Between strokes the LED is off.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput

Stroke = NDArray[np.float64]
"""One stroke, (K, D) points."""

MAX_STROKES = 500
MAX_POINTS_PER_STROKE = 10_000
MAX_TOTAL_POINTS = 50_000


def check_strokes(
    strokes: Sequence[ArrayLike],
    *,
    dim: int = 3,
    name: str = "strokes",
    max_strokes: int = MAX_STROKES,
    max_points_per_stroke: int = MAX_POINTS_PER_STROKE,
    max_total_points: int = MAX_TOTAL_POINTS,
) -> tuple[Stroke, ...]:
    """Validate strokes and return them as float arrays without repeated consecutive points.

    Args:
        strokes: Sequence of (K_i, dim) point arrays.
        dim: Point dimension (2 or 3).
        name: Name used in error messages.
        max_strokes: Most strokes allowed.
        max_points_per_stroke: Most points allowed in one stroke.
        max_total_points: Most points allowed over all strokes.

    Raises:
        ValueError: empty drawing, a stroke with the wrong shape, non-finite values or too many
            points; the message names the stroke.
    """
    if dim not in (2, 3):
        raise InvalidInput("dim", f"must be 2 or 3, got {dim}")
    if isinstance(strokes, np.ndarray) and strokes.ndim == 2:
        strokes = [strokes]
    strokes = list(strokes)
    if not strokes:
        raise InvalidInput(name, "the drawing is empty (at least one stroke is required)")
    if len(strokes) > max_strokes:
        raise InvalidInput(name, f"at most {max_strokes} strokes, got {len(strokes)}")
    out: list[Stroke] = []
    total = 0
    for i, raw in enumerate(strokes):
        try:
            arr = np.asarray(raw, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(
                f"{name}[{i}]", f"expected a list of {dim}-D points ({exc})"
            ) from None
        if arr.ndim != 2 or arr.shape[1] != dim or arr.shape[0] < 1:
            raise InvalidInput(
                f"{name}[{i}]", f"expected shape (K, {dim}) with K >= 1, got {arr.shape}"
            )
        if arr.shape[0] > max_points_per_stroke:
            raise InvalidInput(
                f"{name}[{i}]",
                f"at most {max_points_per_stroke} points per stroke, got {arr.shape[0]}",
            )
        if not np.all(np.isfinite(arr)):
            raise InvalidInput(f"{name}[{i}]", "values must be finite (got NaN or inf)")
        keep = np.ones(len(arr), dtype=bool)
        keep[1:] = np.any(np.diff(arr, axis=0) != 0.0, axis=1)
        arr = arr[keep]
        total += len(arr)
        out.append(arr)
    if total > max_total_points:
        raise InvalidInput(name, f"at most {max_total_points} points in all, got {total}")
    return tuple(out)


def stroke_length(stroke: ArrayLike) -> float:
    """Arc length of one stroke (units of its points)."""
    p = np.asarray(stroke, dtype=float)
    if p.ndim != 2:
        raise InvalidInput("stroke", f"expected shape (K, D), got {p.shape}")
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def strokes_bounds(strokes: Sequence[ArrayLike]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Lower and upper corners (D,) of the axis-aligned box around all points."""
    pts = np.vstack([np.asarray(s, dtype=float) for s in strokes])
    return pts.min(axis=0), pts.max(axis=0)


def self_crossings(stroke: ArrayLike, *, block: int = 512) -> list[tuple[int, int]]:
    """Pairs (i, j), i < j - 1, of segments of a 2D stroke that cross each other.

    Segment i joins points i and i + 1. Touching at a shared endpoint of adjacent segments
    does not count; a closed stroke (last point = first) does not count as crossing itself.

    Args:
        stroke: (K, 2) points.
        block: Rows compared at a time (bounds memory for long strokes).
    """
    p = np.asarray(stroke, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise InvalidInput("stroke", f"expected shape (K, 2), got {p.shape}")
    if len(p) < 4:
        return []
    a, b = p[:-1], p[1:]
    n = len(a)
    closed = bool(np.all(p[0] == p[-1]))
    found: list[tuple[int, int]] = []

    def orient(o: NDArray, x: NDArray, y: NDArray) -> NDArray:
        return (x[..., 0] - o[..., 0]) * (y[..., 1] - o[..., 1]) - (x[..., 1] - o[..., 1]) * (
            y[..., 0] - o[..., 0]
        )

    for start in range(0, n, block):
        i = np.arange(start, min(start + block, n))
        ai, bi = a[i][:, None, :], b[i][:, None, :]
        aj, bj = a[None, :, :], b[None, :, :]
        d1, d2 = orient(ai, bi, aj), orient(ai, bi, bj)
        d3, d4 = orient(aj, bj, ai), orient(aj, bj, bi)
        hit = (d1 * d2 < 0) & (d3 * d4 < 0)
        jj = np.arange(n)[None, :]
        hit &= jj > i[:, None] + 1
        if closed:
            hit &= ~((i[:, None] == 0) & (jj == n - 1))
        for r, c in zip(*np.nonzero(hit), strict=True):
            found.append((int(i[r]), int(c)))
    return found


def join_connected_strokes(
    strokes: Sequence[ArrayLike], *, tolerance: float = 0.0, allow_reverse: bool = True
) -> tuple[Stroke, ...]:
    """Merge each stroke into the previous one when it continues where that one ends.

    Fonts and SVGs often draw one pen-down line as several strokes; joining them avoids
    switching the LED off and on (and stopping) in the middle of a line.

    Args:
        strokes: Strokes (K_i, D).
        tolerance: Largest end-to-start gap that still counts as connected (same unit).
        allow_reverse: Also join when an end of the stroke meets either end of the previous
            one, reversing as needed (the LED draws the same line either way).
    """

    def meets(a: Stroke, b: Stroke) -> bool:
        return bool(np.linalg.norm(a - b) <= tolerance)

    out: list[Stroke] = []
    for raw in strokes:
        s = np.asarray(raw, dtype=float)
        prev = out[-1] if out else None
        if prev is not None and meets(prev[-1], s[0]):
            out[-1] = np.vstack([prev, s[1:]])
        elif prev is not None and allow_reverse and meets(prev[-1], s[-1]):
            out[-1] = np.vstack([prev, s[::-1][1:]])
        elif prev is not None and allow_reverse and meets(prev[0], s[0]):
            out[-1] = np.vstack([prev[::-1], s[1:]])
        elif prev is not None and allow_reverse and meets(prev[0], s[-1]):
            out[-1] = np.vstack([s, prev[1:]])
        else:
            out.append(s.copy())
    return tuple(out)


def distances_to_strokes(
    points: ArrayLike, strokes: Sequence[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """Distance (M,) (m) of each point (M, 3) to the nearest segment of the strokes."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    segments = [
        np.stack([s[:-1], s[1:]], axis=1) if len(s) > 1 else np.stack([s, s], axis=1)
        for s in strokes
    ]
    if not len(p) or not segments:
        return np.zeros(len(p))
    seg = np.concatenate(segments)  # (S, 2, 3)
    a, ab = seg[:, 0], seg[:, 1] - seg[:, 0]
    length2 = np.maximum((ab**2).sum(axis=1), 1e-18)
    t = np.clip(((p[:, None, :] - a[None]) * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    return np.sqrt(((p[:, None, :] - nearest) ** 2).sum(axis=2).min(axis=1))
