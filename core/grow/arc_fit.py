"""Fitting an arbitrary 3D polyline with a chain of constant-curvature arcs within limits.

The paper leaves this as future work ("convert them first into constant curvature segments by
using some distance metrics"). We fit a G1 chain (each arc starts where and how the previous
one ends) starting at the polyline's first point along its first direction (or in a given fixed
start frame, e.g. the arm's base), matching polyline points to the chain at equal (proportional)
arc length, for n = ceil(L / max_length) arcs and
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
            segment of the polyline, or the fixed start frame given to :func:`fit_arcs`.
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


def _checked_frame(T: ArrayLike) -> NDArray[np.float64]:
    """A fixed start frame (4, 4): finite, orthonormal rotation, last row [0, 0, 0, 1]."""
    F = np.asarray(T, dtype=float)
    if F.shape != (4, 4) or not np.all(np.isfinite(F)):
        raise InvalidInput("fixed_start", f"expected a finite (4, 4) frame, got {F.shape}")
    R = F[:3, :3]
    if not (
        np.allclose(R.T @ R, np.eye(3), atol=1e-6)
        and np.linalg.det(R) > 0
        and np.allclose(F[3], [0.0, 0.0, 0.0, 1.0])
    ):
        raise InvalidInput("fixed_start", "expected a rigid transform (orthonormal rotation)")
    return F


def _path_of(params: NDArray[np.float64], n: int) -> ArcPath:
    v = params.reshape(n, 3)
    return ArcPath(
        lengths=v[:, 0],
        curvatures=np.hypot(v[:, 1], v[:, 2]),
        directions=np.arctan2(v[:, 2], v[:, 1]),
    )


def _arc_points(
    t: NDArray[np.float64], kx: NDArray[np.float64] | float, ky: NDArray[np.float64] | float
) -> NDArray[np.float64]:
    """Points (k, 3) at lengths t along arcs of curvature vector (kx, ky) in their start frames.

    (1 - cos Kt)/K^2 and sin(Kt)/K in sinc form: smooth through K = 0, no branches.
    """
    K = np.hypot(kx, ky)
    theta = K * t
    planar = 0.5 * t * t * np.sinc(theta / (2.0 * np.pi)) ** 2
    return np.stack([planar * kx, planar * ky, t * np.sinc(theta / np.pi)], axis=-1)


def _chain_points(v: NDArray[np.float64], fraction: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points (k, 3) of the chain of arcs rows v = [S, kx, ky] (n, 3) at fractions of its length.

    The fitter's inner loop: the same curve as :meth:`ArcPath.points_at`, without building one.
    """
    S = v[:, 0]
    K = np.hypot(v[:, 1], v[:, 2])
    local = arc_transforms(S, K, np.arctan2(v[:, 2], v[:, 1]))
    n = S.size
    frames = np.empty((n, 4, 4))
    frames[0] = np.eye(4)
    for i in range(1, n):
        frames[i] = frames[i - 1] @ local[i - 1]
    starts = np.concatenate([[0.0], np.cumsum(S)])
    s = fraction * starts[-1]
    idx = np.minimum(np.searchsorted(starts, s, side="right") - 1, n - 1)
    t = s - starts[idx]
    p = _arc_points(t, v[idx, 1], v[idx, 2])
    return frames[idx, :3, 3] + np.einsum("kij,kj->ki", frames[idx, :3, :3], p)


def _chord_start(
    local: NDArray[np.float64], s: NDArray[np.float64], n: int, K: float
) -> NDArray[np.float64]:
    """Initial arcs [S, kx, ky] (3n,): each the arc from the previous end (position and
    tangent) through the polyline point at the end of its equal share of the length.

    An arc leaving the origin along z through q = (x, y, z) bends towards atan2(y, x) with
    K = 2 rho / (rho^2 + z^2) (rho = |(x, y)|) and turns by 2 atan2(rho, z); no solver needed.
    """
    L = float(s[-1])
    T = np.eye(4)
    x = []
    ends = np.linspace(0.0, L, n + 1)[1:]
    targets = np.stack([np.interp(ends, s, local[:, j]) for j in range(3)], axis=1)
    for i in range(n):
        q = (targets[i] - T[:3, 3]) @ T[:3, :3]
        rho, d2 = float(np.hypot(q[0], q[1])), float(q @ q)
        k = min(2.0 * rho / d2, K) if d2 > 1e-18 else 0.0
        turn = 2.0 * np.arctan2(rho, q[2])
        length = turn / k if k > 1e-9 else float(np.sqrt(d2))
        length = length if length > 1e-9 else L / n
        phi = float(np.arctan2(q[1], q[0]))
        T = T @ arc_transforms([length], [k], [phi])[0]
        x += [length, k * np.cos(phi), k * np.sin(phi)]
    return np.array(x)


