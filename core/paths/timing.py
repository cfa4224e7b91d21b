"""Time-parametrize a tendon path under tip-speed and tendon speed/acceleration limits.

The path is given as K samples q_k of the tendons (and the tip positions p_k). With the path
parameter s = k and x = (ds/dt)², tendon velocity is q'(s)·ṡ and acceleration is
q'(s)·s̈ + q''(s)·x, so every limit is linear in (s̈, x): the classic forward/backward pass
(Bobrow; Pham's TOPP) gives the fastest profile that starts and ends at rest. A final check on
the discrete velocities and accelerations stretches time where rounding left a limit exceeded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput

_BIG = 1e12


@dataclass(frozen=True, eq=False)
class PathTiming:
    """Timing of a sampled path.

    Attributes:
        times: Time of each sample (K,) (s), starting at 0, non-decreasing.
        duration: times[-1] (s).
        peak_tendon_speed: Largest |Δq/Δt| over segments and tendons (m/s).
        peak_tendon_acceleration: Largest discrete tendon acceleration (m/s²).
        peak_tip_speed: Largest |Δp/Δt| over segments (m/s).
    """

    times: NDArray[np.float64]
    duration: float
    peak_tendon_speed: float
    peak_tendon_acceleration: float
    peak_tip_speed: float


def _derivatives(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    d1 = np.empty_like(q)
    d2 = np.zeros_like(q)
    if len(q) == 1:
        d1[:] = 0.0
        return d1, d2
    d1[1:-1] = 0.5 * (q[2:] - q[:-2])
    d1[0], d1[-1] = q[1] - q[0], q[-1] - q[-2]
    d2[1:-1] = q[2:] - 2.0 * q[1:-1] + q[:-2]
    return d1, d2


def _accel_lines(
    d1: NDArray[np.float64], d2: NDArray[np.float64], amax: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Per node and tendon, the allowed s̈ at x = ṡ² is [lo + slope x, hi + slope x].

    From |q' s̈ + q'' x| <= amax; tendons that do not move (q' = 0) do not bound s̈.
    """
    small = np.abs(d1) < 1e-12
    safe = np.where(small, 1.0, d1)
    lo = np.where(small, -_BIG, -amax / np.abs(safe))
    hi = np.where(small, _BIG, amax / np.abs(safe))
    slope = np.where(small, 0.0, -d2 / safe)
    return lo, hi, slope


