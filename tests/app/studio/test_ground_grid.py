"""The studio's ground grid: cell lines every cell, bolder section lines, none drawn twice."""

from __future__ import annotations

import numpy as np

from app.studio.ground_grid import grid_lines


def _offsets(segments: np.ndarray) -> tuple[list[float], list[float]]:
    """x of the lines along y, y of the lines along x (m)."""
    along_y = segments[np.isclose(segments[:, 0, 0], segments[:, 1, 0])]
    along_x = segments[np.isclose(segments[:, 0, 1], segments[:, 1, 1])]
    return sorted(along_y[:, 0, 0].round(6)), sorted(along_x[:, 0, 1].round(6))


def test_cells_and_sections_tile_the_ground_without_doubling() -> None:
    cells = grid_lines(width=1.6, spacing=0.05, skip_every=5)
    sections = grid_lines(width=1.6, spacing=0.25)
    assert np.all(cells[..., 2] == 0.0) and np.all(sections[..., 2] == 0.0)  # on the ground
    assert np.abs(cells[..., :2]).max() <= 0.8 + 1e-12  # within the square
    cell_x, cell_y = _offsets(cells)
    section_x, section_y = _offsets(sections)
    assert cell_x == cell_y and section_x == section_y
    assert section_x == [-0.75, -0.5, -0.25, 0.0, 0.25, 0.5, 0.75]
    every = sorted(cell_x + section_x)
    np.testing.assert_allclose(np.diff(every), 0.05, atol=1e-9)  # one line every cell
    assert not set(cell_x) & set(section_x)  # a section line is not drawn under a cell line
    assert every[0] == -0.8 and every[-1] == 0.8
