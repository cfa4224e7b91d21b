"""The reach heat map of a drawing plane: its reachable grid points as coloured squares.

Each reachable grid point of a :class:`core.paths.ReachableRegion` becomes a square of one grid
spacing on the plane; the squares are grouped into bins of their distance to the edge of reach
(:meth:`core.paths.ReachableRegion.edge_margin`), one mesh per bin, so the studio can draw each
bin in one colour with some transparency (strokes and trail stay visible from either side).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.paths import ReachableRegion

TRIANGLES = np.array([[0, 1, 2], [0, 2, 3]])
"""The two triangles of a square, by corner (counter-clockwise from (-u, -v))."""


@dataclass(frozen=True, eq=False)
class ReachMapBin:
    """The squares of one margin bin.

    Attributes:
        vertices: (4K, 3) square corners (base frame, m).
        faces: (2K, 3) triangles, two per square (indices into ``vertices``).
        margin: (low, high) distance to the edge of reach of this bin's points (m).
        level: Where the bin lies on the scale, 0 (at the edge) to 1 (deepest), for colouring.
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    margin: tuple[float, float]
    level: float


def reach_map_bins(
    region: ReachableRegion, *, bins: int = 8, depth: float = 0.0
) -> tuple[ReachMapBin, ...]:
    """The heat map of ``region`` as up to ``bins`` meshes (empty bins left out).

    Args:
        region: The plane's reachable region.
        bins: Number of equal margin intervals from the smallest to the largest margin.
        depth: Offset of the squares along -normal (m): behind what is drawn on the plane.

    Raises:
        InvalidInput: ``bins`` < 1.
    """
    if bins < 1:
        raise InvalidInput("bins", f"must be at least 1, got {bins}")
    margin = region.edge_margin()
    i, j = np.nonzero(region.reachable)
    if len(i) == 0:
        return ()
    values = margin[i, j]
    low, high = float(values.min()), float(values.max())
    span = high - low
    index = np.zeros(len(values), dtype=int)
    if span > 0:
        index = np.minimum(((values - low) / span * bins).astype(int), bins - 1)
    half = 0.5 * region.spacing
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    plane = region.plane
    out = []
    for b in range(bins):
        chosen = index == b
        if not chosen.any():
            continue
        centres = np.stack([region.u[j[chosen]], region.v[i[chosen]]], axis=1)
        uv = (centres[:, None, :] + corners[None, :, :]).reshape(-1, 2)
        vertices = plane.from_plane(uv) - depth * plane.normal
        first = 4 * np.arange(int(chosen.sum()))[:, None]
        faces = np.concatenate([first + TRIANGLES[0], first + TRIANGLES[1]]).astype(np.int64)
        level = (b + 0.5) / bins if span > 0 else 0.5
        out.append(
            ReachMapBin(
                vertices=vertices,
                faces=faces,
                margin=(float(values[chosen].min()), float(values[chosen].max())),
                level=level,
            )
        )
    return tuple(out)
