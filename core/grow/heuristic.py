"""Heuristic grow-to-shape: arc interpolation across path-segment boundaries (paper A2).

A module lying inside one desired arc takes that arc's curvature and direction. A module that
straddles the boundary between arcs i and i+1 interpolates them linearly, weighted by the share
w of its length still in arc i (paper A2.3, A2.4):

    phi = w Phi_i + (1 - w) Phi_{i+1},      kappa = w K_i + (1 - w) K_{i+1},

and, when |Phi_i - Phi_{i+1}| > pi/2, with arc i written as the same bend the other way,
(-K_i, Phi_i + pi) (paper A2.1, A2.2, "the pi flip"): the curvature passes through zero instead
of swinging the bending plane round.

Two deliberate refinements of the printed formulas, both identical to them for the paper's
cases (Phi in [0, pi]): the direction difference is compared and interpolated on the circle
(Phi_{i+1} is taken within pi of Phi_i), so 170 deg and -170 deg are 20 deg apart; and a
straight arc (K = 0) has no direction of its own, so it takes its neighbour's. A module longer
than an arc (straddling three or more) averages the curvature vectors weighted by overlap.
"""

from __future__ import annotations

import bisect
import math

import numpy as np
from numpy.typing import NDArray

from core.grow.arc_path import STRAIGHT_CURVATURE, ArcPath

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Angle wrapped into (-pi, pi] (rad)."""
    return math.pi - math.fmod(math.fmod(math.pi - angle, _TWO_PI) + _TWO_PI, _TWO_PI)


def interpolate_arcs(
    weight: float, K_i: float, Phi_i: float, K_next: float, Phi_next: float
) -> tuple[float, float]:
    """(kappa, phi) of a module with share ``weight`` in arc i and the rest in arc i+1.

    kappa may come out negative (a bend towards phi + pi), exactly as in paper A2.2.
    """
    if K_i <= STRAIGHT_CURVATURE:
        Phi_i = Phi_next
    if K_next <= STRAIGHT_CURVATURE:
        Phi_next = Phi_i
    if abs(wrap_angle(Phi_i - Phi_next)) > math.pi / 2.0:
        K_i, Phi_i = -K_i, Phi_i + math.pi
    Phi_next = Phi_i + wrap_angle(Phi_next - Phi_i)
    phi = weight * Phi_i + (1.0 - weight) * Phi_next
    kappa = weight * K_i + (1.0 - weight) * K_next
    return kappa, phi


def heuristic_arcs(
    path: ArcPath, stage: float, lengths: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Module arcs (N, 3) [S (m), theta >= 0 (rad), phi in (-pi, pi] (rad)] for one step.

    Args:
        path: The desired path.
        stage: Base stage insertion d (m): module 1 starts at path arc length d.
        lengths: Module lengths at this step (N,) (m).
    """
    bounds = path.boundaries.tolist()
    K = path.curvatures.tolist()
    Phi = path.directions.tolist()
    last_segment = len(K) - 1
    out = np.empty((lengths.size, 3))
    b = float(stage)
    for m, length in enumerate(lengths.tolist()):
        a, b = b, b + length
        first = min(max(bisect.bisect_right(bounds, a) - 1, 0), last_segment)
        last = min(max(bisect.bisect_left(bounds, b) - 1, 0), last_segment)
        if last <= first:
            kappa, phi = K[first], Phi[first]
        elif last == first + 1:
            w = (bounds[last] - a) / (b - a)
            kappa, phi = interpolate_arcs(w, K[first], Phi[first], K[last], Phi[last])
        else:
            x = y = 0.0
            for i in range(first, last + 1):
                overlap = min(bounds[i + 1], b) - max(bounds[i], a)
                x += overlap * K[i] * math.cos(Phi[i])
                y += overlap * K[i] * math.sin(Phi[i])
            kappa, phi = math.hypot(x, y) / (b - a), math.atan2(y, x)
        theta = kappa * length
        if theta < 0.0:
            theta, phi = -theta, phi + math.pi
        out[m] = (length, theta, wrap_angle(phi) if theta > 0.0 else 0.0)
    return out
