"""A desired centreline to grow along: a polyline from the arm's base, fitted with arcs and
checked against what the modules can bend and how far the arm reaches.

The paper leaves general curves as future work ("convert them first into constant curvature
segments"). A centreline for growing starts where the arm does, so the arcs are fitted in the
robot base frame with the start frame fixed (origin at the base, tangent along z), and each arc
is checked against the modules: its curvature against the largest bend per module length a
module can make in its direction (:func:`~core.kinematics.max_bend_angle` over the module's
length range), the whole length against the compressed arm and the extended arm plus the base
stage. The curvature check is necessary, not sufficient: the growth schedule decides the module
lengths, and a module spanning two arcs bends between them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.grow.arc_fit import ArcFit, ArcLimits, fit_arcs
from core.grow.arc_path import ArcPath
from core.grow.schedule import final_configuration
from core.kinematics.module_limits import max_bend_angle
from core.robot import Robot

LENGTH_SAMPLES = 17
"""Module lengths sampled between L0 and Lmax for the bend-per-length limit."""
DIRECTION_SAMPLES = 13
"""Bending directions sampled over [0, pi/3] (the limit repeats by symmetry) for the best one."""
MIN_ARC_LENGTH = 0.01
"""Shortest fitted arc of the default limits (m)."""
_LENGTH_SLACK = 1e-6


def module_curvature_limit(robot: Robot, directions: ArrayLike) -> NDArray[np.float64]:
    """Largest curvature (1/m) every module can make towards each direction, shape (k,).

    Per module: the most of ``max_bend_angle(S, Phi) / S`` over its lengths S in [L0, Lmax];
    then the smallest over the modules (any module may have to make the arc).

    Args:
        robot: The robot.
        directions: Bending directions Phi (k,) (rad), base frame.
    """
    phi = np.atleast_1d(np.asarray(directions, dtype=float))
    if phi.ndim != 1 or not np.all(np.isfinite(phi)):
        raise InvalidInput("directions", f"expected finite directions (k,), got {phi.shape}")
    L0 = robot.min_lengths
    Lmax = np.array([m.max_length for m in robot.modules])
    fractions = np.linspace(0.0, 1.0, LENGTH_SAMPLES)[1:]  # S = L0 cannot bend
    out = np.empty(phi.size)
    for k, p in enumerate(phi.tolist()):
        directions_k = np.full(robot.n_modules, p)
        best = np.zeros(robot.n_modules)
        for f in fractions.tolist():
            S = L0 + f * (Lmax - L0)
            best = np.maximum(best, max_bend_angle(robot, S, directions_k) / S)
        out[k] = best.min()
    return out


@functools.lru_cache(maxsize=16)
def best_curvature_limit(robot: Robot) -> float:
    """Largest curvature (1/m) the modules can make in their best direction (memoized)."""
    return float(
        module_curvature_limit(robot, np.linspace(0.0, np.pi / 3, DIRECTION_SAMPLES)).max()
    )


def arm_reach(robot: Robot, *, base_stage: float | None = None) -> tuple[float, float]:
    """Shortest and longest centreline (m) the arm covers: compressed arm; extended arm plus
    the base stage's largest insertion."""
    stage = 0.0 if base_stage is None else float(base_stage)
    if not math.isfinite(stage) or stage < 0.0:
        raise InvalidInput("base_stage", f"must be a finite insertion >= 0 m, got {base_stage}")
    Lmax = sum(m.max_length for m in robot.modules)
    return float(robot.min_lengths.sum()), float(Lmax + stage)


def centreline_limits(robot: Robot, *, base_stage: float | None = None) -> ArcLimits:
    """Default arc limits for fitting a centreline of ``robot``: curvature up to what a module
    makes in its best direction, arcs up to the longest module, enough arcs for the reach."""
    _, longest = arm_reach(robot, base_stage=base_stage)
    max_length = max(m.max_length for m in robot.modules)
    return ArcLimits(
        max_curvature=best_curvature_limit(robot),
        min_length=min(MIN_ARC_LENGTH, 0.5 * max_length),
        max_length=max_length,
        max_arcs=int(min(32, max(8, math.ceil(longest / max_length)))),
    )


@dataclass(frozen=True)
class ArcCheck:
    """One fitted arc against the modules.

    Attributes:
        within_limits: Whether a module can bend as much as the arc.
        curvature_limit: Largest curvature a module makes towards the arc's direction (1/m).
        reason: Why not, or None.
    """

    within_limits: bool
    curvature_limit: float
    reason: str | None


@dataclass(frozen=True, eq=False)
class CentrelineFit:
    """A centreline fitted with arcs in the robot base frame, with its checks.

    Attributes:
        fit: The arc fit (start frame fixed at the base); ``fit.path`` is the desired path.
        limits: The limits the arcs were fitted within.
        checks: One per arc.
        reach: Shortest and longest path (m) the arm covers.
        length_reason: Why the fitted path's length is outside ``reach``, or None.
    """

    fit: ArcFit
    limits: ArcLimits
    checks: tuple[ArcCheck, ...]
    reach: tuple[float, float]
    length_reason: str | None

    @property
    def path(self) -> ArcPath:
        """The fitted arcs (base frame)."""
        return self.fit.path

    @property
    def reasons(self) -> tuple[str, ...]:
        """Every reason the arm cannot grow along the arcs (empty when it can)."""
        arcs = tuple(c.reason for c in self.checks if c.reason is not None)
        return arcs + (() if self.length_reason is None else (self.length_reason,))

    @property
    def within_limits(self) -> bool:
        """Whether every arc and the length are within the arm's limits."""
        return not self.reasons


