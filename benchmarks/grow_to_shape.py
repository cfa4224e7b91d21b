"""Grow-to-shape figures: per-step solve times (vs a scipy baseline), planner times, Fig. 7A.

Run: ``.venv/bin/python benchmarks/grow_to_shape.py [--out docs/grow_sweep.png]``.
Goals: full optimization <= 1 ms per growth step (3 modules, M = 10), heuristic
<= 50 µs per step, wall_two_holes and maze planned collision-free in <= 2 s each.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from scipy.optimize import minimize

from app.grow.plots import sweep_png
from app.grow.service import scene_collider
from core import Robot
from core.grow import (
    desired_backbone,
    grow_to_shape,
    growth_schedule,
    heuristic_arcs,
    inverted_s,
    plan_insertion,
    sweep_min_module_length,
    sweep_segment_length,
)
from core.kinematics import arc_backbone_points

STEPS = 100


def per_step(robot: Robot, method: str, bounds: str, repeats: int = 5) -> tuple[float, float]:
    """(median over repeats of the mean solve time per step (s), mean tip error (m))."""
    times, tips = [], 0.0
    for _ in range(repeats):
        result = grow_to_shape(robot, inverted_s(), method=method, bounds=bounds, steps=STEPS)  # type: ignore[arg-type]
        times.append(result.solve_times.mean())
        tips = float(result.tip_errors.mean())
    return float(np.median(times)), tips


def scipy_full(robot: Robot) -> tuple[float, float]:
    """Paper eq. 3 ("path_arcs" bounds) per step with scipy L-BFGS-B and finite differences."""
    path = inverted_s()
    schedule = growth_schedule(robot, path, steps=STEPS)
    K_lo, K_hi = 0.0, float(path.curvatures.max())
    P_lo, P_hi = float(path.directions.min()), float(path.directions.max())
    previous = None
    times, tips = [], []
    for k in range(schedule.n_steps):
        lengths = schedule.lengths[k]
        t0 = time.perf_counter()
        desired = desired_backbone(path, 0.0, lengths, points_per_module=10)
        h = heuristic_arcs(path, 0.0, lengths)
        x_h = np.concatenate([np.clip(h[:, 1] / lengths, K_lo, K_hi), np.clip(h[:, 2], P_lo, P_hi)])
        starts = [x_h] if previous is None else [x_h, previous]

        def cost(
            x: np.ndarray, lengths: np.ndarray = lengths, desired: np.ndarray = desired
        ) -> float:
            arcs = np.stack([lengths, x[:3] * lengths, x[3:]], axis=1)
            d2 = np.sum((arc_backbone_points(arcs) - desired) ** 2, axis=1)[1:]
            return 0.8 * d2.mean() + 0.2 * d2[-1]

        best = None
        for x0 in starts:
            res = minimize(
                cost, x0, method="L-BFGS-B", bounds=[(K_lo, K_hi)] * 3 + [(P_lo, P_hi)] * 3
            )
            if best is None or res.fun < best.fun:
                best = res
        assert best is not None
        previous = best.x
        times.append(time.perf_counter() - t0)
        arcs = np.stack([lengths, best.x[:3] * lengths, best.x[3:]], axis=1)
        tips.append(float(np.linalg.norm(arc_backbone_points(arcs)[-1] - desired[-1])))
    return float(np.mean(times)), float(np.mean(tips))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("docs/grow_sweep.png"))
    args = parser.parse_args()
    robot = Robot()
    t0 = time.perf_counter()
    for bounds in ("path_arcs", "physical"):
        grow_to_shape(robot, inverted_s(), method="full", bounds=bounds, steps=3)  # type: ignore[arg-type]
    print(
        "kernel JIT compile (path_arcs + physical, once per process): "
        f"{time.perf_counter() - t0:.1f} s"
    )

    print(f"\nPer growth step, inverted S, {STEPS} steps, 3 modules, M = 10 (mean tip error):")
    rows = {}
    for bounds in ("path_arcs", "physical"):
        for method in ("heuristic", "selective", "full"):
            t, tip = per_step(robot, method, bounds)
            rows[(method, bounds)] = t
            print(f"  {method:9s} {bounds:8s} bounds: {t * 1e6:8.1f} µs/step", end="")
            print(f"   tip {tip * 1e3:6.2f} mm")
    t_scipy, tip_scipy = scipy_full(robot)
    ratio = t_scipy / rows[("full", "path_arcs")]
    print(
        "  scipy L-BFGS-B + finite differences, path_arcs bounds (baseline): "
        f"{t_scipy * 1e6:8.1f} µs/step   tip {tip_scipy * 1e3:6.2f} mm"
        f"   -> compiled full is {ratio:.1f}x faster"
    )
    print(
        f"  goals: full <= 1000 µs ({rows[('full', 'path_arcs')] * 1e6:.0f} / "
        f"{rows[('full', 'physical')] * 1e6:.0f}), heuristic <= 50 µs "
        f"({rows[('heuristic', 'path_arcs')] * 1e6:.0f})"
    )

    print("\nInsertion planner (warm: kernels compiled; fcl clearance):")
    for name in ("wall_one_hole", "wall_two_holes", "maze", "pick_and_place"):
        collider = scene_collider(name)
        scene = collider.scene
        goal, approach = scene.goal_in_base(), scene.approach_in_base()
        assert goal is not None
        plan = plan_insertion(
            robot, collider.clearance_in_base, goal, approach=approach, max_stage=scene.stage or 0.0
        )
        checks = [collider.check_body_base(b, 0.04) for b in plan.growth.backbones]
        body = min(c.min_clearance for c in checks)
        print(
            f"  {name:15s} {plan.status:11s} {plan.solve_time:5.2f} s"
            f"  tip {plan.tip_error * 1e3:5.2f} mm"
            f"  path clearance {plan.path_clearance.min() * 1e3:5.1f} mm"
            f"  growth (fcl cylinders) {body * 1e3:5.1f} mm"
            f"  collisions {sum(c.collides for c in checks)}  stage {plan.stage:.3f} m"
        )

    print("\nFig. 7A sweeps (mean tip error mm / mean solve time µs per step):")
    sweeps = []
    for bounds in ("path_arcs", "physical"):
        t0 = time.perf_counter()
        sweep = sweep_min_module_length(robot, bounds=bounds)  # type: ignore[arg-type]
        sweeps.append(sweep)
        print(f"  min module length ({bounds} bounds, {time.perf_counter() - t0:.1f} s):")
        print("    L0 (mm)   " + " ".join(f"{v * 1e3:7.0f}" for v in sweep.values))
        for m in sweep.methods:
            print(f"    {m:9s} " + " ".join(f"{e * 1e3:7.3f}" for e in sweep.tip_error[m]))
            print(f"    {'':9s} " + " ".join(f"{t * 1e6:7.0f}" for t in sweep.solve_time[m]))
    sweep = sweep_segment_length(robot)
    sweeps.append(sweep)
    print("  desired segment length (path_arcs bounds, L0 = 80 mm):")
    print("    S (mm)    " + " ".join(f"{v * 1e3:7.0f}" for v in sweep.values))
    for m in sweep.methods:
        print(f"    {m:9s} " + " ".join(f"{e * 1e3:7.3f}" for e in sweep.tip_error[m]))
        print(f"    {'':9s} " + " ".join(f"{t * 1e6:7.0f}" for t in sweep.solve_time[m]))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(sweep_png(sweeps))
    print(f"\nwrote {args.out}")


if __name__ == "__main__":
    main()
