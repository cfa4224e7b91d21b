"""Selective optimization grow-to-shape: which modules the optimizer may move at a step.

The paper's observation: only a module that straddles the boundary between two desired arcs
needs optimizing; a module inside one arc simply takes that arc (the heuristic). Steps with no
straddling module cost no optimization at all, which is where the speed comes from; with
modules longer than the arcs nearly every step straddles and this becomes full optimization.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.grow.arc_path import ArcPath


def straddling_modules(
    path: ArcPath, stage: float, lengths: NDArray[np.float64], *, tolerance: float = 1e-9
) -> NDArray[np.bool_]:
    """Which modules straddle a boundary between two desired arcs, shape (N,).

    Args:
        path: The desired path.
        stage: Stage insertion d (m): module 1 starts at path arc length d.
        lengths: Module lengths at this step (N,) (m).
        tolerance: A boundary within this of a module end does not count (m).
    """
    inner = path.boundaries[1:-1]
    ends = stage + np.cumsum(lengths)
    starts = ends - lengths
    inside = (inner[None, :] > starts[:, None] + tolerance) & (
        inner[None, :] < ends[:, None] - tolerance
    )
    return np.asarray(inside.any(axis=1), dtype=bool)


def optimized_modules(
    path: ArcPath, stage: float, lengths: NDArray[np.float64], *, selective: bool
) -> NDArray[np.bool_]:
    """Modules the optimizer moves: all ("full") or only the straddling ones ("selective")."""
    if not selective:
        return np.ones(lengths.size, dtype=bool)
    return straddling_modules(path, stage, lengths)
