"""Fitting an arbitrary 3D polyline with a chain of constant-curvature arcs within limits.

The paper leaves this as future work ("convert them first into constant curvature segments by
using some distance metrics"). We fit a G1 chain (each arc starts where and how the previous
one ends) starting at the polyline's first point along its first direction, matching polyline
points to the chain at equal (proportional) arc length, for n = ceil(L / max_length) arcs and
more until the error is within tolerance. Curvature vectors (K cos Phi, K sin Phi) are the
variables, so straight pieces are no special case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.grow.arc_path import ArcPath, arc_transforms
from core.rotations import frame_with_z


@dataclass(frozen=True)
class ArcLimits:
    """Limits of every fitted arc.

    Attributes:
        max_curvature: Largest curvature (1/m).
        min_length: Shortest arc (m).
        max_length: Longest arc (m).
        max_arcs: Most arcs to use.
    """

    max_curvature: float = 10.0
    min_length: float = 0.02
    max_length: float = 0.18
    max_arcs: int = 8

    def __post_init__(self) -> None:
        if not (self.max_curvature > 0 and 0 < self.min_length < self.max_length):
            raise InvalidInput(
                "limits",
                "need max_curvature > 0 and 0 < min_length < max_length, got "
                f"{self.max_curvature}, {self.min_length}, {self.max_length}",
            )
        if not 1 <= self.max_arcs <= 64:
            raise InvalidInput("limits.max_arcs", f"must be in [1, 64], got {self.max_arcs}")


@dataclass(frozen=True, eq=False)
class ArcFit:
    """A fitted arc chain.

    Attributes:
        path: The arcs, in the start frame.
        T_world_start: Start frame (4x4): origin at the first point, z along the first
            segment of the polyline.
        errors: Distance of each polyline point to its matched path point (k,) (m).
        max_error: Largest of them (m).
        rms_error: Their root mean square (m).
    """

    path: ArcPath
    T_world_start: NDArray[np.float64]
    errors: NDArray[np.float64]
    max_error: float
    rms_error: float


def start_frame(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Frame at the polyline's first point with z along its first segment."""
    z = points[1] - points[0]
    z = z / np.linalg.norm(z)
    T = np.eye(4)
    T[:3, :3] = frame_with_z(z)
    T[:3, 3] = points[0]
    return T


def _path_of(params: NDArray[np.float64], n: int) -> ArcPath:
    v = params.reshape(n, 3)
    return ArcPath(
        lengths=v[:, 0],
        curvatures=np.hypot(v[:, 1], v[:, 2]),
        directions=np.arctan2(v[:, 2], v[:, 1]),
    )


def _sequential_start(
    local: NDArray[np.float64], s: NDArray[np.float64], n: int, K: float
) -> NDArray[np.float64]:
    """Initial arcs: each fitted alone to its share of the polyline from the previous end."""
    L = float(s[-1])
    T = np.eye(4)
    x = []
    for i in range(n):
        a, b = i * L / n, (i + 1) * L / n
        sel = (s >= a - 1e-12) & (s <= b + 1e-12)
        target = (local[sel] - T[:3, 3]) @ T[:3, :3]
        t = s[sel] - a

        def residual(c: NDArray[np.float64], t=t, target=target) -> NDArray[np.float64]:
            k, phi = np.hypot(c[0], c[1]), np.arctan2(c[1], c[0])
            return (
                arc_transforms(t, np.full(t.size, k), np.full(t.size, phi))[:, :3, 3] - target
            ).ravel()

        from scipy.optimize import least_squares  # ~0.5 s to import: only when fitting

        c = least_squares(residual, np.array([1e-3, 0.0]), bounds=([-K, -K], [K, K])).x
        k, phi = float(np.hypot(c[0], c[1])), float(np.arctan2(c[1], c[0]))
        T = T @ arc_transforms([b - a], [k], [phi])[0]
        x += [b - a, c[0], c[1]]
    return np.array(x)


def fit_arcs(
    points: ArrayLike,
    *,
    limits: ArcLimits | None = None,
    tolerance: float = 1e-3,
) -> ArcFit:
    """Fit ``points`` (k, 3) (m) with the fewest arcs (within ``limits``) reaching ``tolerance``.

    Returns the best fit found even when no arc count reaches the tolerance (check
    ``max_error``).

    Raises:
        ValueError: fewer than 2 distinct points, non-finite values, or a polyline longer than
            max_arcs * max_length or shorter than min_length.
    """
    from scipy.optimize import least_squares  # ~0.5 s to import: only when fitting

    limits = ArcLimits() if limits is None else limits
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2 or not np.all(np.isfinite(P)):
        raise InvalidInput("points", f"expected finite shape (k >= 2, 3), got {P.shape}")
    step = np.linalg.norm(np.diff(P, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-9])
    P = P[keep]
    if P.shape[0] < 2:
        raise InvalidInput("points", "need at least 2 distinct points")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    L = float(s[-1])
    if limits.max_arcs * limits.max_length < L or limits.min_length > L:
        raise InvalidInput(
            "points",
            f"polyline length {L:.4g} m is outside what {limits.max_arcs} arcs of "
            f"[{limits.min_length:.4g}, {limits.max_length:.4g}] m can cover",
        )
    T0 = start_frame(P)
    local = (P - T0[:3, 3]) @ T0[:3, :3]
    fraction = s / L
    K = limits.max_curvature
    best: ArcFit | None = None
    n_min = max(1, int(np.ceil(L / limits.max_length - 1e-9)))
    n_max = min(limits.max_arcs, max(n_min, int(np.floor(L / limits.min_length + 1e-9))))
    for n in range(n_min, n_max + 1):
        lo = np.tile([limits.min_length, -K, -K], n)
        hi = np.tile([limits.max_length, K, K], n)
        x0 = np.clip(_sequential_start(local, s, n, K), lo, hi)

        def residual(x: NDArray[np.float64], n: int = n) -> NDArray[np.float64]:
            path = _path_of(x, n)
            fit = path.points_at(fraction * path.total_length)
            over = np.maximum(np.hypot(x[1::3], x[2::3]) - K, 0.0)
            return np.concatenate([(fit - local).ravel(), 10.0 * over])

        sol = least_squares(residual, x0, bounds=(lo, hi), xtol=1e-10, max_nfev=60)
        v = sol.x.reshape(n, 3)
        norm = np.hypot(v[:, 1], v[:, 2])
        scale = np.where(norm > K, K / np.maximum(norm, 1e-300), 1.0)
        v[:, 1:] *= scale[:, None]
        path = _path_of(v.ravel(), n)
        errors = np.linalg.norm(path.points_at(fraction * path.total_length) - local, axis=1)
        fit = ArcFit(
            path=path,
            T_world_start=T0,
            errors=errors,
            max_error=float(errors.max()),
            rms_error=float(np.sqrt(np.mean(errors**2))),
        )
        if best is None or fit.max_error < best.max_error:
            best = fit
        if fit.max_error <= tolerance:
            break
    assert best is not None
    return best
