"""Frame a scene for the camera: the arm's workspace and the goal in view, not behind a wall.

The points that matter (the arm from its base to full reach, the base stage's travel, the goal)
are framed from the candidate direction whose sight lines to them cross the fewest obstacles;
ties keep the earlier candidate (the first is the studio's usual oblique view). The distance
fits their bounding sphere into the field of view.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Clearance = Callable[[NDArray[np.float64]], NDArray[np.float64]]
"""Signed distance (M,) of world points (M, 3) to the nearest obstacle (m); < 0 inside."""

VIEW_DIRECTIONS: tuple[tuple[float, float, float], ...] = (
    (-0.40, -0.70, 0.30),  # the studio's oblique view from the base's side
    (0.10, -1.00, 0.35),  # from the side, along a wall across the arm: both sides in view
    (0.25, -1.00, 0.50),
    (0.10, -0.30, 1.00),  # from above (a maze seen from the top)
    (0.40, -0.70, 0.30),
    (-0.40, 0.70, 0.30),
)
"""Candidate directions from the framed centre towards the camera (world; normalized here)."""

MIN_STEP = 0.002
"""Shortest step of the sight-line march (m): walls thinner than this may be missed."""
MAX_STEPS = 400
"""Most steps of the sight-line march (a line still marching then counts as seen)."""


def hidden_points(
    camera: NDArray[np.float64], points: NDArray[np.float64], clearance: Clearance
) -> NDArray[np.bool_]:
    """Which of ``points`` (K, 3) an obstacle hides from ``camera`` (3,) (world, m).

    Marches along each sight line by the clearance to the nearest obstacle (sphere tracing),
    so thin walls are not stepped over; stops 1 cm short of the point.
    """
    offsets = points - camera
    lengths = np.linalg.norm(offsets, axis=1)
    units = offsets / np.maximum(lengths, 1e-12)[:, None]
    t = np.zeros(len(points))
    hidden = np.zeros(len(points), dtype=bool)
    active = lengths > 0.01
    for _ in range(MAX_STEPS):
        if not active.any():
            break
        index = np.flatnonzero(active)
        c = clearance(camera + t[index, None] * units[index])
        hidden[index[c < 0.0]] = True
        t[index] += np.maximum(c, MIN_STEP)
        active[index] = (c >= 0.0) & (t[index] < lengths[index] - 0.01)
    return hidden


def frame_points(
    points: ArrayLike,
    *,
    clearance: Clearance | None,
    fov: float = np.radians(50.0),
    directions: Sequence[Sequence[float]] = VIEW_DIRECTIONS,
    margin: float = 1.15,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Camera ``(position, look_at)`` (world, m) that shows ``points`` (K, 3) (world, m).

    Args:
        points: What must be in view.
        clearance: The scene's obstacles (None: nothing hides anything).
        fov: The camera's vertical field of view (rad).
        directions: Candidate view directions, best first.
        margin: Extra distance factor around the bounding sphere.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre = 0.5 * (lo + hi)
    radius = max(float(np.linalg.norm(hi - lo)) / 2.0, 0.05)
    distance = margin * radius / np.sin(fov / 2.0)
    best: tuple[int, NDArray[np.float64]] | None = None
    for d in directions:
        unit = np.asarray(d, dtype=float) / np.linalg.norm(d)
        position = centre + distance * unit
        if clearance is None:
            return position, centre
        hidden = int(np.count_nonzero(hidden_points(position, p, clearance)))
        if best is None or hidden < best[0]:
            best = (hidden, position)
        if hidden == 0:
            break
    assert best is not None
    return best[1], centre
