"""Centrelines as services (REST, jobs and the studio): fit a polyline from the arm's base
with arcs, checked against the modules (:mod:`core.grow.centreline`); answers in the JSON form
of ``POST /paths/fit-arcs``."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from app.grow.arcs import path_to_arcs
from app.schemas.grow import ArcLimitsIn, FitArcsRequest
from core.grow import CentrelineFit, centreline_limits, fit_centreline, with_limits
from core.robot import Robot


def centreline_fit(
    robot: Robot,
    points: ArrayLike,
    *,
    limits: ArcLimitsIn | None = None,
    base_stage: float | None = None,
    tolerance: float = 1e-3,
) -> CentrelineFit:
    """Fit ``points`` (M, 3) (base frame, m) with arcs within ``limits`` (each limit left out
    is the robot's), counting ``base_stage`` (m) in the reach, to ``tolerance`` (m).

    Raises:
        InvalidInput: bad points, a centreline out of reach (``points``) or bad limits
            (``limits``).
    """
    given = {} if limits is None else limits.model_dump()
    arc_limits = None
    if any(v is not None for v in given.values()):
        arc_limits = with_limits(centreline_limits(robot, base_stage=base_stage), **given)
    return fit_centreline(
        robot,
        np.asarray(points, dtype=float),
        limits=arc_limits,
        base_stage=base_stage,
        tolerance=tolerance,
    )


def centreline_to_dict(fit: CentrelineFit) -> dict[str, Any]:
    """JSON form of a fit: ``arcs`` as ``POST /grow`` takes them, errors (m), the checks."""
    return {
        "arcs": path_to_arcs(fit.path),
        "max_error": fit.fit.max_error,
        "rms_error": fit.fit.rms_error,
        "within_limits": fit.within_limits,
        "reasons": list(fit.reasons),
        "arc_checks": [
            {
                "within_limits": c.within_limits,
                "curvature_limit": c.curvature_limit,
                "reason": c.reason,
            }
            for c in fit.checks
        ],
        "length": fit.path.total_length,
        "reach": list(fit.reach),
    }


def run_fit_arcs(robot: Robot, request: FitArcsRequest) -> dict[str, Any]:
    """The ``POST /paths/fit-arcs`` response to ``request``."""
    fit = centreline_fit(
        robot,
        request.points,
        limits=request.limits,
        base_stage=request.base_stage,
        tolerance=request.tolerance,
    )
    return centreline_to_dict(fit)
