"""The drawing plane: where LED strokes live, its reachable region, and fitting strokes into it.

The plane is given in the robot base frame by an origin, a unit normal and an "up" direction.
The LED faces along the normal (the tip axis equals the normal), so a camera on the far side of
the plane, looking back at the arm, sees the drawing the right way round: plane coordinates are
(u, v) with v = up and u = up x normal ("right" for that camera).
"""

from __future__ import annotations

import functools
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.ik import IKOptions, solve_ik
from core.paths.strokes import Stroke, check_strokes, strokes_bounds
from core.robot import Robot
from core.targets import Target


def _unit(value: ArrayLike, name: str) -> NDArray[np.float64]:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise InvalidInput(name, f"expected 3 finite numbers, got {v!r}")
    scale = float(np.abs(v).max())  # divide first: huge components would overflow the norm
    if scale < 1e-12:
        raise InvalidInput(name, "must be a non-zero vector")
    v = v / scale
    return v / float(np.linalg.norm(v))


@dataclass(frozen=True, eq=False)
class DrawingPlane:
    """A plane in the robot base frame.

    Attributes:
        origin: A point on the plane (3,) (m); plane coordinates (0, 0).
        normal: Unit normal (3,); the LED (tip axis) points along it.
        up: Unit in-plane "up" (3,) (v axis); made orthogonal to the normal.
    """

    origin: NDArray[np.float64]
    normal: NDArray[np.float64]
    up: NDArray[np.float64]

    def __post_init__(self) -> None:
        origin = np.asarray(self.origin, dtype=float)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise InvalidInput("plane.origin", f"expected 3 finite numbers, got {origin!r}")
        normal = _unit(self.normal, "plane.normal")
        up = _unit(self.up, "plane.up")
        up = up - np.dot(up, normal) * normal
        if np.linalg.norm(up) < 1e-6:
            raise InvalidInput("plane.up", "must not be parallel to plane.normal")
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "normal", normal)
        object.__setattr__(self, "up", up / np.linalg.norm(up))

    @property
    def right(self) -> NDArray[np.float64]:
        """In-plane u axis (3,): up x normal."""
        return np.cross(self.up, self.normal)

    def key(self) -> tuple[float, ...]:
        """A hashable identity (for caches)."""
        return (*self.origin.tolist(), *self.normal.tolist(), *self.up.tolist())

    def intersect_ray(self, origin: ArrayLike, direction: ArrayLike) -> NDArray[np.float64] | None:
        """Where the ray ``origin + s * direction`` (s >= 0, base frame, m) meets the plane,
        or None (parallel, or pointing away)."""
        o = np.asarray(origin, dtype=float)
        d = np.asarray(direction, dtype=float)
        denominator = float(d @ self.normal)
        if abs(denominator) < 1e-9:
            return None
        s = float((self.origin - o) @ self.normal) / denominator
        return None if s < 0 else o + s * d

    def to_plane(self, points: ArrayLike) -> NDArray[np.float64]:
        """Plane coordinates (K, 2) (m) of base-frame points (K, 3), projected onto the plane."""
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInput("points", f"expected shape (K, 3), got {p.shape}")
        d = p - self.origin
        return np.column_stack([d @ self.right, d @ self.up])

    def from_plane(self, uv: ArrayLike) -> NDArray[np.float64]:
        """Base-frame points (K, 3) (m) of plane coordinates (K, 2) (m)."""
        q = np.asarray(uv, dtype=float)
        if q.ndim != 2 or q.shape[1] != 2:
            raise InvalidInput("uv", f"expected shape (K, 2), got {q.shape}")
        return self.origin + q[:, :1] * self.right + q[:, 1:] * self.up

    def distance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance (K,) (m) of base-frame points from the plane, along the normal."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        return (p - self.origin) @ self.normal


def default_drawing_plane(robot: Robot) -> DrawingPlane:
    """A vertical plane in front of the arm (the paper's Fig. 8E set-up), scaled to its reach.

    The plane faces the arm at 45% of the fully extended length along base +x and is centred
    30% of that length along the arm (base +z); the LED points along +x. "Up" is the world's
    up: base +z for an upright arm, -z for a hanging one (so text reads upright either way).
    """
    reach = robot.max_reach
    up = np.array([0.0, 0.0, 1.0 if robot.mounting == "upright" else -1.0])
    return DrawingPlane(
        origin=np.array([0.45 * reach, 0.0, 0.30 * reach]),
        normal=np.array([1.0, 0.0, 0.0]),
        up=up,
    )


