"""A desired robot path: a G1-continuous chain of constant-curvature arcs {S_i, K_i, Phi_i}.

The path starts at the origin of its frame with tangent +z, exactly like the arm's base
(paper A1.2): segment i bends by theta_i = K_i S_i about the axis (-sin Phi_i, cos Phi_i, 0) of
its start frame, so a robot whose module i makes the arc (S_i, K_i S_i, Phi_i) lies on the path.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput

STRAIGHT_CURVATURE = 1e-9
"""Curvatures at or below this (1/m) count as straight (no bending direction)."""


def arc_transforms(
    lengths: ArrayLike, curvatures: ArrayLike, directions: ArrayLike
) -> NDArray[np.float64]:
    """Tip transforms of constant-curvature arcs in their start frames, shape (k, 4, 4).

    Exact and smooth through zero curvature (sinc forms).

    Args:
        lengths: Arc lengths t (m), shape (k,).
        curvatures: Curvatures K (1/m), shape (k,); a negative K bends towards Phi + pi.
        directions: Bending directions Phi (rad), shape (k,).
    """
    t = np.atleast_1d(np.asarray(lengths, dtype=float))
    K = np.broadcast_to(np.asarray(curvatures, dtype=float), t.shape)
    phi = np.broadcast_to(np.asarray(directions, dtype=float), t.shape)
    theta = K * t
    c, s = np.cos(phi), np.sin(phi)
    half_sinc = np.sinc(theta / (2.0 * np.pi))
    sin_ratio = np.sinc(theta / np.pi)  # sin(theta)/theta
    planar = t * 0.5 * theta * half_sinc**2  # t (1 - cos theta)/theta
    T = np.zeros((t.size, 4, 4))
    T[:, 0, 3] = planar * c
    T[:, 1, 3] = planar * s
    T[:, 2, 3] = t * sin_ratio
    T[:, 3, 3] = 1.0
    # Rodrigues about a = (-s, c, 0): R = I + sin(th) [a]x + (1 - cos th) [a]x^2.
    st, vt = np.sin(theta), 1.0 - np.cos(theta)
    T[:, 0, 0] = 1.0 - vt * c * c
    T[:, 0, 1] = -vt * c * s
    T[:, 0, 2] = st * c
    T[:, 1, 0] = -vt * c * s
    T[:, 1, 1] = 1.0 - vt * s * s
    T[:, 1, 2] = st * s
    T[:, 2, 0] = -st * c
    T[:, 2, 1] = -st * s
    T[:, 2, 2] = np.cos(theta)
    return T


@dataclass(frozen=True, eq=False)
class ArcPath:
    """A chain of constant-curvature arcs, base to tip.

    Attributes:
        lengths: Arc lengths S_i (m), shape (n,), each > 0.
        curvatures: Curvatures K_i (1/m), shape (n,), each >= 0.
        directions: Bending directions Phi_i (rad), shape (n,).
    """

    lengths: NDArray[np.float64]
    curvatures: NDArray[np.float64]
    directions: NDArray[np.float64]

    def __post_init__(self) -> None:
        arrays = {}
        for name in ("lengths", "curvatures", "directions"):
            a = np.atleast_1d(np.asarray(getattr(self, name), dtype=float)).copy()
            if a.ndim != 1 or a.size == 0:
                raise InvalidInput(f"path.{name}", f"expected a non-empty 1-D array, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise InvalidInput(f"path.{name}", "values must be finite")
            a.setflags(write=False)
            arrays[name] = a
        n = arrays["lengths"].size
        for name, a in arrays.items():
            if a.size != n:
                raise InvalidInput(
                    f"path.{name}", f"expected {n} values (one per arc), got {a.size}"
                )
        bad = np.flatnonzero(arrays["lengths"] <= 0.0)
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"path[{i}].length = {arrays['lengths'][i]:.6g} m must be > 0")
        bad = np.flatnonzero(arrays["curvatures"] < 0.0)
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"path[{i}].curvature = {arrays['curvatures'][i]:.6g} 1/m must be >= 0 "
                "(bend the other way with direction + pi)"
            )
        for name, a in arrays.items():
            object.__setattr__(self, name, a)

    @classmethod
    def from_rows(cls, arcs: ArrayLike) -> ArcPath:
        """Build from rows [S (m), K (1/m), Phi (rad)], shape (n, 3)."""
        a = np.asarray(arcs, dtype=float)
        if a.ndim != 2 or a.shape[1] != 3:
            raise InvalidInput("path", f"expected rows [S, K, Phi] of shape (n, 3), got {a.shape}")
        return cls(lengths=a[:, 0], curvatures=a[:, 1], directions=a[:, 2])

    @property
    def n_segments(self) -> int:
        """Number of arcs n."""
        return int(self.lengths.size)

    @property
    def total_length(self) -> float:
        """Sum of the arc lengths (m)."""
        return float(self.lengths.sum())

    @functools.cached_property
    def boundaries(self) -> NDArray[np.float64]:
        """Arc length at the start of each arc and at the end, shape (n + 1,) (m)."""
        b = np.concatenate([[0.0], np.cumsum(self.lengths)])
        b.setflags(write=False)
        return b

    def rows(self) -> NDArray[np.float64]:
        """The arcs as rows [S, K, Phi], shape (n, 3)."""
        return np.stack([self.lengths, self.curvatures, self.directions], axis=1)

    @functools.cached_property
    def _frames(self) -> NDArray[np.float64]:
        local = arc_transforms(self.lengths, self.curvatures, self.directions)
        frames = np.empty((self.n_segments + 1, 4, 4))
        frames[0] = np.eye(4)
        for i in range(self.n_segments):
            frames[i + 1] = frames[i] @ local[i]
        frames.setflags(write=False)
        return frames

    def segment_frames(self) -> NDArray[np.float64]:
        """Frames at the arc boundaries, shape (n + 1, 4, 4); index 0 is the identity."""
        return self._frames.copy()

    def segment_index(self, s: ArrayLike) -> NDArray[np.intp]:
        """Index of the arc containing each arc length ``s`` (clipped into the path)."""
        idx = np.searchsorted(self.boundaries, np.asarray(s, dtype=float), side="right") - 1
        return np.minimum(np.maximum(idx, 0), self.n_segments - 1)

    def _checked_s(self, s: ArrayLike) -> NDArray[np.float64]:
        s_arr = np.asarray(s, dtype=float).reshape(-1)
        total = float(self.boundaries[-1])
        if s_arr.size:
            lo, hi = float(s_arr.min()), float(s_arr.max())
            if not (lo >= -1e-6 and hi <= total + 1e-6):  # also catches NaN
                raise InvalidInput(
                    "s",
                    f"arc lengths must be finite and lie in [0, {total:.6g}] m, "
                    f"got [{lo:.6g}, {hi:.6g}]",
                )
        return np.minimum(np.maximum(s_arr, 0.0), total)

    def frames_at(self, s: ArrayLike) -> NDArray[np.float64]:
        """Frames (k, 4, 4) at arc lengths ``s`` (k,) (m); z is the path tangent.

        Raises:
            ValueError: ``s`` outside [0, total_length] (beyond 1 µm).
        """
        s_arr = self._checked_s(s)
        idx = self.segment_index(s_arr)
        local = arc_transforms(
            s_arr - self.boundaries[idx], self.curvatures[idx], self.directions[idx]
        )
        return self._frames[idx] @ local

    def points_at(self, s: ArrayLike) -> NDArray[np.float64]:
        """Points (k, 3) at arc lengths ``s`` (k,) (m) (positions only: faster than frames)."""
        s_arr = self._checked_s(s)
        idx = self.segment_index(s_arr)
        t = s_arr - self.boundaries[idx]
        K = self.curvatures[idx]
        phi = self.directions[idx]
        theta = K * t
        small = np.abs(theta) < 1e-4
        K_safe = np.where(small, 1.0, K)
        th2 = theta * theta
        planar = np.where(
            small, 0.5 * t * theta * (1.0 - th2 / 12.0), (1.0 - np.cos(theta)) / K_safe
        )
        axial = np.where(small, t * (1.0 - th2 / 6.0), np.sin(theta) / K_safe)
        local = np.stack([planar * np.cos(phi), planar * np.sin(phi), axial], axis=1)
        R = self._rotations[idx]
        return self._origins[idx] + (R @ local[:, :, None])[:, :, 0]

    @functools.cached_property
    def _rotations(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self._frames[:, :3, :3])

    @functools.cached_property
    def _origins(self) -> NDArray[np.float64]:
        return np.ascontiguousarray(self._frames[:, :3, 3])


def inverted_s() -> ArcPath:
    """The paper's inverted S: S = 0.16 m each, K = 4.9087 1/m, Phi = 0, pi, pi."""
    return ArcPath(
        lengths=np.full(3, 0.16),
        curvatures=np.full(3, 4.9087),
        directions=np.array([0.0, np.pi, np.pi]),
    )