SOLVER_POINTS = 32
"""Most polyline points the solver matches (evenly spread by arc length); the reported errors
are taken at every point."""


def fit_arcs(
    points: ArrayLike,
    *,
    limits: ArcLimits | None = None,
    tolerance: float = 1e-3,
    fixed_start: ArrayLike | None = None,
) -> ArcFit:
    """Fit ``points`` (k, 3) (m) with the fewest arcs (within ``limits``) reaching ``tolerance``.

    Returns the best fit found even when no arc count reaches the tolerance (check
    ``max_error``).

    Args:
        points: The polyline (k, 3) (m), in the frame of ``fixed_start`` when given.
        limits: Limits of every arc; default :class:`ArcLimits`.
        tolerance: Largest point distance (m) that ends the search over arc counts.
        fixed_start: A start frame (4, 4) the chain must start in: at its origin with tangent
            along its z (e.g. the identity for an arm's base frame). The polyline is then
            measured from that origin: a first point elsewhere is reached by the first arc.
            None starts at the first point along the first segment.

    Raises:
        InvalidInput: fewer than 2 distinct points, non-finite values or a bad ``fixed_start``
            (field ``points``/``fixed_start``), or a polyline longer than max_arcs * max_length
            or shorter than min_length (``points``).
    """
    from scipy.optimize import least_squares  # ~0.5 s to import: only when fitting

    limits = ArcLimits() if limits is None else limits
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 2 or not np.all(np.isfinite(P)):
        raise InvalidInput("points", f"expected finite shape (k >= 2, 3), got {P.shape}")
    step = np.linalg.norm(np.diff(P, axis=0), axis=1)
    keep = np.concatenate([[True], step > 1e-9])
    P = P[keep]
    if fixed_start is None:
        if P.shape[0] < 2:
            raise InvalidInput("points", "need at least 2 distinct points")
        T0 = start_frame(P)
        lead = 0.0
    else:
        T0 = _checked_frame(fixed_start)
        lead = float(np.linalg.norm(P[0] - T0[:3, 3]))
        if P.shape[0] < 2 and lead <= 1e-9:
            raise InvalidInput("points", "need a point away from the start frame's origin")
    s = lead + np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    L = float(s[-1])
    if limits.max_arcs * limits.max_length < L or limits.min_length > L:
        raise InvalidInput(
            "points",
            f"polyline length {L:.4g} m is outside what {limits.max_arcs} arcs of "
            f"[{limits.min_length:.4g}, {limits.max_length:.4g}] m can cover",
        )
    local = (P - T0[:3, 3]) @ T0[:3, :3]
    fraction = s / L
    K = limits.max_curvature
    best: ArcFit | None = None
    n_min = max(1, int(np.ceil(L / limits.max_length - 1e-9)))
    n_max = min(limits.max_arcs, max(n_min, int(np.floor(L / limits.min_length + 1e-9))))
    picked = np.unique(np.searchsorted(s, np.linspace(s[0], L, SOLVER_POINTS)).clip(0, s.size - 1))
    fraction_solver, local_solver = fraction[picked], local[picked]
    for n in range(n_min, n_max + 1):
        lo = np.tile([limits.min_length, -K, -K], n)
        hi = np.tile([limits.max_length, K, K], n)
        x0 = np.clip(_chord_start(local, s, n, K), lo, hi)

        def residual(x: NDArray[np.float64], n: int = n) -> NDArray[np.float64]:
            fit = _chain_points(x.reshape(n, 3), fraction_solver)
            over = np.maximum(np.hypot(x[1::3], x[2::3]) - K, 0.0)
            return np.concatenate([(fit - local_solver).ravel(), 10.0 * over])

        sol = least_squares(residual, x0, bounds=(lo, hi), xtol=1e-10, ftol=1e-4, max_nfev=60)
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
