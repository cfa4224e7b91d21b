"""Placements of a path: every placed point is in a reachable voxel, and nothing is missed."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core import Robot
from core.errors import InvalidInput
from core.workspace import (
    MAX_PATH_POINTS,
    VoxelGrid,
    VoxelTally,
    path_placements,
    sample_workspace,
)

VOXEL = 0.02


@pytest.fixture(scope="module")
def grid() -> VoxelGrid:
    return VoxelGrid.for_robot(Robot(), voxel_size=VOXEL)


@pytest.fixture(scope="module")
def reachable(grid: VoxelGrid) -> np.ndarray:
    found = sample_workspace(Robot(), samples=40_000, seed=3)
    return VoxelTally.of_points(grid, found.positions, found.dexterity).flat


def _all_reachable(grid: VoxelGrid, reachable: np.ndarray, points: np.ndarray) -> np.ndarray:
    """For points (..., P, 3): whether all P of each path lie in reachable voxels (...)."""
    flat = grid.flat(grid.ijk(points.reshape(-1, 3))).reshape(points.shape[:-1])
    return np.asarray(np.isin(flat, reachable).all(axis=-1))


def test_every_placed_path_point_is_in_a_reachable_voxel(
    grid: VoxelGrid, reachable: np.ndarray
) -> None:
    rng = np.random.default_rng(1)
    # A 6 cm "drawing": a square outline plus random points inside it, off the grid.
    corners = np.array([[0, 0, 0], [0.06, 0, 0], [0.06, 0.06, 0], [0, 0.06, 0], [0, 0, 0]])
    outline = np.concatenate([np.linspace(a, b, 10) for a, b in itertools.pairwise(corners)])
    path = np.concatenate([outline, rng.uniform(0, 0.06, (20, 3)) * [1, 1, 0]]) + 0.003
    placed = path_placements(grid, reachable, path)
    assert 0 < len(placed.translations) < len(reachable)
    translations = np.asarray(placed.translations)
    assert _all_reachable(grid, reachable, path + translations[:, None, :]).all()
    # And no placement is missed: an anchor voxel left out has a point outside.
    found = {tuple(np.round(t, 9)) for t in translations}
    anchors = grid.centres(grid.unflat(reachable))
    shifts = anchors - path[0]
    left_out = np.array([tuple(np.round(t, 9)) not in found for t in shifts])
    fits = _all_reachable(grid, reachable, path + shifts[:, None, :])
    assert not (left_out & fits).any(), shifts[left_out & fits][:5]


def test_a_single_point_path_gives_the_workspace_itself(
    grid: VoxelGrid, reachable: np.ndarray
) -> None:
    placed = path_placements(grid, reachable, [[0.0, 0.0, 0.0]])
    expected = grid.centres(grid.unflat(reachable))
    got = placed.translations[np.lexsort(placed.translations.T[::-1])]
    np.testing.assert_allclose(got, expected[np.lexsort(expected.T[::-1])], atol=1e-12)


def test_a_path_longer_than_the_workspace_has_no_placement(
    grid: VoxelGrid, reachable: np.ndarray
) -> None:
    reach = Robot().max_reach
    placed = path_placements(grid, reachable, [[-reach, 0, 0.2], [reach + 0.05, 0, 0.2]])
    assert placed.translations.shape == (0, 3)


@pytest.mark.parametrize(
    "path",
    [
        [[0.0, 0.0, float("nan")]],
        [[0.0, 0.0]],
        [],
        np.zeros((MAX_PATH_POINTS + 1, 3)),
    ],
)
def test_a_bad_path_is_refused_naming_it(grid: VoxelGrid, path: object) -> None:
    with pytest.raises(InvalidInput) as info:
        path_placements(grid, np.array([0]), path)  # type: ignore[arg-type]
    assert info.value.field == "path"
