"""Voxels of a point set: which cubes of a fixed grid hold reachable tips, how many, their best
dexterity, and which of them form the outer shell (for display)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.robot import Robot

MIN_VOXEL_SIZE = 0.002
"""Smallest voxel edge (m)."""


@dataclass(frozen=True)
class VoxelGrid:
    """A cubic grid in the base frame.

    Attributes:
        origin: Corner of voxel (0, 0, 0) (3,) (m), as a tuple.
        voxel_size: Edge of one voxel (m).
        shape: Voxels along x, y, z.
    """

    origin: tuple[float, float, float]
    voxel_size: float
    shape: tuple[int, int, int]

    @classmethod
    def for_robot(cls, robot: Robot, *, voxel_size: float) -> VoxelGrid:
        """The grid covering every tip the arm can reach: the cube [-L, L]^3, L its length."""
        size = float(voxel_size)
        reach = robot.max_reach
        if not (math.isfinite(size) and MIN_VOXEL_SIZE <= size <= reach):
            raise InvalidInput(
                "voxel_size", f"must be in [{MIN_VOXEL_SIZE}, {reach:.3g}] m, got {voxel_size!r}"
            )
        n = math.ceil(2.0 * reach / size) + 1
        if n**3 > 2**62:
            raise InvalidInput("voxel_size", f"{size} m makes too many voxels")
        half = 0.5 * n * size
        return cls(origin=(-half, -half, -half), voxel_size=size, shape=(n, n, n))

    def ijk(self, points: ArrayLike) -> NDArray[np.int64]:
        """Voxel indices (K, 3) of base-frame points (K, 3) (m), clipped into the grid."""
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInput("points", f"expected shape (K, 3), got {p.shape}")
        ijk = np.floor((p - np.asarray(self.origin)) / self.voxel_size).astype(np.int64)
        return np.clip(ijk, 0, np.asarray(self.shape) - 1)

    def flat(self, ijk: NDArray[np.int64]) -> NDArray[np.int64]:
        """Flat voxel numbers (K,) of indices (K, 3)."""
        return np.asarray(np.ravel_multi_index(tuple(ijk.T), self.shape), dtype=np.int64)

    def unflat(self, flat: NDArray[np.int64]) -> NDArray[np.int64]:
        """Indices (K, 3) of flat voxel numbers (K,)."""
        return np.stack(np.unravel_index(flat, self.shape), axis=1).astype(np.int64)

    def centres(self, ijk: NDArray[np.int64]) -> NDArray[np.float64]:
        """Centres (K, 3) (m) of voxels (K, 3)."""
        return np.asarray(self.origin, dtype=np.float64) + (ijk + 0.5) * float(self.voxel_size)


@dataclass(frozen=True, eq=False)
class VoxelTally:
    """Occupied voxels of a grid: mergeable partial results (one per chunk of samples).

    Attributes:
        grid: The grid.
        flat: (K,) sorted, unique flat voxel numbers.
        count: (K,) points in each voxel.
        dexterity: (K,) largest dexterity of a point in each voxel (m/m).
    """

    grid: VoxelGrid
    flat: NDArray[np.int64]
    count: NDArray[np.int64]
    dexterity: NDArray[np.float64]

    @classmethod
    def of_points(cls, grid: VoxelGrid, points: ArrayLike, dexterity: ArrayLike) -> VoxelTally:
        """Tally points (K, 3) (m) with their dexterity (K,) into ``grid``."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        d = np.asarray(dexterity, dtype=float).reshape(-1)
        if d.shape[0] != p.shape[0]:
            raise InvalidInput("dexterity", f"expected {p.shape[0]} values, got {d.shape[0]}")
        return cls._reduce(grid, grid.flat(grid.ijk(p)), np.ones(len(d), np.int64), d)

    @classmethod
    def merged(cls, grid: VoxelGrid, tallies: Sequence[VoxelTally]) -> VoxelTally:
        """One tally of several on ``grid`` (counts add, dexterity takes the largest)."""
        if any(t.grid != grid for t in tallies):
            raise InvalidInput("tallies", "all tallies must be on the same grid")
        if not tallies:
            return cls._reduce(grid, np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
        return cls._reduce(
            grid,
            np.concatenate([t.flat for t in tallies]),
            np.concatenate([t.count for t in tallies]),
            np.concatenate([t.dexterity for t in tallies]),
        )

    @classmethod
    def _reduce(
        cls,
        grid: VoxelGrid,
        flat: NDArray[np.int64],
        count: NDArray[np.int64],
        dexterity: NDArray[np.float64],
    ) -> VoxelTally:
        keys, inverse = np.unique(flat, return_inverse=True)
        total = np.zeros(keys.size, np.int64)
        np.add.at(total, inverse, count)
        best = np.full(keys.size, -np.inf)
        np.maximum.at(best, inverse, dexterity)
        return cls(grid=grid, flat=keys.astype(np.int64), count=total, dexterity=best)

    def voxels(self) -> Voxels:
        """The occupied voxels with their centres and shell flags."""
        ijk = self.grid.unflat(self.flat)
        return Voxels(
            centres=self.grid.centres(ijk),
            count=self.count,
            dexterity=self.dexterity,
            shell=shell_mask(ijk),
            voxel_size=self.grid.voxel_size,
        )


@dataclass(frozen=True, eq=False)
class Voxels:
    """Occupied voxels (base frame).

    Attributes:
        centres: (K, 3) voxel centres (m).
        count: (K,) points per voxel.
        dexterity: (K,) best dexterity per voxel (m/m).
        shell: (K,) True for voxels with an empty face neighbour (the outer surface and the
            walls of any hollow).
        voxel_size: Voxel edge (m).
    """

    centres: NDArray[np.float64]
    count: NDArray[np.int64]
    dexterity: NDArray[np.float64]
    shell: NDArray[np.bool_]
    voxel_size: float

    @property
    def volume(self) -> float:
        """Volume of the occupied voxels (m³)."""
        return float(len(self.count) * self.voxel_size**3)


def shell_mask(ijk: ArrayLike) -> NDArray[np.bool_]:
    """Which voxels (K, 3) of a set have at least one of their six face neighbours empty."""
    idx = np.asarray(ijk, dtype=np.int64)
    if idx.ndim != 2 or idx.shape[1] != 3:
        raise InvalidInput("ijk", f"expected shape (K, 3), got {idx.shape}")
    if idx.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    local = idx - idx.min(axis=0) + 1
    occupied = np.zeros(tuple(local.max(axis=0) + 2), dtype=bool)
    occupied[tuple(local.T)] = True
    i, j, k = local.T
    inner = np.ones(len(local), dtype=bool)
    for di, dj, dk in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)):
        inner &= occupied[i + di, j + dj, k + dk]
    return ~inner
