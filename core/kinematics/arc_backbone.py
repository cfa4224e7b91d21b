"""Backbone points of a chain of module arcs given directly as (S, theta, phi) (no tendons).

Grow-to-shape works in arc parameters (paper eq. 3 optimizes "forward kinematics as a function
of arc parameters"), and the sweep uses hypothetical robots with other minimum lengths. To get
kernels that depend only on the number of modules, arcs are written as the tendon extensions
of a *canonical* robot (L0 = 1 m, r = 1 m), for which l_j = (S - 1) - (u cos sigma_j +
v sin sigma_j) reproduces (S, u, v) exactly, and fed to :func:`core._symbolic.backbone_sx`.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from core._compiled import CompiledFunction
from core._symbolic import backbone_sx
from core.errors import InvalidInput
from core.kinematics.arcs import SIGMA
from core.robot import ModuleSpec, Robot


@functools.lru_cache(maxsize=16)
def canonical_robot(n_modules: int) -> Robot:
    """The N-module robot with L0 = 1 m and r = 1 m used to express arcs as tendons."""
    return Robot(
        name=f"canonical{n_modules}",
        modules=(ModuleSpec(min_length=1.0, max_length=2.0, radius=1.0),) * n_modules,
    )


def backbone_of_bending_sx(bending: ca.SX, points_per_module: int) -> ca.SX:
    """Backbone (3 x (N*M + 1)) of modules with bending coordinates (S_i, u_i, v_i) stacked.

    ``bending`` is a 3N column: S (m), u = theta cos phi, v = theta sin phi per module.
    """
    n = bending.shape[0] // 3
    q = []
    for i in range(n):
        S, u, v = bending[3 * i], bending[3 * i + 1], bending[3 * i + 2]
        for sigma in SIGMA:
            q.append((S - 1.0) - (u * float(np.cos(sigma)) + v * float(np.sin(sigma))))
    return backbone_sx(canonical_robot(n), ca.vertcat(*q), points_per_module)


@functools.lru_cache(maxsize=16)
def arc_backbone_function(n_modules: int, points_per_module: int) -> CompiledFunction:
    """Compiled (S_i, u_i, v_i) stacked (3N) -> backbone points, flat column-major."""

    def build() -> ca.Function:
        y = ca.SX.sym("y", 3 * n_modules)
        points = backbone_of_bending_sx(y, points_per_module)
        return ca.Function("arc_backbone", [y], [ca.vec(points)], {"cse": True})

    spec = {"n_modules": n_modules, "points_per_module": points_per_module}
    return CompiledFunction.cached("arc_backbone", spec, build)


def bending_from_arcs(arcs: ArrayLike) -> NDArray[np.float64]:
    """(N, 3) [S, theta, phi] -> flat (3N,) [S, theta cos phi, theta sin phi]."""
    a = np.asarray(arcs, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InvalidInput("arcs", f"expected shape (N, 3), got {a.shape}")
    return np.stack([a[:, 0], a[:, 1] * np.cos(a[:, 2]), a[:, 1] * np.sin(a[:, 2])], 1).ravel()


def arc_backbone_points(arcs: ArrayLike, *, points_per_module: int = 10) -> NDArray[np.float64]:
    """Backbone points (N*M + 1, 3) of module arcs (N, 3) [S (m), theta (rad), phi (rad)].

    Point 0 is the base; then M points per module, equally spaced in arc length.
    """
    if points_per_module < 1:
        raise InvalidInput("points_per_module", f"must be >= 1, got {points_per_module}")
    y = bending_from_arcs(arcs)
    flat = arc_backbone_function(y.size // 3, int(points_per_module))(y)
    return flat.reshape(-1, 3)