@dataclass(frozen=True, eq=False)
class ReachableRegion:
    """Where on a plane the tip reaches with its axis along the plane normal.

    Attributes:
        plane: The plane.
        u: Grid coordinates along plane.right (nu,) (m).
        v: Grid coordinates along plane.up (nv,) (m).
        reachable: (nv, nu) bool, True where IK with position + axis converged.
        rectangle: Largest all-reachable axis-aligned rectangle (u0, u1, v0, v1) (m) by area.
        spacing: Grid spacing (m).
    """

    plane: DrawingPlane
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    reachable: NDArray[np.bool_]
    rectangle: tuple[float, float, float, float]
    spacing: float

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """Which base-frame points (K, 3) lie in a grid cell whose four corners are reachable.

        Distance from the plane is ignored (points are projected onto it).
        """
        uv = self.plane.to_plane(points)
        fj = (uv[:, 0] - self.u[0]) / self.spacing
        fi = (uv[:, 1] - self.v[0]) / self.spacing
        nv, nu = self.reachable.shape
        inside = (fj >= -1e-9) & (fj <= nu - 1 + 1e-9) & (fi >= -1e-9) & (fi <= nv - 1 + 1e-9)
        j0 = np.clip(np.floor(fj + 1e-9).astype(int), 0, max(nu - 2, 0))
        i0 = np.clip(np.floor(fi + 1e-9).astype(int), 0, max(nv - 2, 0))
        j1, i1 = np.minimum(j0 + 1, nu - 1), np.minimum(i0 + 1, nv - 1)
        r = self.reachable
        ok = r[i0, j0] & r[i0, j1] & r[i1, j0] & r[i1, j1]
        return inside & ok

    def edge_margin(self) -> NDArray[np.float64]:
        """(nv, nu) distance (m) from each reachable grid point to the nearest unreachable one,
        0 where unreachable: how far a stroke there may move before it leaves the reach.
        Beyond the sampled grid counts as unreachable."""
        from scipy.ndimage import distance_transform_edt  # slow to import: only when asked

        padded = np.pad(self.reachable, 1, constant_values=False)
        distance = np.asarray(distance_transform_edt(padded), dtype=float)
        return distance[1:-1, 1:-1] * self.spacing

    def best_rectangle(self, *, aspect: float | None = None) -> tuple[float, float, float, float]:
        """Largest all-reachable rectangle (u0, u1, v0, v1) (m).

        Args:
            aspect: Width / height of the content to fit; the rectangle that lets that content
                be largest is returned. None: the rectangle of largest area.
        """
        i0, i1, j0, j1 = _largest_rectangle(self.reachable, self.spacing, aspect)
        return (float(self.u[j0]), float(self.u[j1]), float(self.v[i0]), float(self.v[i1]))


def _largest_rectangle(
    mask: NDArray[np.bool_], spacing: float, aspect: float | None
) -> tuple[int, int, int, int]:
    """Row/column index bounds (i0, i1, j0, j1) of the best all-True rectangle in ``mask``."""
    nv, nu = mask.shape
    best, best_score = (0, 0, 0, 0), -1.0
    if not mask.any():
        return best
    for i0 in range(nv):
        full = np.ones(nu, dtype=bool)
        for i1 in range(i0, nv):
            full &= mask[i1]
            if not full.any():
                break
            # Longest run of consecutive True columns.
            padded = np.concatenate([[False], full, [False]])
            edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
            starts, ends = edges[::2], edges[1::2] - 1
            k = int(np.argmax(ends - starts))
            j0, j1 = int(starts[k]), int(ends[k])
            W, H = (j1 - j0) * spacing, (i1 - i0) * spacing
            if aspect is None:
                score = W * H + 1e-12 * (W + H)
            else:
                score = min(W / max(aspect, 1e-9), H) + 1e-12 * W * H
            if score > best_score:
                best, best_score = (i0, i1, j0, j1), score
    return best


_MAX_ATTEMPTS = 2
"""Warm starts tried per grid point (from different reachable neighbours)."""


