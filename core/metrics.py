"""Trajectory quality metrics (paper Fig. 4C/D)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from core.errors import InvalidInput


def smoothness(tendons: ArrayLike, *, initial: ArrayLike | None = None) -> float:
    """Sum over steps of all |tendon change| (m) — the paper's smoothness metric (lower is
    smoother).

    Args:
        tendons: Tendon extensions per step, shape (K, N, 3) or (K, 3N) (m).
        initial: Tendons before the first step, (N, 3) or (3N,); counted when given.
    """
    q = np.asarray(tendons, dtype=float)
    if q.ndim < 2:
        raise InvalidInput("tendons", f"expected shape (K, N, 3) or (K, 3N), got {q.shape}")
    q = q.reshape(q.shape[0], -1)
    if initial is not None:
        q = np.vstack([np.asarray(initial, dtype=float).reshape(1, -1), q])
    return float(np.abs(np.diff(q, axis=0)).sum())
