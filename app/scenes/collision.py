"""Collision checking of the robot body against scene obstacles, with python-fcl.

The body is a tube of the module radius along the backbone: one fcl cylinder per pair of
consecutive backbone points. (Capsules would round the tube off a radius beyond the end plate
and below the base, reporting contacts that are not there; between cylinders the wedge left
open on the outside of a bend is under 0.2 mm deep for 10 points per module.) Distances are
fcl's signed distances (negative = penetration depth), so "clearance" below is the gap between
the tube surface and the nearest obstacle.
"""

from __future__ import annotations

from dataclasses import dataclass

import fcl
import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.scenes.scene import Box, Cylinder, Scene, Shape, Sphere
from core.errors import InvalidInput
from core.rotations import frame_with_z

_AXIS_ROTATION = {
    "x": np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]]),
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]),
    "z": np.eye(3),
}


_PROBE_RADIUS = 1e-3


def _fcl_object(shape: Shape) -> fcl.CollisionObject:
    if isinstance(shape, Box):
        return fcl.CollisionObject(fcl.Box(*shape.size), fcl.Transform(shape.center))
    if isinstance(shape, Sphere):
        return fcl.CollisionObject(fcl.Sphere(shape.radius), fcl.Transform(shape.center))
    if isinstance(shape, Cylinder):
        return fcl.CollisionObject(
            fcl.Cylinder(shape.radius, shape.height),
            fcl.Transform(_AXIS_ROTATION[shape.axis], shape.center),
        )
    raise TypeError(f"unknown shape {shape!r}")


def _segment_transform(a: NDArray[np.float64], b: NDArray[np.float64]) -> fcl.Transform:
    """Transform placing a z-aligned cylinder centred between ``a`` and ``b``."""
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    return fcl.Transform(frame_with_z(z), 0.5 * (a + b))


@dataclass(frozen=True, eq=False)
class BodyCheck:
    """The robot body against the obstacles at one instant.

    Attributes:
        segment_clearance: Tube-surface clearance of each backbone segment (P-1,) (m);
            +inf without obstacles.
        nearest_obstacle: Name of the nearest obstacle per segment ("" without obstacles).
        min_clearance: Smallest of them (m).
        collides: Whether any segment touches or penetrates an obstacle.
    """

    segment_clearance: NDArray[np.float64]
    nearest_obstacle: tuple[str, ...]
    min_clearance: float
    collides: bool

    @property
    def colliding_segments(self) -> NDArray[np.intp]:
        """Indices of segments in contact (clearance <= 0)."""
        return np.flatnonzero(self.segment_clearance <= 0.0)


class SceneCollider:
    """fcl collision objects of a scene's obstacles, queried in the world or base frame."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self._names = [s.name for s in scene.obstacles]
        self._objects = [_fcl_object(s) for s in scene.obstacles]
        self._T_world_base = scene.T_world_base
        self._request = fcl.DistanceRequest(enable_signed_distance=True)
        # fcl's signed GJK is inaccurate for a vanishing sphere; a 1 mm probe, added back, is exact.
        self._probe = fcl.CollisionObject(fcl.Sphere(_PROBE_RADIUS), fcl.Transform())

    def to_world(self, points_base: ArrayLike) -> NDArray[np.float64]:
        """Base-frame points (M, 3) -> world frame."""
        p = np.asarray(points_base, dtype=float)
        T = self._T_world_base
        return p @ T[:3, :3].T + T[:3, 3]

    def point_clearance(self, points_world: ArrayLike) -> NDArray[np.float64]:
        """Signed distance (M,) of world points (M, 3) to the nearest obstacle (m)."""
        p = np.asarray(points_world, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInput("points", f"expected shape (M, 3), got {p.shape}")
        out = np.full(p.shape[0], np.inf)
        for k, point in enumerate(p):
            self._probe.setTranslation(point)
            for obj in self._objects:
                d = fcl.distance(self._probe, obj, self._request, fcl.DistanceResult())
                out[k] = min(out[k], d + _PROBE_RADIUS)
        return out

    def clearance_in_base(self, points_base: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distance of base-frame points to the obstacles (the planner's clearance)."""
        return self.point_clearance(self.to_world(points_base))

    def check_body(self, backbone_world: ArrayLike, radius: float) -> BodyCheck:
        """Tube of ``radius`` (m) along a world-frame backbone (P, 3) against the obstacles."""
        p = np.asarray(backbone_world, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2:
            raise InvalidInput("backbone", f"expected shape (P >= 2, 3), got {p.shape}")
        n = p.shape[0] - 1
        clearance = np.full(n, np.inf)
        nearest = [""] * n
        for k in range(n):
            length = float(np.linalg.norm(p[k + 1] - p[k]))
            segment = fcl.CollisionObject(
                fcl.Cylinder(radius, max(length, 1e-9)), _segment_transform(p[k], p[k + 1])
            )
            for name, obj in zip(self._names, self._objects, strict=True):
                d = fcl.distance(segment, obj, self._request, fcl.DistanceResult())
                if d < clearance[k]:
                    clearance[k], nearest[k] = d, name
        low = float(clearance.min()) if n else float("inf")
        return BodyCheck(
            segment_clearance=clearance,
            nearest_obstacle=tuple(nearest),
            min_clearance=low,
            collides=bool(low <= 0.0),
        )

    def check_body_base(self, backbone_base: ArrayLike, radius: float) -> BodyCheck:
        """:meth:`check_body` for a base-frame backbone."""
        return self.check_body(self.to_world(backbone_base), radius)
