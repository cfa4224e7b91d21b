"""Points drawn see-through: viser's point clouds are opaque, so each point becomes a small
octahedron of one translucent mesh (one colour per mesh)."""

from __future__ import annotations

import numpy as np
import viser
from numpy.typing import ArrayLike, NDArray

_CORNERS = np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float
)
_FACES = np.array(
    [[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]]
)


def octahedra(points: ArrayLike, radius: float) -> tuple[NDArray[np.float32], NDArray[np.int32]]:
    """Vertices (6K, 3) and triangles (8K, 3) of octahedra of ``radius`` at points (K, 3)."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    vertices = (p[:, None, :] + radius * _CORNERS[None]).reshape(-1, 3)
    faces = (_FACES[None] + 6 * np.arange(len(p))[:, None, None]).reshape(-1, 3)
    return vertices.astype(np.float32), faces.astype(np.int32)


def add_translucent_points(
    scene: viser.SceneApi,
    name: str,
    points: ArrayLike,
    colour: tuple[int, int, int],
    *,
    radius: float,
    opacity: float,
    visible: bool = True,
) -> viser.MeshHandle:
    """One see-through mesh of octahedra at ``points`` (K >= 1, 3), in the parent's frame."""
    vertices, faces = octahedra(points, radius)
    return scene.add_mesh_simple(
        name,
        vertices,
        faces,
        color=colour,
        opacity=opacity,
        flat_shading=True,
        side="double",
        cast_shadow=False,
        receive_shadow=False,
        visible=visible,
    )