def check_centreline(
    robot: Robot, path: ArcPath, *, base_stage: float | None = None
) -> tuple[tuple[ArcCheck, ...], tuple[float, float], str | None]:
    """Per-arc checks, the arm's reach and the length reason (or None) of ``path``.

    When the final shape gives each arc its own module (N arcs within the module lengths, no
    stage), an arc is checked at that module's length; otherwise at the module's best length.
    """
    limits = module_curvature_limit(robot, path.directions)
    reach = arm_reach(robot, base_stage=base_stage)
    length_reason = _length_reason(robot, path.total_length, reach, base_stage)
    at_length = ""
    if length_reason is None and path.n_segments == robot.n_modules:
        stage, lengths = final_configuration(robot, path, base_stage=base_stage)
        if stage == 0.0 and np.allclose(lengths, path.lengths, atol=1e-9):
            limits = max_bend_angle(robot, lengths, path.directions) / lengths
            at_length = " at its length"
    checks = []
    for i, (K, limit) in enumerate(zip(path.curvatures.tolist(), limits.tolist(), strict=True)):
        ok = limit * (1.0 + 1e-9) >= K
        radius = f" (radius {1e3 / limit:.0f} mm)" if limit > 0 else ""
        reason = (
            None
            if ok
            else f"arc {i + 1} bends too tightly for the module{at_length}: curvature "
            f"{K:.3g} 1/m (radius {1e3 / K:.0f} mm) where a module makes at most "
            f"{limit:.3g} 1/m{radius} in its direction"
        )
        checks.append(ArcCheck(within_limits=ok, curvature_limit=limit, reason=reason))
    return tuple(checks), reach, length_reason


def _length_reason(
    robot: Robot, length: float, reach: tuple[float, float], base_stage: float | None
) -> str | None:
    shortest, longest = reach
    if length < shortest - _LENGTH_SLACK:
        return (
            f"the centreline is {length * 1e3:.0f} mm long, shorter than the compressed arm "
            f"({shortest * 1e3:.0f} mm)"
        )
    if length > longest + _LENGTH_SLACK:
        stage = f" plus {base_stage * 1e3:.0f} mm of base stage" if base_stage else ""
        return (
            f"the centreline is {length * 1e3:.0f} mm long, too long for the {robot.n_modules} "
            f"modules: they reach {longest * 1e3:.0f} mm fully extended{stage}"
        )
    return None


def fit_centreline(
    robot: Robot,
    points: ArrayLike,
    *,
    limits: ArcLimits | None = None,
    base_stage: float | None = None,
    tolerance: float = 1e-3,
) -> CentrelineFit:
    """Fit a centreline (k, 3) (m, robot base frame) from the base with arcs and check them.

    The chain starts at the base origin along z (the arm's axis); a first point elsewhere is
    reached by the first arc.

    Args:
        robot: The robot that is to grow along it.
        points: The polyline (k, 3) (m), base frame.
        limits: Arc limits of the fit; default :func:`centreline_limits`.
        base_stage: Largest base-stage insertion (m) counted in the reach; None for no stage.
        tolerance: Fit error (m) that ends the search over arc counts.

    Raises:
        InvalidInput: malformed points, or a centreline longer than the arm reaches or shorter
            than the compressed arm (field ``points``); bad limits (``limits``).
    """
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1 or not np.all(np.isfinite(P)):
        raise InvalidInput("points", f"expected finite points of shape (k, 3), got {P.shape}")
    reach = arm_reach(robot, base_stage=base_stage)
    polyline = float(np.linalg.norm(P[0])) + float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())
    reason = _length_reason(robot, polyline, reach, base_stage)
    if reason is not None:
        raise InvalidInput("points", reason)
    if limits is None:
        limits = centreline_limits(robot, base_stage=base_stage)
    elif limits.max_arcs * limits.max_length < polyline:
        raise InvalidInput(
            "limits",
            f"{limits.max_arcs} arcs of at most {limits.max_length * 1e3:.0f} mm cannot cover "
            f"the {polyline * 1e3:.0f} mm centreline",
        )
    fit = fit_arcs(P, limits=limits, tolerance=tolerance, fixed_start=np.eye(4))
    checks, reach, length_reason = check_centreline(robot, fit.path, base_stage=base_stage)
    return CentrelineFit(
        fit=fit, limits=limits, checks=checks, reach=reach, length_reason=length_reason
    )


def growable_path(fit: CentrelineFit, *, bend_limits: bool = True) -> ArcPath:
    """The fitted path, if the arm can grow along it.

    Args:
        fit: The fit.
        bend_limits: Refuse arcs bending more than a module can (growth within the tendon
            bounds); False refuses only a length out of reach ("path_arcs" and "free" bounds
            ignore the tendon bounds).

    Raises:
        InvalidInput: an arc bends too tightly or the length is out of reach (field
            ``points``; the message gives every reason).
    """
    reasons = fit.reasons if bend_limits else tuple(r for r in (fit.length_reason,) if r)
    if reasons:
        raise InvalidInput("points", "; ".join(reasons))
    return fit.path


def with_limits(base: ArcLimits, **overrides: float | int | None) -> ArcLimits:
    """``base`` with the given (not None) fields replaced; validated like any :class:`ArcLimits`."""
    given = {k: v for k, v in overrides.items() if v is not None}
    return replace(base, **given)  # type: ignore[arg-type]