def _accel_cap(
    d1: NDArray[np.float64], d2: NDArray[np.float64], amax: float
) -> NDArray[np.float64]:
    """Per node, the largest x at which some s̈ satisfies every acceleration limit."""
    small = np.abs(d1) < 1e-12
    # Tendons that do not move along the path: |q''| x <= amax.
    with np.errstate(divide="ignore"):
        cap = np.where(small & (np.abs(d2) > 0), amax / np.abs(d2), _BIG).min(axis=1)
    # Every lower line lo_j + slope_j x must stay below every upper line hi_k + slope_k x.
    lo, hi, slope = _accel_lines(d1, d2, amax)
    num = hi[:, None, :] - lo[:, :, None]  # (K, j, k) >= 0
    den = slope[:, :, None] - slope[:, None, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        limit = np.where(den > 1e-300, num / den, _BIG)
    return np.minimum(cap, limit.reshape(len(d1), -1).min(axis=1))


def time_parametrize(
    tendons: ArrayLike,
    tip_positions: ArrayLike,
    *,
    max_tip_speed: float | ArrayLike,
    max_tendon_speed: float,
    max_tendon_acceleration: float,
    stops: ArrayLike | None = None,
    dwell: ArrayLike | None = None,
) -> PathTiming:
    """Fastest rest-to-rest timing of a sampled path within the limits.

    Args:
        tendons: Tendon samples (K, N, 3) or (K, 3N) (m).
        tip_positions: Tip positions at the samples (K, 3) (m).
        max_tip_speed: Tip speed limit (m/s), one number or one per segment (K - 1,).
        max_tendon_speed: Limit on every |tendon rate| (m/s).
        max_tendon_acceleration: Limit on every |tendon acceleration| (m/s²).
        stops: Sample indices where the path comes to rest (besides both ends).
        dwell: Extra time (s) added to the segment after each stop (one number or one per
            stop); the arm holds still for it when the next sample repeats the stop's.

    Returns:
        The timing; a single sample takes no time.
    """
    q = np.asarray(tendons, dtype=float)
    if q.ndim not in (2, 3) or q.shape[0] < 1:
        raise InvalidInput("tendons", f"expected shape (K, N, 3) or (K, 3N), got {q.shape}")
    q = q.reshape(q.shape[0], -1)
    p = np.asarray(tip_positions, dtype=float)
    K = q.shape[0]
    if p.shape != (K, 3):
        raise InvalidInput("tip_positions", f"expected shape ({K}, 3), got {p.shape}")
    vtip = np.broadcast_to(np.asarray(max_tip_speed, dtype=float), (max(K - 1, 0),)).copy()
    for name, value in (
        ("max_tendon_speed", max_tendon_speed),
        ("max_tendon_acceleration", max_tendon_acceleration),
    ):
        if not (math.isfinite(value) and value > 0):
            raise InvalidInput(name, f"must be a finite number > 0, got {value}")
    if not (np.all(np.isfinite(vtip)) and np.all(vtip > 0)):
        raise InvalidInput("max_tip_speed", "must be finite and > 0")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(p))):
        raise InvalidInput("tendons/tip_positions", "values must be finite")
    if K == 1:
        return PathTiming(np.zeros(1), 0.0, 0.0, 0.0, 0.0)
    vmax, amax = float(max_tendon_speed), float(max_tendon_acceleration)

    d1, d2 = _derivatives(q)
    p1, _ = _derivatives(p)
    # Velocity caps on x = ṡ² at each node (tip limit: the tighter neighbouring segment).
    node_vtip = np.minimum(np.concatenate([vtip[:1], vtip]), np.concatenate([vtip, vtip[-1:]]))
    with np.errstate(divide="ignore"):
        cap_q = (vmax / np.abs(d1)).min(axis=1) ** 2
        cap_p = (node_vtip / np.linalg.norm(p1, axis=1)) ** 2
    cap = np.minimum(np.minimum(cap_q, cap_p), _accel_cap(d1, d2, amax))
    cap = np.minimum(cap, _BIG)

    lo, hi, slope = _accel_lines(d1, d2, amax)
    stop_idx = np.zeros(0, dtype=np.int64) if stops is None else np.asarray(stops).ravel()
    if stop_idx.size and (
        not np.issubdtype(stop_idx.dtype, np.integer) or stop_idx.min() < 0 or stop_idx.max() >= K
    ):
        raise InvalidInput("stops", f"must be sample indices in [0, {K - 1}]")
    waits = np.broadcast_to(
        np.asarray(0.0 if dwell is None else dwell, dtype=float), stop_idx.shape
    )
    if not (np.all(np.isfinite(waits)) and np.all(waits >= 0)):
        raise InvalidInput("dwell", "must be finite and >= 0")
    cap[stop_idx] = 0.0
    x = cap.tolist()
    x[0] = x[-1] = 0.0
    for k in range(K - 1):  # forward: accelerate as hard as allowed
        u_max = float((hi[k] + slope[k] * x[k]).min())
        x[k + 1] = min(x[k + 1], x[k] + 2.0 * max(u_max, 0.0))
    for k in range(K - 1, 0, -1):  # backward: decelerate as hard as allowed
        u_min = float((lo[k] + slope[k] * x[k]).max())
        x[k - 1] = min(x[k - 1], x[k] - 2.0 * min(u_min, 0.0))
    root = np.sqrt(np.maximum(np.array(x), 0.0))

    dq = np.diff(q, axis=0)
    dp = np.linalg.norm(np.diff(p, axis=0), axis=1)
    dq_max = np.abs(dq).max(axis=1)
    with np.errstate(divide="ignore"):
        dt = np.where(root[:-1] + root[1:] > 0, 2.0 / (root[:-1] + root[1:]), np.inf)
    # Rest-to-rest within one segment (or a segment the passes left at zero speed).
    bang = np.maximum(2.0 * np.sqrt(dq_max / amax), np.maximum(dq_max / vmax, dp / vtip))
    dt = np.where(np.isfinite(dt), dt, bang)
    dt = np.maximum(dt, np.maximum(dq_max / vmax, dp / vtip))

    peak_v, peak_a = _peaks(dq, dt)
    stretch = max(1.0, peak_v / vmax, math.sqrt(peak_a / amax))
    if stretch > 1.0 + 1e-12:
        dt = dt * stretch * (1.0 + 1e-9)
        peak_v, peak_a = _peaks(dq, dt)
    times = np.concatenate([[0.0], np.cumsum(dt)])
    if stop_idx.size:  # everything after a stop starts its dwell later
        added = np.bincount(stop_idx, weights=waits, minlength=K).cumsum()
        times[1:] += added[:-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        tip = np.where(dt > 0, dp / dt, 0.0)
    return PathTiming(
        times=times,
        duration=float(times[-1]),
        peak_tendon_speed=peak_v,
        peak_tendon_acceleration=peak_a,
        peak_tip_speed=float(tip.max(initial=0.0)),
    )


def _peaks(dq: NDArray[np.float64], dt: NDArray[np.float64]) -> tuple[float, float]:
    """Largest discrete tendon speed and acceleration (from rest, to rest)."""
    safe = np.where(dt > 0, dt, np.inf)
    v = dq / safe[:, None]
    zero = np.zeros((1, v.shape[1]))
    vv = np.vstack([zero, v, zero])
    half = np.concatenate([[0.0], dt, [0.0]])
    mid = 0.5 * (half[:-1] + half[1:])
    a = np.diff(vv, axis=0) / np.where(mid > 0, mid, np.inf)[:, None]
    return float(np.abs(v).max(initial=0.0)), float(np.abs(a).max(initial=0.0))


def uniform_samples(
    times: ArrayLike, values: ArrayLike, *, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Linear interpolation of timed samples at a fixed rate, for playback at ``dt``.

    Args:
        times: Sample times (K,) (s), non-decreasing.
        values: Samples (K, ...) (e.g. tendons (K, N, 3)).
        dt: Output step (s), > 0.

    Returns:
        (t (M,), values (M, ...)), t = 0, dt, ... up to and including the end.
    """
    t = np.asarray(times, dtype=float)
    v = np.asarray(values, dtype=float)
    if t.ndim != 1 or v.shape[:1] != t.shape or len(t) < 1:
        raise InvalidInput("times/values", f"expected (K,) and (K, ...), got {t.shape}, {v.shape}")
    if np.any(np.diff(t) < 0):
        raise InvalidInput("times", "must be non-decreasing")
    if not (math.isfinite(dt) and dt > 0):
        raise InvalidInput("dt", f"must be a finite number > 0, got {dt}")
    count = math.floor((t[-1] - t[0]) / dt + 1e-9) + 1
    if count > 1_000_000:
        raise InvalidInput("dt", f"{dt} s gives {count} samples; at most 1,000,000")
    tu = t[0] + dt * np.arange(count)
    if tu[-1] < t[-1] - 1e-12:
        tu = np.append(tu, t[-1])
    flat = v.reshape(len(t), -1)
    out = np.column_stack([np.interp(tu, t, flat[:, j]) for j in range(flat.shape[1])])
    return tu, out.reshape((len(tu), *v.shape[1:]))
