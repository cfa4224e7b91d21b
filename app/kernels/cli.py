"""``python -m app kernels build|list|clear``: build the robot's compiled kernels ahead of time,
show the kernel cache, or empty it.

The cache directory is ``--kernel-cache DIR`` if given, else ``$ORIGAMI_KERNEL_CACHE``, else
``$XDG_CACHE_HOME/origami-studio/kernels`` (``~/.cache/...``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from app.scenes.robots import DEFAULT_ROBOT_FILE, load_robot
from core.kernel_cache import (
    CACHE_ENV,
    cache_directory,
    cached_kernels,
    clear_cache,
    compiler_version,
    kernels_built,
    wait_for_builds,
)
from core.kernel_catalog import default_kernels
from core.robot import robot_from_dict, robot_to_dict


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app kernels", description="Build, list or clear the compiled kernels."
    )
    parser.add_argument("action", choices=("build", "list", "clear"))
    parser.add_argument(
        "--kernel-cache", metavar="DIR", help=f"cache directory (default ${CACHE_ENV} or XDG)"
    )
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT_FILE, help="robot file")
    parser.add_argument(
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="kernels compiled in parallel (default: up to 2)",
    )
    return parser


def _load_one(robot_json: str, index: int) -> tuple[str, float, bool]:
    """Load kernel ``index`` of the robot's catalog; (label, seconds, built) (worker side)."""
    robot = robot_from_dict(json.loads(robot_json))
    entry = default_kernels(robot)[index]
    before = kernels_built()
    t0 = time.perf_counter()
    entry.load()
    wait_for_builds()  # a miss compiles in the background: this is the time it took
    return entry.label, time.perf_counter() - t0, kernels_built() > before


def _build(robot_json: str, count: int, jobs: int) -> None:
    done = 0

    def report(label: str, seconds: float, built: bool) -> None:
        nonlocal done
        done += 1
        how = f"built in {seconds:.1f} s" if built else "cached"
        print(f"[{done:>2}/{count}] {label:<36} {how:<16} ({count - done} left)", flush=True)

    if jobs <= 1:
        for index in range(count):
            report(*_load_one(robot_json, index))
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        futures = [pool.submit(_load_one, robot_json, i) for i in range(count)]
        for future in as_completed(futures):
            report(*future.result())


def _age(seconds: float) -> str:
    for unit, size in (("d", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.1f} {unit}"
    return f"{seconds:.0f} s"


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 ok, 2 bad input)."""
    args = _parser().parse_args(argv)
    if args.kernel_cache:
        os.environ[CACHE_ENV] = args.kernel_cache  # inherited by the build workers
    where = cache_directory()
    if args.action == "list":
        kernels = cached_kernels()
        now = time.time()
        for kernel in kernels:
            spec = ", ".join(f"{k}={v}" for k, v in kernel.spec.items() if k != "robot")
            print(
                f"{kernel.name:<20} {kernel.size / 1024:8.0f} KiB  {_age(now - kernel.modified):>8}"
                f"  {spec}"
            )
        total = sum(k.size for k in kernels) / 2**20
        print(f"{len(kernels)} kernels, {total:.1f} MiB in {where or '(cache disabled)'}")
        return 0
    if args.action == "clear":
        print(f"removed {clear_cache()} kernels from {where or '(cache disabled)'}")
        return 0
    if where is None:
        print(f"error: the kernel cache is disabled ({CACHE_ENV}=off)", file=sys.stderr)
        return 2
    if compiler_version() is None:
        print("error: no C compiler (gcc): kernels run on casadi's VM", file=sys.stderr)
        return 2
    try:
        robot = load_robot(args.robot)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    robot_json = json.dumps(robot_to_dict(robot))
    count = len(default_kernels(robot))
    print(f"building {count} kernels of {robot.name} into {where}", flush=True)
    t0 = time.perf_counter()
    _build(robot_json, count, max(1, args.jobs))
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
