"""Desired arcs as JSON: [{"length": S, "curvature": K, "direction": Phi}, ...] (m, 1/m, rad)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from core.grow import ArcPath


def path_from_arcs(arcs: Sequence[Mapping[str, float]]) -> ArcPath:
    """ArcPath from [{"length": S, "curvature": K, "direction": Phi}, ...] (m, 1/m, rad)."""
    return ArcPath.from_rows(
        np.array([[a["length"], a["curvature"], a.get("direction", 0.0)] for a in arcs], float)
    )


def path_to_arcs(path: ArcPath) -> list[dict[str, float]]:
    """Inverse of :func:`path_from_arcs`."""
    return [{"length": S, "curvature": K, "direction": P} for S, K, P in path.rows().tolist()]
