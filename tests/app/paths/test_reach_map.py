"""The reach heat map's squares, binned by distance to the edge of reach."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from app.paths.reach_map import reach_map_bins
from core import Robot
from core.errors import InvalidInput
from core.paths import ReachableRegion, default_drawing_plane, reachable_region

pytestmark = pytest.mark.processes


@pytest.fixture(scope="module")
def region(robot: Robot) -> ReachableRegion:
    return reachable_region(robot, default_drawing_plane(robot))


def test_every_reachable_point_is_one_square_in_the_bin_of_its_margin(
    region: ReachableRegion,
) -> None:
    bins = reach_map_bins(region, bins=5, depth=0.004)
    assert 1 < len(bins) <= 5
    margin = region.edge_margin()[region.reachable]
    assert sum(len(b.vertices) for b in bins) == 4 * len(margin)
    for part in bins:
        assert part.faces.min() == 0 and part.faces.max() == len(part.vertices) - 1
        squares = part.vertices.reshape(-1, 4, 3)
        sides = np.linalg.norm(squares[:, 1] - squares[:, 0], axis=1)
        np.testing.assert_allclose(sides, region.spacing)
        np.testing.assert_allclose(region.plane.distance(part.vertices), -0.004, atol=1e-12)
    assert [b.level for b in bins] == sorted(b.level for b in bins)
    assert bins[0].margin[0] == margin.min() and bins[-1].margin[1] == margin.max()


def test_no_reachable_point_gives_no_bins_and_bad_bins_are_refused(
    region: ReachableRegion,
) -> None:
    empty = dataclasses.replace(region, reachable=np.zeros_like(region.reachable))
    assert reach_map_bins(empty) == ()
    with pytest.raises(InvalidInput) as error:
        reach_map_bins(region, bins=0)
    assert error.value.field == "bins"
