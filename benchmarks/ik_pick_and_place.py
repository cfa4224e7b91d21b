"""The paper's pick-and-place task (Fig. 4/5) with every IK method, against a naive baseline.

Run: ``.venv/bin/python benchmarks/ik_pick_and_place.py [--steps 100]``

Prints per method: median and p95 per-step solve time, smoothness (sum of |tendon change|
between steps, paper Fig. 4C) and the worst position/orientation error; then the same task
solved the way a Python user of fmincon would (scipy SLSQP on Cost 3 with finite-difference
gradients), in the same process, and the speed ratios against it. JIT compilation is warmed
up before timing and reported separately.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import minimize

from core import (
    IKOptions,
    Robot,
    Target,
    TrajectorySolution,
    forward_kinematics,
    pick_and_place_targets,
    solve_trajectory,
)


def slsqp_cost3(robot: Robot, targets: list[Target]) -> tuple[np.ndarray, np.ndarray, float]:
    """Greedy Cost 3 with scipy SLSQP and finite differences: tendons, per-step times, errors."""
    q_prev = robot.straight_tendons().reshape(-1)
    bounds = list(zip(robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1), strict=True))
    tendons, times, worst = [], [], 0.0
    for target in targets:
        assert target.axis is not None
        axis = target.axis

        def constraint(
            q: np.ndarray, target: Target = target, axis: np.ndarray = axis
        ) -> np.ndarray:
            T = forward_kinematics(robot, np.clip(q, 0.0, 0.1))
            return np.concatenate([T[:3, 3] - target.position, np.cross(T[:3, 2], axis)[:2]])

        t0 = time.perf_counter()
        res = minimize(
            lambda q, p=q_prev: float(np.sum((q - p) ** 2)),
            q_prev,
            method="SLSQP",
            bounds=bounds,
            constraints=[{"type": "eq", "fun": constraint}],
            options={"ftol": 1e-12, "maxiter": 200},
        )
        times.append(time.perf_counter() - t0)
        q_prev = np.clip(res.x, 0.0, 0.1)
        T = forward_kinematics(robot, q_prev)
        worst = max(worst, float(np.linalg.norm(T[:3, 3] - target.position)))
        tendons.append(q_prev)
    return np.array(tendons), np.array(times), worst


def row(name: str, sol: TrajectorySolution, *, per_step: np.ndarray | None = None) -> str:
    t = sol.solve_times if per_step is None else per_step
    converged = sol.statuses.count("converged")
    return (
        f"{name:<24} {np.median(t) * 1e3:9.3f} {np.percentile(t, 95) * 1e3:9.3f} "
        f"{sol.smoothness * 1e3:12.3f} {sol.position_errors.max() * 1e3:11.5f} "
        f"{np.degrees(sol.orientation_errors.max()):11.5f} {converged:6d}/{len(t)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=100)
    args = parser.parse_args()
    robot = Robot()
    targets = pick_and_place_targets(robot, steps=args.steps)
    untuned = IKOptions()  # dls_fixed_lambda = 5: the paper's badly chosen damping
    t0 = time.perf_counter()
    for method in ("dls", "dls_fixed", "cost1", "cost2", "cost3"):
        solve_trajectory(robot, targets[:3], method=method)
    solve_trajectory(robot, targets[:3], mode="whole")
    print(f"JIT warm-up (all kernels, once per process): {time.perf_counter() - t0:.2f} s\n")

    print(f"pick-and-place, {len(targets)} steps, position + axis targets (end plate level)")
    print(
        f"{'method':<24} {'med ms':>9} {'p95 ms':>9} {'smooth mm':>12} {'max ep mm':>11} "
        f"{'max eo deg':>11} {'conv':>10}"
    )
    results: dict[str, TrajectorySolution] = {}
    for name, method, options in [
        ("DLS (Chiaverini)", "dls", None),
        ("DLS fixed, untuned", "dls_fixed", untuned),
        ("Cost 1 (pose error)", "cost1", None),
        ("Cost 2 (curvature)", "cost2", None),
        ("Cost 3 (min step)", "cost3", None),
    ]:
        results[method] = solve_trajectory(robot, targets, method=method, options=options)
        print(row(name, results[method]))
    whole = solve_trajectory(robot, targets, method="cost3", mode="whole")
    print(
        row(
            "Whole trajectory",
            whole,
            per_step=np.full(len(targets), whole.total_time / len(targets)),
        )
    )

    base_q, base_t, base_err = slsqp_cost3(robot, targets)
    base_smooth = float(np.abs(np.diff(base_q, axis=0)).sum())
    print(
        f"{'baseline SLSQP Cost 3':<24} {np.median(base_t) * 1e3:9.3f} "
        f"{np.percentile(base_t, 95) * 1e3:9.3f} {base_smooth * 1e3:12.3f} {base_err * 1e3:11.5f}"
    )
    print("\nspeed-up of the median step against the SLSQP baseline:")
    for method, sol in results.items():
        print(f"  {method:<10} {np.median(base_t) / np.median(sol.solve_times):8.1f}x")
    print(
        f"  {'whole':<10} {np.median(base_t) / (whole.total_time / len(targets)):8.1f}x (amortized)"
    )
    c3 = results["cost3"]
    gain = (1 - whole.smoothness / c3.smoothness) * 100
    print(
        f"\nwhole vs greedy Cost 3 smoothness: {whole.smoothness * 1e3:.4f} mm vs "
        f"{c3.smoothness * 1e3:.4f} mm ({gain:.3f}% lower); "
        f"max position error {whole.position_errors.max() * 1e3:.2e} vs "
        f"{c3.position_errors.max() * 1e3:.2e} mm"
    )
    ratio = np.median(results["dls_fixed"].solve_times) / np.median(results["dls"].solve_times)
    print(
        f"untuned fixed damping is {ratio:.1f}x slower per step than Chiaverini damping (paper 13x)"
    )


if __name__ == "__main__":
    main()
