"""Single IK solves of random reachable targets from the straight arm: the whole solve in one
compiled call (restarts included) against each start as one compiled loop call with the
restarts chosen in Python, and against the Python loop over the compiled step, in the same
run.

Run: ``.venv/bin/python benchmarks/ik_random_targets.py [--count 1000] [--seed 7]``

Targets are the tip positions (and tip axes) of random in-bound tendon vectors (fixed RNG
seed), so every one is reachable. Prints per target kind and method: median and p90
single-solve time in-process, success rate with restarts (the default options) and the
single-start, no-restart success rate, for the three ("compiled": one call per solve,
"starts": one call per start, "python": the Python loop) and the speed ratios; then the
largest tendon difference between the loops where both converged (and whether the one-call
solve returned exactly what the Python-chosen restarts return); finally
``solve_ik_batch`` (each problem's whole solve, restarts included, in a mapped compiled
kernel) against its reference in the same run (each start of all problems one mapped call,
the restarts chosen in Python: the same bits) and one-by-one solves with the Python loop, in
poses/s. Kernels are loaded
(and, on the first run after a change to core, compiled) before timing. The rows "table"
start from the opt-in tabulated first guess (``IKOptions(first_guess="table")``) instead of
straight: their single-start success is what a better first guess buys.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time

import numpy as np

from core import IKOptions, Robot, Target, forward_kinematics
from core.ik import IKMethod, IKSolution, TargetBatch, solve_ik_batch
from core.ik._solvers import solve_checked
from core.targets import TargetKind


def random_targets(robot: Robot, *, count: int, seed: int, kind: TargetKind) -> list[Target]:
    """Tips of ``count`` random in-bound tendon vectors (position or position + axis)."""
    rng = np.random.default_rng(seed)
    lower, upper = robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1)
    targets = []
    for _ in range(count):
        T = forward_kinematics(robot, rng.uniform(lower, upper))
        axis = T[:3, 2] if kind == "position_axis" else None
        targets.append(Target(T[:3, 3], axis=axis))
    return targets


def solve_all(
    robot: Robot,
    targets: list[Target],
    *,
    method: IKMethod,
    options: IKOptions,
    compiled_loop: bool,
    compiled_restarts: bool = True,
) -> tuple[list[IKSolution], np.ndarray]:
    """Solve every target from the straight arm; (solutions, wall time per solve (s))."""
    straight = robot.straight_tendons().reshape(-1)
    solutions, times = [], []
    for target in targets:
        t0 = time.perf_counter()
        sol = solve_checked(
            robot,
            target,
            method=method,
            initial=straight,
            previous=straight,
            options=options,
            compiled_loop=compiled_loop,
            compiled_restarts=compiled_restarts,
        )
        times.append(time.perf_counter() - t0)
        solutions.append(sol)
    return solutions, np.array(times)


def _rate(solutions: list[IKSolution]) -> float:
    return 100.0 * sum(s.status == "converged" for s in solutions) / len(solutions)


def _max_difference(a: list[IKSolution], b: list[IKSolution]) -> tuple[float, int]:
    """Largest tendon difference where both converged (m), and how many statuses differ."""
    worst, mismatched = 0.0, 0
    for x, y in zip(a, b, strict=True):
        if x.status != y.status:
            mismatched += 1
        elif x.status == "converged":
            worst = max(worst, float(np.abs(x.tendons - y.tendons).max()))
    return worst, mismatched


def _identical(a: list[IKSolution], b: list[IKSolution]) -> int:
    """How many solutions differ in any bit of status, iterations, tendons, pose or errors."""
    return sum(
        x.status != y.status
        or x.iterations != y.iterations
        or x.tendons.tobytes() != y.tendons.tobytes()
        or x.T_base_tip.tobytes() != y.T_base_tip.tobytes()
        or (x.position_error, x.orientation_error) != (y.position_error, y.orientation_error)
        for x, y in zip(a, b, strict=True)
    )


def main() -> None:
    parser = argparse.ArgumentParser(description="Single IK solves of random reachable targets")
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    robot = Robot()
    options = IKOptions()
    single = dataclasses.replace(options, restarts=0)
    methods: tuple[IKMethod, ...] = ("dls", "cost3")
    kinds: tuple[TargetKind, ...] = ("position", "position_axis")
    print(f"load average {os.getloadavg()[0]:.1f} at start")
    t0 = time.perf_counter()
    for kind in kinds:
        warm = random_targets(robot, count=2, seed=args.seed + 1, kind=kind)
        for method in methods:
            for compiled_loop in (False, True):
                solve_all(robot, warm, method=method, options=options, compiled_loop=compiled_loop)
            solve_all(
                robot,
                warm,
                method=method,
                options=options,
                compiled_loop=True,
                compiled_restarts=False,
            )
            tabled = dataclasses.replace(options, first_guess="table")
            solve_all(robot, warm, method=method, options=tabled, compiled_loop=True)
    print(f"kernels loaded in {time.perf_counter() - t0:.1f} s")
    print(f"{args.count} random reachable targets from straight (seed {args.seed})")
    header = (
        f"{'kind':14} {'method':6} {'loop':8} {'median us':>10} {'p90 us':>9}"
        f" {'success %':>10} {'1-start %':>10}"
    )
    print(header)
    for kind in kinds:
        targets = random_targets(robot, count=args.count, seed=args.seed, kind=kind)
        for method in methods:
            results = {}
            variants = {"python": (False, False), "starts": (True, False), "compiled": (True, True)}
            for label, (compiled_loop, compiled_restarts) in variants.items():
                sols, times = solve_all(
                    robot,
                    targets,
                    method=method,
                    options=options,
                    compiled_loop=compiled_loop,
                    compiled_restarts=compiled_restarts,
                )
                ones, _ = solve_all(
                    robot,
                    targets,
                    method=method,
                    options=single,
                    compiled_loop=compiled_loop,
                    compiled_restarts=compiled_restarts,
                )
                results[label] = (sols, times)
                print(
                    f"{kind:14} {method:6} {label:8} {np.median(times) * 1e6:10.1f}"
                    f" {np.percentile(times, 90) * 1e6:9.1f} {_rate(sols):10.1f}"
                    f" {_rate(ones):10.1f}"
                )
            tabled = dataclasses.replace(options, first_guess="table")
            sols, times = solve_all(
                robot, targets, method=method, options=tabled, compiled_loop=True
            )
            ones, _ = solve_all(
                robot,
                targets,
                method=method,
                options=dataclasses.replace(tabled, restarts=0),
                compiled_loop=True,
            )
            print(
                f"{kind:14} {method:6} {'table':8} {np.median(times) * 1e6:10.1f}"
                f" {np.percentile(times, 90) * 1e6:9.1f} {_rate(sols):10.1f}"
                f" {_rate(ones):10.1f}"
            )
            (py, t_py), (cc, t_cc) = results["python"], results["compiled"]
            st, t_st = results["starts"]
            worst, mismatched = _max_difference(py, cc)
            print(
                f"{'':14} {method:6} speed-up median x{np.median(t_py) / np.median(t_cc):.1f},"
                f" total x{t_py.sum() / t_cc.sum():.1f}; max |dq| where both converged"
                f" {worst:.1e} m, status differs on {mismatched}"
            )
            print(
                f"{'':14} {method:6} one call vs one call per start: median"
                f" x{np.median(t_st) / np.median(t_cc):.2f}, p90"
                f" x{np.percentile(t_st, 90) / np.percentile(t_cc, 90):.2f},"
                f" total x{t_st.sum() / t_cc.sum():.2f}; results differ in any bit on"
                f" {_identical(st, cc)}"
            )

    print("solve_ik_batch, one process (poses/s)")
    for kind in kinds:
        batch = TargetBatch.from_targets(
            random_targets(robot, count=args.count, seed=args.seed, kind=kind)
        )
        singles = [batch.target(i) for i in range(len(batch))]
        for method in methods:
            warm = TargetBatch(batch.positions[:2], None if batch.axes is None else batch.axes[:2])
            solve_ik_batch(robot, warm, method=method)
            solve_ik_batch(robot, warm, method=method, compiled_restarts=False)
            t0 = time.perf_counter()
            solved = solve_ik_batch(robot, batch, method=method)
            t_batch = time.perf_counter() - t0
            t0 = time.perf_counter()
            per_round = solve_ik_batch(robot, batch, method=method, compiled_restarts=False)
            t_round = time.perf_counter() - t0
            differ = sum(
                not (
                    np.array_equal(solved.tendons[i], per_round.tendons[i])
                    and solved.statuses[i] == per_round.statuses[i]
                    and solved.iterations[i] == per_round.iterations[i]
                )
                for i in range(len(batch))
            )
            _, t_one = solve_all(
                robot, singles, method=method, options=options, compiled_loop=False
            )
            rate = 100.0 * solved.statuses.count("converged") / len(batch)
            t0 = time.perf_counter()
            from_table = solve_ik_batch(
                robot, batch, method=method, options=IKOptions(first_guess="table")
            )
            t_table = time.perf_counter() - t0
            print(
                f"{kind:14} {method:6} batch {len(batch) / t_batch:8.0f} poses/s"
                f" (restarts chosen in Python {len(batch) / t_round:8.0f},"
                f" x{t_round / t_batch:.2f}; {differ} differ),"
                f" one-by-one python loop {len(batch) / t_one.sum():8.0f} poses/s"
                f" (x{t_one.sum() / t_batch:.1f}), batch success {rate:.1f} %;"
                f" from the table {len(batch) / t_table:8.0f} poses/s"
                f" (mean iterations {from_table.iterations.mean():.1f}"
                f" vs {solved.iterations.mean():.1f} from straight)"
            )


if __name__ == "__main__":
    main()
