"""Voxels: tallies merge like one tally of all points, and the shell is the outer layer."""

from __future__ import annotations

import numpy as np

from core import Robot
from core.workspace import VoxelGrid, VoxelTally, shell_mask


def test_merged_tallies_equal_one_tally_of_all_points() -> None:
    grid = VoxelGrid.for_robot(Robot(), voxel_size=0.02)
    rng = np.random.default_rng(0)
    points = rng.uniform(-0.2, 0.2, (3000, 3))
    dexterity = rng.uniform(0.5, 2.0, 3000)
    whole = VoxelTally.of_points(grid, points, dexterity)
    parts = [VoxelTally.of_points(grid, points[i::3], dexterity[i::3]) for i in range(3)]
    merged = VoxelTally.merged(grid, parts)
    assert np.array_equal(whole.flat, merged.flat)
    assert np.array_equal(whole.count, merged.count) and whole.count.sum() == 3000
    assert np.array_equal(whole.dexterity, merged.dexterity)
    voxels = merged.voxels()
    # Every point lies in the voxel whose centre is within half an edge of it.
    ijk = grid.ijk(points[:1])
    assert np.all(np.abs(grid.centres(ijk)[0] - points[0]) <= 0.01 + 1e-12)
    assert voxels.volume == len(voxels.count) * 0.02**3


def test_the_shell_of_a_solid_cube_is_its_surface() -> None:
    ijk = np.stack(np.meshgrid(*[np.arange(5)] * 3, indexing="ij"), -1).reshape(-1, 3)
    shell = shell_mask(ijk)
    assert shell.sum() == 5**3 - 3**3
    inner = np.all((ijk >= 1) & (ijk <= 3), axis=1)
    assert not shell[inner].any()
