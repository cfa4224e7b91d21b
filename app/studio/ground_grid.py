"""The studio's ground: a square grid of cell and section lines on the z = 0 plane.

Drawn as line segments rather than viser's shaded grid plane: the shaded plane runs a fragment
shader (grid lines, fade, shadow sampling) over every pixel of the ground, which is most of
the view, and in a software-rendered browser that alone slows the first paint and every frame
after it; lines only cost the pixels they cover.
"""

from __future__ import annotations

import numpy as np
import viser
from numpy.typing import NDArray

CELL_COLOUR = (200, 200, 200)
SECTION_COLOUR = (140, 140, 140)


def grid_lines(*, width: float, spacing: float, skip_every: int = 0) -> NDArray[np.float64]:
    """Segments (S, 2, 3) (m) of a square grid of side ``width`` centred on the origin, z = 0.

    Lines are ``spacing`` apart in x and in y; with ``skip_every`` = k > 0 every k-th line
    (counting from the centre) is left out (where the section lines go).
    """
    half = 0.5 * width
    n = int(np.floor(half / spacing + 1e-9))
    offsets = spacing * np.arange(-n, n + 1)
    if skip_every > 0:
        offsets = offsets[np.arange(-n, n + 1) % skip_every != 0]
    segments = []
    for c in offsets:
        segments.append([[c, -half, 0.0], [c, half, 0.0]])  # along y at x = c
        segments.append([[-half, c, 0.0], [half, c, 0.0]])  # along x at y = c
    return np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)


def add_ground_grid(
    scene: viser.SceneApi,
    name: str,
    *,
    width: float,
    cell_size: float,
    section_size: float,
) -> tuple[viser.LineSegmentsHandle, viser.LineSegmentsHandle]:
    """Add the ground grid under ``name``: thin cell lines and bolder section lines (world, m).

    Args:
        scene: Where to add it.
        name: Scene node name, e.g. "/ground".
        width: Side of the square (m).
        cell_size: Spacing of the cell lines (m).
        section_size: Spacing of the section lines (m), a multiple of ``cell_size``.
    """
    every = max(1, round(section_size / cell_size))
    cells = grid_lines(width=width, spacing=cell_size, skip_every=every)
    sections = grid_lines(width=width, spacing=section_size)
    return (
        scene.add_line_segments(
            f"{name}/cells", cells, CELL_COLOUR, thickness=1.0, thickness_units="screen"
        ),
        scene.add_line_segments(
            f"{name}/sections", sections, SECTION_COLOUR, thickness=1.5, thickness_units="screen"
        ),
    )
