"""Centrelines as plain-dict services (REST, jobs and the studio): fit a polyline from the
arm's base with arcs, checked against the modules (:mod:`core.grow.centreline`)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from app.grow.arcs import path_to_arcs
from core.grow import CentrelineFit, centreline_limits, fit_centreline, with_limits
from core.robot import Robot


def centreline_fit(robot: Robot, request: Mapping[str, Any]) -> CentrelineFit:
    """Fit ``request["points"]`` (base frame, m) within ``request["limits"]`` (each limit left
    out is the robot's), counting ``request["base_stage"]`` in the reach.

    Raises:
        InvalidInput: bad points, a centreline out of reach (``points``) or bad limits
            (``limits``).
    """
    base_stage = request.get("base_stage")
    given = request.get("limits") or {}
    limits = None
    if any(v is not None for v in given.values()):
        limits = with_limits(centreline_limits(robot, base_stage=base_stage), **given)
    return fit_centreline(
        robot,
        np.asarray(request["points"], dtype=float),
        limits=limits,
        base_stage=base_stage,
        tolerance=float(request.get("tolerance", 1e-3)),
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


def run_fit_arcs(robot: Robot, request: Mapping[str, Any]) -> dict[str, Any]:
    """:func:`centreline_fit` as JSON (the ``POST /paths/fit-arcs`` response)."""
    return centreline_to_dict(centreline_fit(robot, request))
