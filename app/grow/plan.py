"""A planned growth as the studio shows and plays it: arrays per step, and its timeline under the
tendon speed limits (no viser here)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.grow.service import path_from_arcs
from core.grow import ArcPath, GrowMethod

SPEED_MARGIN = 0.9
"""Fraction of the tendon speed limit a growth uses at speed 1 (the device keeps up)."""
STAGE_SPEED = 0.05
"""Base stage speed of a growth at speed 1 (m/s)."""
MIN_STEP_TIME = 0.05
"""Shortest time of one growth step at speed 1 (s)."""
SAMPLE_DT = 0.05
"""Time between playback samples (s)."""


@dataclass(frozen=True, eq=False)
class GrowPlan:
    """A planned growth, as the panel shows and plays it.

    Attributes:
        scene: Scene name.
        method: Grow-to-shape method.
        status: "ok", "collision", "unreachable" (planner) or "grown" (along the scene path).
        path: Desired path in the stage base frame.
        tendons: Tendon extensions per step (K, N, 3) (m).
        stages: Stage insertion per step (K,) (m).
        backbones: Backbone per step (K, N*M + 1, 3), stage base frame (m).
        tip_errors: Tip distance to its path point per step (K,) (m).
        path_errors: Mean backbone distance to the path per step (K,) (m).
        clearance: Body clearance to the obstacles per step (K,) (m); +inf without obstacles.
        collides: Whether the planned body touches an obstacle per step (K,).
        goal_error: Final tip distance to the goal (m); NaN without a goal.
        min_clearance: Smallest clearance along the path and the growth (m).
        solve_time: Planning time (s).
        result: The planner's answer the plan was made from, as ``POST /plan`` or
            ``POST /grow`` answers it (what the studio exports and keeps).
    """

    scene: str
    method: GrowMethod
    status: str
    path: ArcPath
    tendons: NDArray[np.float64]
    stages: NDArray[np.float64]
    backbones: NDArray[np.float64]
    tip_errors: NDArray[np.float64]
    path_errors: NDArray[np.float64]
    clearance: NDArray[np.float64]
    collides: NDArray[np.bool_]
    goal_error: float
    min_clearance: float
    solve_time: float
    result: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def steps(self) -> int:
        """Number of growth steps K."""
        return len(self.tendons)

    def module_tips(self, n_modules: int) -> NDArray[np.float64]:
        """Tip P_i of every module over the growth (N, K, 3), stage base frame (m)."""
        m = (self.backbones.shape[1] - 1) // n_modules
        return np.swapaxes(self.backbones[:, m::m][:, :n_modules], 0, 1)

    def stage_at(self, step: float) -> float:
        """Stage insertion (m) at a fractional step."""
        return float(np.interp(step, np.arange(self.steps), self.stages))

    def timeline(
        self, max_tendon_speed: float, *, sample_dt: float = SAMPLE_DT
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The growth resampled in time so that, at speed 1, the device keeps up.

        Each step lasts as long as its largest tendon change needs at ``SPEED_MARGIN`` of the
        tendon speed limit (and its stage move at ``STAGE_SPEED``), at least ``MIN_STEP_TIME``.

        Returns:
            Tendon samples (T, N, 3) (m) every ``sample_dt`` s, and the fractional plan step of
            each sample (T,), increasing from 0 to K - 1.
        """
        change = np.abs(np.diff(self.tendons, axis=0)).max(axis=(1, 2))
        durations = np.maximum.reduce(
            [
                change / (SPEED_MARGIN * max_tendon_speed),
                np.abs(np.diff(self.stages)) / STAGE_SPEED,
                np.full(change.shape, MIN_STEP_TIME),
            ]
        )
        times = np.concatenate([[0.0], np.cumsum(durations)])
        t = np.append(np.arange(0.0, times[-1], sample_dt), times[-1])
        steps = np.interp(t, times, np.arange(self.steps, dtype=float))
        lo = np.minimum(np.floor(steps).astype(int), self.steps - 1)
        hi = np.minimum(lo + 1, self.steps - 1)
        w = (steps - lo)[:, None, None]
        return (1.0 - w) * self.tendons[lo] + w * self.tendons[hi], steps


def plan_from_result(
    result: dict[str, Any], *, scene: str, method: GrowMethod, status: str
) -> GrowPlan:
    """A :class:`GrowPlan` from :func:`run_plan`'s output or :func:`run_grow`'s (backbones)."""
    growth = result.get("growth", result)
    steps = growth["steps"]
    clearance = np.array([s.get("clearance", np.inf) for s in steps], dtype=float)
    return GrowPlan(
        scene=scene,
        method=method,
        status=status,
        path=path_from_arcs(result.get("path", growth["path"])),
        tendons=np.array([s["tendons"] for s in steps], dtype=float),
        stages=np.array([s["stage"] for s in steps], dtype=float),
        backbones=np.array([s["backbone"] for s in steps], dtype=float),
        tip_errors=np.array([s["tip_error"] for s in steps], dtype=float),
        path_errors=np.array([s["path_error"] for s in steps], dtype=float),
        clearance=clearance,
        collides=np.array([bool(s.get("collides", False)) for s in steps], dtype=bool),
        goal_error=float(result.get("tip_error", np.nan)) if "growth" in result else np.nan,
        min_clearance=float(result.get("min_clearance", clearance.min())),
        solve_time=float(result.get("solve_time", sum(s["solve_time"] for s in steps))),
        result=result,
    )
