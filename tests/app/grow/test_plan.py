"""A planned growth's timeline: the device keeps up at speed 1."""

import numpy as np
import pytest

from app.grow import GrowPlan
from app.grow.plan import SPEED_MARGIN
from core.grow import inverted_s


def _plan(tendons: np.ndarray, stages: np.ndarray) -> GrowPlan:
    K = len(tendons)
    return GrowPlan(
        scene="default",
        method="heuristic",
        status="grown",
        path=inverted_s(),
        tendons=tendons,
        stages=stages,
        backbones=np.zeros((K, 31, 3)),
        tip_errors=np.zeros(K),
        path_errors=np.zeros(K),
        clearance=np.full(K, np.inf),
        collides=np.zeros(K, dtype=bool),
        goal_error=float("nan"),
        min_clearance=float("inf"),
        solve_time=0.0,
    )


def test_timeline_keeps_every_tendon_under_the_speed_limit() -> None:
    K, limit, dt = 6, 0.01, 0.05
    tendons = np.linspace(0.0, 0.05, K)[:, None, None] * np.ones((K, 3, 3))
    tendons[:, 1, 2] *= 0.5  # one tendon moves half as fast
    samples, steps = _plan(tendons, np.zeros(K)).timeline(limit, sample_dt=dt)
    speeds = np.abs(np.diff(samples, axis=0)).max(axis=(1, 2)) / dt
    assert speeds.max() <= SPEED_MARGIN * limit * (1 + 1e-9)
    assert steps[0] == 0.0 and steps[-1] == pytest.approx(K - 1)
    assert np.all(np.diff(steps) >= 0)
    np.testing.assert_allclose(samples[-1], tendons[-1], atol=1e-12)


def test_a_still_growth_still_lasts_its_minimum_step_time() -> None:
    K = 4
    samples, steps = _plan(np.zeros((K, 3, 3)), np.zeros(K)).timeline(0.01, sample_dt=0.05)
    assert len(samples) > K  # every step lasts MIN_STEP_TIME, sampled every 50 ms
    assert steps[-1] == pytest.approx(K - 1)