@functools.lru_cache(maxsize=16)
def _region_cached(
    robot: Robot, plane_key: tuple[float, ...], spacing: float, extent: float
) -> ReachableRegion:
    k = plane_key
    plane = DrawingPlane(origin=np.array(k[0:3]), normal=np.array(k[3:6]), up=np.array(k[6:9]))
    half = int(np.ceil(extent / spacing))
    coords = np.arange(-half, half + 1, dtype=np.float64) * spacing
    n = len(coords)
    reachable = np.zeros((n, n), dtype=bool)
    attempts = np.zeros((n, n), dtype=np.int8)
    options = IKOptions(restarts=1)
    axis = plane.normal

    def point(i: int, j: int) -> NDArray[np.float64]:
        return plane.origin + coords[j] * plane.right + coords[i] * plane.up

    def solve(i: int, j: int, paper: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
        attempts[i, j] += 1
        p = point(i, j)
        if np.linalg.norm(p) > robot.max_reach:
            attempts[i, j] = _MAX_ATTEMPTS
            return None
        sol = solve_ik(robot, Target(position=p, axis=axis), initial=paper, options=options)
        if sol.status != "converged":
            return None
        reachable[i, j] = True
        return sol.tendons

    # Flood fill from the plane origin (or, if it is out of reach, from a coarse scan).
    queue: deque[tuple[int, int, NDArray[np.float64]]] = deque()
    c = half
    q = solve(c, c, None)
    if q is not None:
        queue.append((c, c, q))
    else:
        step = max(1, n // 8)
        for i in range(0, n, step):
            for j in range(0, n, step):
                if attempts[i, j] == 0:
                    q = solve(i, j, None)
                    if q is not None:
                        queue.append((i, j, q))
    while queue:
        i, j, q = queue.popleft()
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            a, b = i + di, j + dj
            if 0 <= a < n and 0 <= b < n and not reachable[a, b] and attempts[a, b] < _MAX_ATTEMPTS:
                qn = solve(a, b, q)
                if qn is not None:
                    queue.append((a, b, qn))
    rows = np.flatnonzero(reachable.any(axis=1))
    cols = np.flatnonzero(reachable.any(axis=0))
    if len(rows) == 0:
        rows = cols = np.array([c])
    rs, cs = slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)
    mask = reachable[rs, cs]
    u = np.asarray(coords[cs], dtype=np.float64).copy()
    v = np.asarray(coords[rs], dtype=np.float64).copy()
    i0, i1, j0, j1 = _largest_rectangle(mask, spacing, None)
    mask.setflags(write=False)
    return ReachableRegion(
        plane=plane,
        u=u,
        v=v,
        reachable=mask,
        rectangle=(float(u[j0]), float(u[j1]), float(v[i0]), float(v[i1])),
        spacing=spacing,
    )


def reachable_region(
    robot: Robot,
    plane: DrawingPlane,
    *,
    spacing: float = 0.02,
    extent: float | None = None,
) -> ReachableRegion:
    """Sample where on ``plane`` the tip reaches with its axis along the plane normal.

    A flood fill over a square grid centred on the plane origin solves position + axis IK at
    each grid point, warm-started from a reachable neighbour. Memoized per (robot, plane,
    spacing, extent); the first call takes about a second for the default robot.

    Args:
        robot: The robot.
        plane: The drawing plane.
        spacing: Grid spacing (m), in [0.002, 0.1].
        extent: Half-size of the sampled square (m); default the arm's full length.
    """
    if not 0.002 <= spacing <= 0.1:
        raise InvalidInput("spacing", f"must be in [0.002, 0.1] m, got {spacing}")
    extent = robot.max_reach if extent is None else float(extent)
    if not 0 < extent <= 10 * robot.max_reach or extent / spacing > 200:
        raise InvalidInput(
            "extent",
            f"must be in (0, {10 * robot.max_reach:.3g}] m with at most 200 grid steps "
            f"per side, got {extent} m at spacing {spacing} m",
        )
    return _region_cached(robot, plane.key(), float(spacing), extent)


def place_strokes(
    region: ReachableRegion,
    strokes_uv: Sequence[ArrayLike],
    *,
    scale: float | None = None,
    margin: float = 0.05,
) -> tuple[Stroke, ...]:
    """Map 2D strokes (v up) onto the plane, centred in the largest reachable rectangle.

    Args:
        region: The reachable region of the plane.
        strokes_uv: 2D strokes (K_i, 2) in any unit, x right and y up.
        scale: Metres per stroke unit; default the largest that fits the rectangle (for the
            strokes' aspect ratio) less ``margin`` on every side.
        margin: Fraction of the rectangle kept free on each side when fitting, in [0, 0.45].

    Returns:
        Strokes (K_i, 3) in the robot base frame (m), on the plane. Points may fall outside the
        region when ``scale`` is given; check with :meth:`ReachableRegion.contains`.
    """
    if not 0.0 <= margin <= 0.45:
        raise InvalidInput("margin", f"must be in [0, 0.45], got {margin}")
    strokes = check_strokes(strokes_uv, dim=2, name="strokes")
    lo, hi = strokes_bounds(strokes)
    size = hi - lo
    aspect = float(size[0] / size[1]) if size[1] > 0 else 1e9
    u0, u1, v0, v1 = region.best_rectangle(aspect=aspect)
    W, H = (u1 - u0) * (1 - 2 * margin), (v1 - v0) * (1 - 2 * margin)
    if scale is None:
        limits = [W / size[0] if size[0] > 0 else np.inf, H / size[1] if size[1] > 0 else np.inf]
        scale = float(min(limits))
        if not np.isfinite(scale) or scale <= 0:
            scale = 1.0  # a single point: any scale places it at the centre
    elif not (np.isfinite(scale) and scale > 0):
        raise InvalidInput("scale", f"must be a finite number > 0, got {scale}")
    centre = np.array([(u0 + u1) / 2, (v0 + v1) / 2])
    mid = (lo + hi) / 2
    return tuple(region.plane.from_plane(centre + (s - mid) * scale) for s in strokes)
