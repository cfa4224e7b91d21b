"""Dexterity of a configuration: the smallest singular value of the position Jacobian.

sigma_min(J_v) (J_v = d(tip position)/d(tendon extensions), 3 x 3N) is how far the tip moves, in
its least mobile direction, per metre of tendon change (m/m). It is zero at a singularity (e.g.
a fully compressed or fully extended arm cannot move along its axis one way) and largest where
the tip moves freely in every direction.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput

DEXTERITY_UNITS = "m/m"
"""Units of the dexterity measure: metres of tip motion per metre of tendon change."""


def smallest_singular_values(gram: NDArray[np.float64]) -> NDArray[np.float64]:
    """sigma_min of J_v from the Gram matrices J_v J_v^T, given as their 6 upper entries.

    Args:
        gram: (K, 6) entries [g00, g01, g02, g11, g12, g22] of the symmetric 3x3 J_v J_v^T.

    Returns:
        (K,) smallest singular values of J_v (m/m), >= 0.
    """
    g = np.asarray(gram, dtype=float)
    if g.ndim != 2 or g.shape[1] != 6:
        raise InvalidInput("gram", f"expected shape (K, 6), got {g.shape}")
    return np.sqrt(np.maximum(_smallest_eigenvalues(g.T), 0.0))


def _smallest_eigenvalues(g: NDArray[np.float64]) -> NDArray[np.float64]:
    """Smallest eigenvalue of symmetric 3x3 matrices, closed form (trigonometric solution of
    the characteristic cubic); ``g`` is (6, K) upper entries. ~10x faster than eigvalsh."""
    a00, a01, a02, a11, a12, a22 = g
    q = (a00 + a11 + a22) / 3.0
    off = a01**2 + a02**2 + a12**2
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt((b00**2 + b11**2 + b22**2 + 2.0 * off) / 6.0)
    safe = np.where(p > 0.0, p, 1.0)
    det = b00 * (b11 * b22 - a12**2) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02)
    r = np.clip(det / (2.0 * safe**3), -1.0, 1.0)
    phi = np.arccos(r) / 3.0
    return np.where(p > 0.0, q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0), q)
