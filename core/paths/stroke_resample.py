"""Resample strokes by arc length, keeping sharp corners exactly."""

from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput


def corner_indices(stroke: ArrayLike, *, corner_angle: float) -> NDArray[np.int64]:
    """Indices of the vertices where the stroke turns by more than ``corner_angle`` (rad),
    plus both end points, ascending."""
    p = np.asarray(stroke, dtype=float)
    if len(p) < 3:
        return np.arange(len(p), dtype=np.int64)
    d = np.diff(p, axis=0)
    a, b = d[:-1], d[1:]
    cos = np.einsum("ij,ij->i", a, b) / np.maximum(
        np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300
    )
    turn = np.arccos(np.clip(cos, -1.0, 1.0))
    inner = np.flatnonzero(turn > corner_angle) + 1
    return np.concatenate([[0], inner, [len(p) - 1]]).astype(np.int64)


def _resample_piece(p: NDArray[np.float64], spacing: float) -> NDArray[np.float64]:
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(s[-1])
    if length == 0.0:
        return p[:1].copy()
    count = max(1, math.ceil(length / spacing - 1e-9))
    t = np.linspace(0.0, length, count + 1)
    return np.column_stack([np.interp(t, s, p[:, k]) for k in range(p.shape[1])])


def resample_stroke(
    stroke: ArrayLike, *, spacing: float, corner_angle: float = math.radians(20.0)
) -> NDArray[np.float64]:
    """Points at (nearly) equal arc-length steps of at most ``spacing`` along a polyline.

    The stroke is split at corners sharper than ``corner_angle`` and each piece is resampled
    evenly, so corners are kept exactly (an LED path would otherwise cut them). The first and
    last points are kept.

    Args:
        stroke: (K, D) points, K >= 1.
        spacing: Largest distance between consecutive output points (same unit), > 0.
        corner_angle: Turn angle (rad) above which a vertex is kept, in [0, pi].

    Returns:
        (M, D) points; a stroke of zero length returns its single point.
    """
    p = np.asarray(stroke, dtype=float)
    if p.ndim != 2 or p.shape[0] < 1:
        raise InvalidInput("stroke", f"expected shape (K, D) with K >= 1, got {p.shape}")
    if not (math.isfinite(spacing) and spacing > 0):
        raise InvalidInput("spacing", f"must be a finite number > 0, got {spacing}")
    if not 0.0 <= corner_angle <= math.pi:
        raise InvalidInput("corner_angle", f"must be in [0, pi] rad, got {corner_angle}")
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.any(np.diff(p, axis=0) != 0.0, axis=1)
    p = p[keep]
    if len(p) == 1:
        return p.copy()
    corners = corner_indices(p, corner_angle=corner_angle)
    pieces = [_resample_piece(p[a : b + 1], spacing) for a, b in itertools.pairwise(corners)]
    return np.vstack([pieces[0], *[q[1:] for q in pieces[1:]]])


def resample_strokes(
    strokes: list[NDArray[np.float64]] | tuple[NDArray[np.float64], ...],
    *,
    spacing: float,
    corner_angle: float = math.radians(20.0),
) -> tuple[NDArray[np.float64], ...]:
    """:func:`resample_stroke` applied to each stroke."""
    return tuple(resample_stroke(s, spacing=spacing, corner_angle=corner_angle) for s in strokes)
