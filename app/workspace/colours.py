"""The dexterity colour scale shared by the studio's point cloud, the PLY export and the key."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

SCALE_ANCHORS = np.array(
    [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]], dtype=float
)
"""Low (dark violet) to high (yellow) dexterity, a viridis-like ramp (RGB 0-255)."""


def scale_colours(values: ArrayLike, *, low: float, high: float) -> NDArray[np.uint8]:
    """RGB colours (K, 3) of ``values`` (K,) on the scale from ``low`` to ``high``."""
    v = np.asarray(values, dtype=float).reshape(-1)
    span = high - low
    t = np.clip((v - low) / span, 0.0, 1.0) if span > 0 else np.full(v.shape, 0.5)
    x = t * (len(SCALE_ANCHORS) - 1)
    i = np.minimum(np.floor(x).astype(int), len(SCALE_ANCHORS) - 2)
    f = (x - i)[:, None]
    rgb = SCALE_ANCHORS[i] * (1.0 - f) + SCALE_ANCHORS[i + 1] * f
    return np.round(rgb).astype(np.uint8)


def scale_key_image(*, width: int = 256, height: int = 16) -> NDArray[np.uint8]:
    """An image (height, width, 3) of the scale, low on the left."""
    row = scale_colours(np.linspace(0.0, 1.0, width), low=0.0, high=1.0)
    return np.repeat(row[None, :, :], height, axis=0)
