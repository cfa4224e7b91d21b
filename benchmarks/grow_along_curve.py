"""Growing along a general curve: fitting a centreline with arcs, growing along it per method,
and the "free" bounds against an unconstrained least-squares reference.

Run: ``.venv/bin/python benchmarks/grow_along_curve.py``.
Goals: the fit of a 200-point helix-like centreline (from the base, fixed start frame) <= 50 ms;
with ``bounds="free"`` on the paper's inverted S at L0 = 80 mm, full optimization's max tip
error within 10% of scipy ``least_squares`` on the same objective (paper eq. 3, the same
variables, no bounds) computed here.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

import numpy as np
from scipy.optimize import least_squares

from core import Robot
from core.grow import (
    GROW_METHODS,
    desired_backbone,
    fit_arcs,
    fit_centreline,
    grow_to_shape,
    growable_path,
    growth_schedule,
    heuristic_arcs,
    inverted_s,
)
from core.grow.optimization import LAMBDA_PATH
from core.kinematics import arc_backbone_points
from core.rotations import frame_with_z

T = TypeVar("T")

FIT_GOAL = 0.050
"""Largest fit time of the 200-point centreline (s)."""
STEPS = 50
M = 10


def helix_centreline(n: int = 200) -> np.ndarray:
    """A helix (curvature 3.5 1/m, torsion 2 1/m, 0.40 m long) leaving the base along z (m)."""
    kappa, tau, length = 3.5, 2.0, 0.40
    s = np.linspace(0.0, length, n)
    w = np.hypot(kappa, tau)
    R, c = kappa / w**2, tau / w**2
    P = np.c_[R * np.cos(w * s), R * np.sin(w * s), c * w * s]
    tangent0 = np.array([0.0, R * w, c * w])
    return (P - P[0]) @ frame_with_z(tangent0)


def timed(fn: Callable[[], T], repeats: int) -> tuple[float, float, T]:
    """(first call (s), median of the next ``repeats`` (s), last result)."""
    t0 = time.perf_counter()
    out = fn()
    cold = time.perf_counter() - t0
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return cold, float(np.median(times)), out


def unconstrained_reference(robot: Robot) -> tuple[float, float, float]:
    """Paper eq. 3 per growth step with scipy least_squares, variables (K cos Phi, K sin Phi)
    per module with S as scheduled, no bounds; warm-started like the kernel (heuristic and the
    previous step). Returns (max tip error (m), mean tip error (m), mean time per step (s))."""
    path = inverted_s()
    schedule = growth_schedule(robot, path, steps=STEPS)
    n = robot.n_modules
    weights = np.full(n * M, LAMBDA_PATH / (n * M))
    weights[-1] += 1.0 - LAMBDA_PATH
    root_w = np.sqrt(weights)[:, None]
    previous = None
    tips, times = [], []
    for k in range(schedule.n_steps):
        lengths = schedule.lengths[k]
        t0 = time.perf_counter()
        desired = desired_backbone(path, 0.0, lengths, points_per_module=M)
        h = heuristic_arcs(path, 0.0, lengths)
        K = h[:, 1] / lengths
        x_h = np.r_[K * np.cos(h[:, 2]), K * np.sin(h[:, 2])]

        def arcs_of(x: np.ndarray, lengths: np.ndarray = lengths) -> np.ndarray:
            kx, ky = x[:n], x[n:]
            return np.stack([lengths, np.hypot(kx, ky) * lengths, np.arctan2(ky, kx)], axis=1)

        def residual(x: np.ndarray, desired: np.ndarray = desired) -> np.ndarray:
            return (
                (arc_backbone_points(arcs_of(x), points_per_module=M)[1:] - desired[1:]) * root_w
            ).ravel()

        best = None
        for x0 in [x_h] if previous is None else [x_h, previous]:
            sol = least_squares(residual, x0, xtol=1e-12, ftol=1e-12, gtol=1e-12)
            if best is None or sol.cost < best.cost:
                best = sol
        assert best is not None
        previous = best.x
        times.append(time.perf_counter() - t0)
        tip = arc_backbone_points(arcs_of(best.x), points_per_module=M)[-1]
        tips.append(float(np.linalg.norm(tip - desired[-1])))
    return max(tips), float(np.mean(tips)), float(np.mean(times))


def main() -> None:
    robot = Robot()
    points = helix_centreline()
    print("== Fit of a 200-point helix-like centreline (base frame, start fixed at the base)")
    cold, warm, fit = timed(lambda: fit_centreline(robot, points), repeats=10)
    _, free_start, _ = timed(lambda: fit_arcs(points, limits=fit.limits), repeats=10)
    print(
        f"fit_centreline: cold {cold * 1e3:.1f} ms, warm {warm * 1e3:.1f} ms "
        f"(goal <= {FIT_GOAL * 1e3:.0f} ms: {'PASS' if warm <= FIT_GOAL else 'FAIL'}); "
        f"{fit.path.n_segments} arcs, max error {fit.fit.max_error * 1e3:.2f} mm, "
        f"RMS {fit.fit.rms_error * 1e3:.2f} mm, within limits {fit.within_limits}"
    )
    print(
        f"baseline fit_arcs, start frame from the first segment: {free_start * 1e3:.1f} ms "
        f"(fixed base frame + limit checks: {warm / free_start:.2f}x)"
    )
    path = growable_path(fit)

    print("\n== Grow along it (physical bounds, 50 steps, M = 10); baseline: heuristic")
    rows = {}
    for method in GROW_METHODS:
        grow_to_shape(robot, path, method=method, steps=3)  # kernel compiled or loaded
        result = grow_to_shape(robot, path, method=method, bounds="physical", steps=STEPS)
        rows[method] = result
    base = rows["heuristic"].solve_times.mean()
    for method, result in rows.items():
        t = result.solve_times.mean()
        print(
            f"{method:>10}: {t * 1e6:8.1f} µs/step ({t / base:5.1f}x heuristic), tip error "
            f"mean {result.tip_errors.mean() * 1e3:.2f} mm, max {result.tip_errors.max() * 1e3:.2f}"
            f" mm, final {result.tip_errors[-1] * 1e3:.2f} mm"
        )

    print("\n== 'free' bounds on the inverted S, L0 = 80 mm: full optimization vs reference")
    grow_to_shape(robot, inverted_s(), method="full", bounds="free", steps=3)
    free = grow_to_shape(robot, inverted_s(), method="full", bounds="free", steps=STEPS)
    paper = grow_to_shape(robot, inverted_s(), method="full", bounds="path_arcs", steps=STEPS)
    ref_max, ref_mean, ref_time = unconstrained_reference(robot)
    ratio = free.tip_errors.max() / ref_max
    print(
        f"reference (scipy least_squares, unbounded): max tip error {ref_max * 1e3:.4f} mm, "
        f"mean {ref_mean * 1e3:.4f} mm, {ref_time * 1e3:.1f} ms/step"
    )
    print(
        f"full, bounds='free': max tip error {free.tip_errors.max() * 1e3:.4f} mm, mean "
        f"{free.tip_errors.mean() * 1e3:.4f} mm, {free.solve_times.mean() * 1e6:.0f} µs/step "
        f"({ref_time / free.solve_times.mean():.0f}x faster); ratio to the reference "
        f"{ratio:.4f} (goal within 10%: {'PASS' if abs(ratio - 1.0) <= 0.10 else 'FAIL'})"
    )
    print(
        f"full, bounds='path_arcs': max tip error {paper.tip_errors.max() * 1e3:.4f} mm "
        "(the paper's K/Phi ranges bind)"
    )


if __name__ == "__main__":
    main()
