"""Signed distances of many points to convex obstacles (boxes, spheres, cylinders), vectorised.

The exact point-to-shape distance, negative inside (the penetration depth): what the body check
of many sampled configurations needs at numpy speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput


def _rows(value: ArrayLike, width: int | None, field: str) -> NDArray[np.float64]:
    a = np.asarray(value, dtype=float)
    expected = (-1,) if width is None else (-1, width)
    a = a.reshape(expected) if a.size == 0 else a
    if a.ndim != len(expected) or (width is not None and a.shape[1] != width):
        raise InvalidInput(field, f"expected shape (K, {width}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInput(field, "values must be finite")
    return a


@dataclass(frozen=True, eq=False)
class ObstacleShapes:
    """Convex obstacles in one frame (m).

    Attributes:
        box_centres: (B, 3) box centres.
        box_half_sizes: (B, 3) half edge lengths along the box axes.
        box_rotations: (B, 3, 3) box axes as columns, in the frame.
        sphere_centres: (S, 3) sphere centres.
        sphere_radii: (S,) radii.
        cylinder_centres: (C, 3) cylinder centres.
        cylinder_axes: (C, 3) unit cylinder axes.
        cylinder_radii: (C,) radii.
        cylinder_half_heights: (C,) half heights.
    """

    box_centres: NDArray[np.float64]
    box_half_sizes: NDArray[np.float64]
    box_rotations: NDArray[np.float64]
    sphere_centres: NDArray[np.float64]
    sphere_radii: NDArray[np.float64]
    cylinder_centres: NDArray[np.float64]
    cylinder_axes: NDArray[np.float64]
    cylinder_radii: NDArray[np.float64]
    cylinder_half_heights: NDArray[np.float64]

    @classmethod
    def of(
        cls,
        *,
        box_centres: ArrayLike = (),
        box_half_sizes: ArrayLike = (),
        box_rotations: ArrayLike | None = None,
        sphere_centres: ArrayLike = (),
        sphere_radii: ArrayLike = (),
        cylinder_centres: ArrayLike = (),
        cylinder_axes: ArrayLike = (),
        cylinder_radii: ArrayLike = (),
        cylinder_half_heights: ArrayLike = (),
    ) -> ObstacleShapes:
        """Checked shapes; box rotations default to the frame's axes."""
        bc = _rows(box_centres, 3, "box_centres")
        bh = _rows(box_half_sizes, 3, "box_half_sizes")
        br = (
            np.tile(np.eye(3), (len(bc), 1, 1))
            if box_rotations is None
            else np.asarray(box_rotations, dtype=float).reshape(-1, 3, 3)
        )
        sc, sr = (
            _rows(sphere_centres, 3, "sphere_centres"),
            _rows(sphere_radii, None, "sphere_radii"),
        )
        cc, ca = (
            _rows(cylinder_centres, 3, "cylinder_centres"),
            _rows(cylinder_axes, 3, "cylinder_axes"),
        )
        cr = _rows(cylinder_radii, None, "cylinder_radii")
        chh = _rows(cylinder_half_heights, None, "cylinder_half_heights")
        if not (len(bc) == len(bh) == len(br)):
            raise InvalidInput("box_half_sizes", "one half size and rotation per box centre")
        if len(sc) != len(sr):
            raise InvalidInput("sphere_radii", "one radius per sphere centre")
        if not (len(cc) == len(ca) == len(cr) == len(chh)):
            raise InvalidInput("cylinder_axes", "one axis, radius and half height per cylinder")
        if np.any(bh < 0) or np.any(sr < 0) or np.any(cr < 0) or np.any(chh < 0):
            raise InvalidInput("box_half_sizes", "sizes and radii must be >= 0")
        norms = np.linalg.norm(ca, axis=1, keepdims=True) if len(ca) else np.ones((0, 1))
        if np.any(norms < 1e-12):
            raise InvalidInput("cylinder_axes", "must be non-zero")
        return cls(bc, bh, br, sc, sr, cc, ca / norms, cr, chh)

    @property
    def count(self) -> int:
        """Number of shapes."""
        return len(self.box_centres) + len(self.sphere_centres) + len(self.cylinder_centres)

    def clearance(self, points: ArrayLike) -> NDArray[np.float64]:
        """Signed distance (M,) of points (M, 3) to the nearest shape (m); +inf without shapes."""
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInput("points", f"expected shape (M, 3), got {p.shape}")
        # Coordinate by coordinate: an (M, 3) @ (3, 3) product is many times slower in numpy.
        x, y, z = np.ascontiguousarray(p.T)
        out = np.full(p.shape[0], np.inf)
        for c, h, R in zip(self.box_centres, self.box_half_sizes, self.box_rotations, strict=True):
            dx, dy, dz = x - c[0], y - c[1], z - c[2]
            q = [np.abs(dx * R[0, j] + dy * R[1, j] + dz * R[2, j]) - h[j] for j in range(3)]
            np.minimum(out, _box_distance(q), out=out)
        for c, r in zip(self.sphere_centres, self.sphere_radii, strict=True):
            dx, dy, dz = x - c[0], y - c[1], z - c[2]
            np.minimum(out, np.sqrt(dx * dx + dy * dy + dz * dz) - r, out=out)
        for c, a, r, hh in zip(
            self.cylinder_centres,
            self.cylinder_axes,
            self.cylinder_radii,
            self.cylinder_half_heights,
            strict=True,
        ):
            dx, dy, dz = x - c[0], y - c[1], z - c[2]
            along = dx * a[0] + dy * a[1] + dz * a[2]
            radial = np.sqrt(np.maximum(dx * dx + dy * dy + dz * dz - along * along, 0.0))
            np.minimum(out, _box_distance([radial - r, np.abs(along) - hh]), out=out)
        return out


def _box_distance(q: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Signed distance from per-axis excesses ``q`` (|local coordinate| - half extent)."""
    outside = np.sqrt(sum(np.maximum(v, 0.0) ** 2 for v in q))
    return outside + np.minimum(np.maximum.reduce(q), 0.0)
