"""Time parametrization under tip-speed and tendon speed/acceleration limits."""

from __future__ import annotations

import numpy as np
import pytest

from core.paths import time_parametrize, uniform_samples


def _path(K: int = 300) -> tuple[np.ndarray, np.ndarray]:
    s = np.linspace(0.0, 1.0, K)
    q = np.stack([0.05 * s, 0.02 * np.sin(6 * s) + 0.02, 0.03 * s**2], axis=1)
    p = np.stack([0.3 * s, 0.05 * np.sin(3 * s), 0 * s], axis=1)
    return q, p


def _rates(q: np.ndarray, t: np.ndarray) -> tuple[float, float]:
    dt = np.diff(t)
    v = np.diff(q, axis=0) / dt[:, None]
    vv = np.vstack([np.zeros((1, q.shape[1])), v, np.zeros((1, q.shape[1]))])
    half = np.concatenate([[0.0], dt, [0.0]])
    a = np.diff(vv, axis=0) / (0.5 * (half[:-1] + half[1:]))[:, None]
    return float(np.abs(v).max()), float(np.abs(a).max())


@pytest.mark.parametrize("tip_speed", [0.005, 0.02, 0.2])
def test_every_limit_holds(tip_speed: float) -> None:
    q, p = _path()
    timing = time_parametrize(
        q, p, max_tip_speed=tip_speed, max_tendon_speed=0.05, max_tendon_acceleration=0.5
    )
    t = timing.times
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    v, a = _rates(q, t)
    assert v <= 0.05 * (1 + 1e-6)
    assert a <= 0.5 * (1 + 1e-6)
    tip = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    assert tip.max() <= tip_speed * (1 + 1e-6)
    assert timing.duration == pytest.approx(t[-1])


def test_a_slow_tip_limit_sets_the_duration() -> None:
    q, p = _path()
    length = np.linalg.norm(np.diff(p, axis=0), axis=1).sum()
    timing = time_parametrize(
        q, p, max_tip_speed=0.005, max_tendon_speed=0.05, max_tendon_acceleration=0.5
    )
    # Cruising at the tip limit almost all the way (a short ramp at each end).
    assert length / 0.005 <= timing.duration < 1.05 * length / 0.005


def test_tendon_limits_slow_a_fast_request() -> None:
    q, p = _path()
    fast = time_parametrize(
        q, p, max_tip_speed=10.0, max_tendon_speed=0.05, max_tendon_acceleration=0.5
    )
    slower = time_parametrize(
        q, p, max_tip_speed=10.0, max_tendon_speed=0.01, max_tendon_acceleration=0.5
    )
    assert slower.duration > 2 * fast.duration
    assert slower.peak_tendon_speed <= 0.01 * (1 + 1e-6)


def test_per_segment_tip_limits_are_honoured() -> None:
    q, p = _path(101)
    vt = np.where(np.arange(100) < 50, 0.01, 0.04)
    t = time_parametrize(
        q, p, max_tip_speed=vt, max_tendon_speed=0.05, max_tendon_acceleration=0.5
    ).times
    tip = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)
    assert np.all(tip <= vt * (1 + 1e-6))


def test_a_single_sample_takes_no_time_and_bad_limits_are_rejected() -> None:
    assert (
        time_parametrize(
            np.zeros((1, 3)),
            np.zeros((1, 3)),
            max_tip_speed=0.1,
            max_tendon_speed=0.1,
            max_tendon_acceleration=1,
        ).duration
        == 0.0
    )
    with pytest.raises(ValueError, match="max_tendon_speed"):
        time_parametrize(
            np.zeros((2, 3)),
            np.zeros((2, 3)),
            max_tip_speed=0.1,
            max_tendon_speed=0.0,
            max_tendon_acceleration=1,
        )
    with pytest.raises(ValueError, match="tip_positions"):
        time_parametrize(
            np.zeros((2, 3)),
            np.zeros((3, 3)),
            max_tip_speed=0.1,
            max_tendon_speed=0.1,
            max_tendon_acceleration=1,
        )


def test_uniform_samples_interpolates_and_keeps_the_end() -> None:
    t, v = uniform_samples([0.0, 1.0, 2.5], np.array([[0.0], [1.0], [4.0]]), dt=1.0)
    np.testing.assert_allclose(t, [0, 1, 2, 2.5])
    np.testing.assert_allclose(v[:, 0], [0, 1, 3, 4])
    with pytest.raises(ValueError, match="non-decreasing"):
        uniform_samples([0.0, 2.0, 1.0], np.zeros((3, 1)), dt=0.5)


def test_stops_come_to_rest_and_dwell_adds_time_after_them() -> None:
    q, p = _path(101)
    limits = {"max_tip_speed": 0.02, "max_tendon_speed": 0.05, "max_tendon_acceleration": 0.5}
    free = time_parametrize(q, p, **limits)
    stopped = time_parametrize(q, p, stops=[50], dwell=1.5, **limits)
    assert stopped.duration > free.duration + 1.5
    dt = np.diff(stopped.times)
    assert dt[50] > 1.5  # the dwell is spent on the segment after the stop
    # Coming to rest: the segments around the stop are slower than cruising.
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(free.times)
    seg_stopped = np.linalg.norm(np.diff(p, axis=0), axis=1)[49] / dt[49]
    assert seg_stopped < 0.5 * seg[49]
    with pytest.raises(ValueError, match="stops"):
        time_parametrize(q, p, stops=[500], **limits)
