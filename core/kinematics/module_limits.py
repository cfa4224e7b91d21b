"""What bend a module can physically make at a given length (tendon bounds, paper A1.3).

With l_j = e - r theta cos(phi - sigma_j) and 0 <= l_j <= E (e = S - L0, E = Lmax - L0), a
module of length S bending towards phi reaches at most

    theta_max = min_j ( e / (r c_j)  if c_j > 0,  (E - e) / (r |c_j|)  if c_j < 0 ),

c_j = cos(phi - sigma_j). A fully compressed (S = L0) or fully extended module is straight.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.kinematics.arcs import SIGMA
from core.robot import Robot

_SIGMA = tuple(float(x) for x in SIGMA)


def max_bend_angle(robot: Robot, lengths: ArrayLike, directions: ArrayLike) -> NDArray[np.float64]:
    """Largest in-bound bending angle per module (rad), shape (N,).

    Args:
        robot: The robot.
        lengths: Module arc lengths S (N,) (m); clipped into [L0, Lmax].
        directions: Bending directions phi (N,) (rad).
    """
    S = np.asarray(lengths, dtype=float)
    phi = np.asarray(directions, dtype=float)
    if S.shape != (robot.n_modules,) or phi.shape != (robot.n_modules,):
        raise InvalidInput(
            "lengths, directions",
            f"expected shape ({robot.n_modules},), got {S.shape}, {phi.shape}",
        )
    E = robot.tendon_upper[:, 0]
    e = np.clip(S - robot.min_lengths, 0.0, E)
    r = robot.radii
    c = np.cos(phi[:, None] - SIGMA[None, :])
    rr = r[:, None]
    stretch = np.where(c > 1e-12, e[:, None] / (rr * np.maximum(c, 1e-12)), np.inf)
    squeeze = np.where(c < -1e-12, (E - e)[:, None] / (rr * np.maximum(-c, 1e-12)), np.inf)
    limit = np.minimum(stretch, squeeze)
    return limit.min(axis=1)


def clamp_arcs(robot: Robot, arcs: ArrayLike) -> NDArray[np.float64]:
    """The nearest arcs the modules can make keeping length and direction: (N, 3) [S, theta, phi].

    S is clipped into [L0, Lmax]; a negative theta bends towards phi + pi; theta is then
    reduced to :func:`max_bend_angle`.
    """
    a = np.array(arcs, dtype=float)
    if a.shape != (robot.n_modules, 3) or not np.all(np.isfinite(a)):
        raise InvalidInput("arcs", f"expected finite values of shape ({robot.n_modules}, 3)")
    # A per-module loop in plain floats: N is small and this runs at every growth step.
    out = a.tolist()
    for i, module in enumerate(robot.modules):
        S, theta, phi = out[i]
        S = min(max(S, module.min_length), module.max_length)
        if theta < 0.0:
            theta, phi = -theta, phi + math.pi
        phi = math.pi - math.fmod(math.fmod(math.pi - phi, 2 * math.pi) + 2 * math.pi, 2 * math.pi)
        e = S - module.min_length
        E = module.max_extension
        limit = math.inf
        for sigma in _SIGMA:
            c = math.cos(phi - sigma)
            if c > 1e-12:
                limit = min(limit, e / (module.radius * c))
            elif c < -1e-12:
                limit = min(limit, (E - e) / (module.radius * -c))
        out[i] = [S, min(theta, limit), phi]
    return np.array(out)
