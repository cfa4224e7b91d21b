"""The LED canvas: the rectangle of a drawing plane that a drawing page's canvas maps onto.

A scene's canvas (``led_canvas``) is the canvas itself; without one, the canvas is the largest
reachable rectangle of the plane in front of the arm, less a margin. The studio and ``/draw``
use the same :class:`DrawingCanvas`, so the page's edges land on the canvas's edges.

Page points are fractions of the page's canvas: x from the left edge (0) to the right edge
(1), y from the top edge (0) to the bottom edge (1). On the plane (see
:class:`core.paths.DrawingPlane`), ``u = u0 + x (u1 - u0)`` and ``v = v1 - y (v1 - v0)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.paths import DrawingPlane, ReachableRegion

CANVAS_MARGIN = 0.05
"""Share of the reachable rectangle left free on each side (a plane without a scene canvas)."""

REACH_CELL = 0.01
"""Side of the squares the drawing page shades by reach (m)."""
MAX_REACH_CELLS = 120
"""Most reach squares along a canvas side."""

Area = tuple[float, float, float, float]
"""(u0, u1, v0, v1) (m): a rectangle in plane coordinates."""


def metres(width: float, height: float) -> str:
    """``"0.30 × 0.30 m"``: a size (m) as the studio and the drawing page label it."""
    return f"{width:.2f} × {height:.2f} m"


@dataclass(frozen=True, eq=False)
class DrawingCanvas:
    """A rectangle of a drawing plane (robot base frame).

    Attributes:
        plane: The drawing plane.
        area: (u0, u1, v0, v1) (m) in plane coordinates, u0 < u1 and v0 < v1.
        label: What the studio calls it, e.g. "LED canvas 0.30 × 0.30 m".
        scene: The scene whose canvas it is; None for the plane in front of the arm.
    """

    plane: DrawingPlane
    area: Area
    label: str
    scene: str | None = None

    def __post_init__(self) -> None:
        u0, u1, v0, v1 = (float(x) for x in self.area)
        if not (np.isfinite([u0, u1, v0, v1]).all() and u0 < u1 and v0 < v1):
            raise InvalidInput("area", f"expected u0 < u1 and v0 < v1 (m), got {self.area}")
        object.__setattr__(self, "area", (u0, u1, v0, v1))

    @property
    def width(self) -> float:
        """Extent along the plane's right (u) (m)."""
        return self.area[1] - self.area[0]

    @property
    def height(self) -> float:
        """Extent along the plane's up (v) (m)."""
        return self.area[3] - self.area[2]

    @property
    def aspect(self) -> float:
        """Width / height."""
        return self.width / self.height

    def fitted(self, aspect: float | None) -> Area:
        """The largest centred part of :attr:`area` of width / height ``aspect`` (None: all)."""
        return _centred(self.area, self.width, self.height, aspect)

    def place(
        self, strokes: list[ArrayLike], *, aspect: float | None = None
    ) -> tuple[NDArray[np.float64], ...]:
        """Page strokes (fractions (K_i, 2), see the module) as base-frame points (K_i, 3) (m)
        on the canvas (its centred part of width / height ``aspect``, if given)."""
        u0, u1, v0, v1 = self.fitted(aspect)
        placed = []
        for stroke in strokes:
            s = np.asarray(stroke, dtype=float).reshape(-1, 2)
            uv = np.column_stack([u0 + s[:, 0] * (u1 - u0), v1 - s[:, 1] * (v1 - v0)])
            placed.append(self.plane.from_plane(uv))
        return tuple(placed)

    def reach(self, region: ReachableRegion, *, cell: float = REACH_CELL) -> dict[str, Any]:
        """Which parts of the canvas the LED reaches (``region``, on the same plane): a grid
        of about ``cell`` (m) squares, ``rows`` lists from the top edge down, each from the
        left edge, true where the square's centre is inside the reachable region."""
        columns = int(np.clip(round(self.width / cell), 1, MAX_REACH_CELLS))
        rows = int(np.clip(round(self.height / cell), 1, MAX_REACH_CELLS))
        x = (np.arange(columns) + 0.5) / columns
        y = (np.arange(rows) + 0.5) / rows
        X, Y = np.meshgrid(x, y)
        u0, v1 = self.area[0], self.area[3]
        uv = np.column_stack([u0 + X.ravel() * self.width, v1 - Y.ravel() * self.height])
        inside = region.contains(self.plane.from_plane(uv)).reshape(rows, columns)
        return {"columns": columns, "rows": rows, "reachable": inside.tolist()}

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types (the ``GET /api/v1/drawings/canvas`` answer, less ``studio``)."""
        return {
            "aspect": self.aspect,
            "width": self.width,
            "height": self.height,
            "area": list(self.area),
            "plane": {
                "origin": self.plane.origin.tolist(),
                "normal": self.plane.normal.tolist(),
                "up": self.plane.up.tolist(),
            },
            "label": self.label,
            "scene": self.scene,
        }


def scene_canvas(
    plane: DrawingPlane, half_size: tuple[float, float], *, scene: str
) -> DrawingCanvas:
    """A scene's canvas: the rectangle of half-extents ``half_size`` (u, v) (m) around the
    plane's origin (its centre)."""
    hu, hv = (float(h) for h in half_size)
    return DrawingCanvas(
        plane=plane,
        area=(-hu, hu, -hv, hv),
        label=f"LED canvas {metres(2 * hu, 2 * hv)}",
        scene=scene,
    )


def reachable_rectangle(region: ReachableRegion, aspect: float | None) -> Area:
    """The region's best rectangle for ``aspect`` (None: the largest), less
    :data:`CANVAS_MARGIN` on each side and shrunk to ``aspect`` (centred)."""
    best = region.best_rectangle(aspect=aspect)
    u0, u1, v0, v1 = best
    W, H = (u1 - u0) * (1 - 2 * CANVAS_MARGIN), (v1 - v0) * (1 - 2 * CANVAS_MARGIN)
    return _centred(best, W, H, aspect if H > 0 else None)


def _centred(area: Area, W: float, H: float, aspect: float | None) -> Area:
    """The largest rectangle within ``W`` x ``H`` (m) of width / height ``aspect`` (None:
    ``W`` x ``H`` itself), centred on ``area``'s centre."""
    if aspect is not None:
        if aspect < W / H:
            W = H * aspect
        else:
            H = W / aspect
    u0, u1, v0, v1 = area
    cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
    return cu - W / 2, cu + W / 2, cv - H / 2, cv + H / 2


def reachable_canvas(region: ReachableRegion, *, aspect: float | None = None) -> DrawingCanvas:
    """The canvas of a plane without a scene canvas: its reachable rectangle (less margin)."""
    area = reachable_rectangle(region, aspect)
    w, h = area[1] - area[0], area[3] - area[2]
    return DrawingCanvas(
        plane=region.plane,
        area=area,
        label=f"reachable rectangle {metres(w, h)} of the drawing plane",
    )
