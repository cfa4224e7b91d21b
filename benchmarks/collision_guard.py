"""Cost of the collision guard on every tendon command, against the teleop IK solve it follows.

The guard (``app.live.collision_guard``) checks each command sent through the safety layer: the
backbone at 5 points per module, one fcl tube segment per pair against the scene's obstacles.
Baseline, same run: the warm-started teleop IK solve of the same frames. Prints the median and
95th percentile of both and their ratio, for an obstacle-free and a wall scene.

    .venv/bin/python benchmarks/collision_guard.py [--frames 300]
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np
from _harness import median_p95_ms

from app.grow.service import scene_collider
from app.live.collision_guard import CollisionGuard
from app.live.control_loop import TELEOP_IK_OPTIONS
from core import Robot, Target
from core.ik import solve_ik


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()
    robot = Robot()
    angles = np.linspace(0.0, 4 * np.pi, args.frames)
    targets = [
        Target(position=[0.04 * np.cos(a), 0.04 * np.sin(a), 0.36], axis=[0, 0, 1]) for a in angles
    ]
    plan = robot.straight_tendons(extension=0.05)
    solve_ik(robot, targets[0], initial=plan, previous=plan, options=TELEOP_IK_OPTIONS)  # warm
    solves, plans = [], []
    for target in targets:
        start = time.perf_counter()
        plan = solve_ik(
            robot, target, initial=plan, previous=plan, options=TELEOP_IK_OPTIONS
        ).tendons
        solves.append(time.perf_counter() - start)
        plans.append(plan)
    ik_med, ik_p95 = median_p95_ms(solves)
    print(f"teleop IK solve (baseline): median {ik_med:.3f} ms, p95 {ik_p95:.3f} ms")
    for name in ("wall_one_hole", "wall_two_holes", "maze"):
        collider = scene_collider(name)
        guard = CollisionGuard(
            robot,
            collider=lambda c=collider: c,
            T_world_base=lambda c=collider: c.scene.T_world_base,
        )
        guard(plans[0], plans[0])  # warm the backbone kernel
        checks = []
        for previous, command in itertools.pairwise(plans):
            start = time.perf_counter()
            guard(command, previous)
            checks.append(time.perf_counter() - start)
        med, p95 = median_p95_ms(checks)
        n = len(collider.scene.obstacles)
        print(
            f"guard, {name} ({n} obstacle shapes): median {med:.3f} ms, p95 {p95:.3f} ms, "
            f"{med / ik_med:.2f}x the IK solve, {100 * med / (1000 / 30):.1f}% of a 30 Hz frame"
        )


if __name__ == "__main__":
    main()
