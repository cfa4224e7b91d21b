"""Single IK solves of random reachable targets from the straight arm, through the public
``solve_ik`` with the :class:`Target` built from plain arrays in the timed region (what a
user's script does), against the same algorithm written in Python (the tests' reference
solver) in the same run; then ``solve_ik_batch`` against a loop of ``solve_ik``.

Run: ``.venv/bin/python benchmarks/ik_random_targets.py [--count 1000] [--seed 7]
[--reference-count 200]``

Targets are the tip positions (and tip axes) of random in-bound tendon vectors (fixed RNG
seed), so every one is reachable. Prints per target kind and method: median and p90 time per
solve, success rate with restarts (the default options) and without (one start); the rows
"table" start from the opt-in tabulated first guess (``IKOptions(first_guess="table")``)
instead of straight. The row "reference" is the Python solver on the first
``--reference-count`` targets, with the speed ratio and how many results disagree (status,
iterations, or tendons beyond 1e-9 m). Kernels are loaded (and, on the first run after a
change to core, compiled) before timing.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # the reference solver

from ik_reference import reference_solve

from core import IKOptions, Robot, Target, forward_kinematics
from core.ik import IKMethod, IKSolution, TargetBatch, solve_ik, solve_ik_batch
from core.targets import TargetKind

Raw = tuple[NDArray[np.float64], NDArray[np.float64] | None]
"""A target as a user holds it: a position (3,) and a tip axis (3,) or None."""


def random_targets(robot: Robot, *, count: int, seed: int, kind: TargetKind) -> list[Raw]:
    """Tips of ``count`` random in-bound tendon vectors (position or position + axis)."""
    rng = np.random.default_rng(seed)
    lower, upper = robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1)
    raws: list[Raw] = []
    for _ in range(count):
        T = forward_kinematics(robot, rng.uniform(lower, upper))
        raws.append((T[:3, 3].copy(), T[:3, 2].copy() if kind == "position_axis" else None))
    return raws


def solve_all(
    robot: Robot, raws: list[Raw], *, method: IKMethod, options: IKOptions
) -> tuple[list[IKSolution], NDArray[np.float64]]:
    """``solve_ik`` of every target from straight; (solutions, wall time per solve (s)),
    building each :class:`Target` inside the timed region."""
    solutions, times = [], []
    clock = time.perf_counter
    for position, axis in raws:
        t0 = clock()
        sol = solve_ik(robot, Target(position, axis=axis), method=method, options=options)
        times.append(clock() - t0)
        solutions.append(sol)
    return solutions, np.array(times)


def _rate(statuses: list[str] | tuple[str, ...]) -> float:
    return 100.0 * sum(s == "converged" for s in statuses) / len(statuses)


def _row(label: str, kind: str, method: str, times: NDArray[np.float64], *rates: float) -> str:
    cells = "".join(f" {r:10.1f}" for r in rates)
    return (
        f"{kind:14} {method:6} {label:10} {np.median(times) * 1e6:10.1f}"
        f" {np.percentile(times, 90) * 1e6:9.1f}{cells}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description="Single IK solves of random reachable targets")
    parser.add_argument("--count", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--reference-count", type=int, default=200)
    args = parser.parse_args()
    robot = Robot()
    options = IKOptions()
    tabled = dataclasses.replace(options, first_guess="table")
    methods: tuple[IKMethod, ...] = ("dls", "cost3")
    kinds: tuple[TargetKind, ...] = ("position", "position_axis")
    print(f"load average {os.getloadavg()[0]:.1f} at start")
    t0 = time.perf_counter()
    for kind in kinds:
        warm = random_targets(robot, count=2, seed=args.seed + 1, kind=kind)
        for method in methods:
            for opts in (options, tabled):
                solve_all(robot, warm, method=method, options=opts)
                solve_ik_batch(robot, [Target(p, axis=a) for p, a in warm], method=method)
    print(f"kernels loaded in {time.perf_counter() - t0:.1f} s")
    print(f"{args.count} random reachable targets from straight (seed {args.seed})")
    print(
        f"{'kind':14} {'method':6} {'path':10} {'median us':>10} {'p90 us':>9}"
        f" {'success %':>10} {'1-start %':>10}"
    )
    for kind in kinds:
        raws = random_targets(robot, count=args.count, seed=args.seed, kind=kind)
        for method in methods:
            sols, times = [], np.empty(0)
            for label, opts in (("solve_ik", options), ("table", tabled)):
                solved, t_solved = solve_all(robot, raws, method=method, options=opts)
                ones, _ = solve_all(
                    robot, raws, method=method, options=dataclasses.replace(opts, restarts=0)
                )
                rates = (_rate([s.status for s in solved]), _rate([s.status for s in ones]))
                print(_row(label, kind, method, t_solved, *rates))
                if label == "solve_ik":
                    sols, times = solved, t_solved
            m = min(args.reference_count, len(raws))
            t_ref, differ = [], 0
            for (position, axis), sol in zip(raws[:m], sols[:m], strict=True):
                t = time.perf_counter()
                ref = reference_solve(robot, Target(position, axis=axis), method=method)
                t_ref.append(time.perf_counter() - t)
                differ += (
                    ref.status != sol.status
                    or ref.iterations != sol.iterations
                    or not np.allclose(ref.tendons, sol.tendons, rtol=0, atol=1e-9)
                )
            t_ref_arr = np.array(t_ref)
            print(
                _row("reference", kind, method, t_ref_arr)
                + f"   solve_ik x{np.median(t_ref_arr) / np.median(times[:m]):.0f} faster"
                f" (median, first {m}); {differ} of {m} disagree"
            )

    print("solve_ik_batch, one process (poses/s)")
    for kind in kinds:
        raws = random_targets(robot, count=args.count, seed=args.seed, kind=kind)
        for method in methods:
            t0 = time.perf_counter()
            batch = TargetBatch(
                positions=np.array([p for p, _ in raws]),
                axes=None if kind == "position" else np.array([a for _, a in raws]),
            )
            solved = solve_ik_batch(robot, batch, method=method)
            t_batch = time.perf_counter() - t0
            _, t_one = solve_all(robot, raws, method=method, options=options)
            t0 = time.perf_counter()
            from_table = solve_ik_batch(robot, batch, method=method, options=tabled)
            t_table = time.perf_counter() - t0
            print(
                f"{kind:14} {method:6} batch {len(batch) / t_batch:8.0f} poses/s"
                f" (solve_ik loop {len(batch) / t_one.sum():8.0f} poses/s,"
                f" x{t_one.sum() / t_batch:.1f}), success {_rate(solved.statuses):.1f} %;"
                f" from the table {len(batch) / t_table:8.0f} poses/s"
                f" (mean iterations {from_table.iterations.mean():.1f}"
                f" vs {solved.iterations.mean():.1f} from straight)"
            )


if __name__ == "__main__":
    main()
