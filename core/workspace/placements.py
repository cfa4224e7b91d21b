"""Where a path can be put so that the arm reaches all of it: the placements of a path in a
reachable voxel set (an erosion of the set by the path's points).

A placement is a translation ``t`` (base frame, m) of the whole path such that every point
``p_i + t`` falls in a reachable voxel. Translations are taken on the voxel lattice: the path's
first point goes to a voxel centre, so the other points land at fixed voxel offsets from it
(the path rasterised as a structuring element) and the placements are the anchor voxels whose
shifted offsets are all reachable: the reachable set intersected with its shifted copies.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.workspace.voxels import VoxelGrid

MAX_PATH_POINTS = 5_000
"""Most points of one path."""


@dataclass(frozen=True, eq=False)
class PathPlacements:
    """The placements of a path in a reachable voxel set (base frame).

    Attributes:
        translations: (K, 3) translations of the path (m): every ``path + t`` lies in
            reachable voxels.
        offsets: (D, 3) distinct voxel offsets of the path's points from its first point.
        voxel_size: Voxel edge (m).
    """

    translations: NDArray[np.float64]
    offsets: NDArray[np.int64]
    voxel_size: float


def check_path(path: ArrayLike, *, field: str = "path") -> NDArray[np.float64]:
    """``path`` as a (P, 3) float array, 1 <= P <= :data:`MAX_PATH_POINTS`, all finite."""
    p = np.asarray(path, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise InvalidInput(field, f"expected a list of [x, y, z] points, got shape {p.shape}")
    if not 1 <= p.shape[0] <= MAX_PATH_POINTS:
        raise InvalidInput(field, f"must have 1 to {MAX_PATH_POINTS} points, got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise InvalidInput(field, "values must be finite (got NaN or inf)")
    return p


def path_placements(
    grid: VoxelGrid, reachable: ArrayLike, path: ArrayLike, *, field: str = "path"
) -> PathPlacements:
    """Translations of ``path`` that keep every point in a reachable voxel.

    Args:
        grid: The voxel grid of ``reachable``.
        reachable: (K,) flat voxel numbers of the reachable voxels (e.g. ``VoxelTally.flat``).
        path: (P, 3) path points (m, base frame).
        field: Name of the path in errors.

    Returns:
        The placements; a single-point path's are the reachable voxels themselves (each centre
        minus the point), a path wider than the reachable set has none.
    """
    p = check_path(path, field=field)
    size = float(grid.voxel_size)
    offsets = np.unique(np.floor(0.5 + (p - p[0]) / size).astype(np.int64), axis=0)
    flat = np.unique(np.asarray(reachable, dtype=np.int64).reshape(-1))
    shape = np.asarray(grid.shape)
    # Anchors are reachable voxels (offset 0 is the first point); each offset keeps those whose
    # shifted voxel is reachable too. Farthest offsets first: they drop the most anchors, so
    # the cost is about (reachable voxels) x (a few offsets), never a dense grid per offset.
    order = np.argsort(-np.abs(offsets).sum(axis=1), kind="stable")
    anchors = grid.unflat(flat)
    for d in offsets[order]:
        if not len(anchors):
            break
        shifted = anchors + d
        inside = np.all((shifted >= 0) & (shifted < shape), axis=1)
        keys = np.ravel_multi_index(tuple(shifted[inside].T), grid.shape)
        at = np.minimum(np.searchsorted(flat, keys), len(flat) - 1)
        keep = np.zeros(len(anchors), dtype=bool)
        keep[inside] = flat[at] == keys
        anchors = anchors[keep]
    return PathPlacements(
        translations=grid.centres(anchors) - p[0] if len(anchors) else np.zeros((0, 3)),
        offsets=offsets,
        voxel_size=size,
    )
