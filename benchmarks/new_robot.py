"""A robot this machine has never compiled for, as a user meets it, in fresh processes with an
empty kernel cache: the first public ``solve_ik`` (its ``Target`` built), and ``python -m app
serve --robot FILE`` until its REST API answers a first ``/ik`` over loopback HTTP (from this,
another, process) and the studio is up. The background build's total time is printed beside.
The baseline is the paper's arm from the warm cache, run the same way in the same run.

    python benchmarks/new_robot.py [--modules 4] [--radius 0.0412]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from _harness import ROOT, checkout_env

FIRST_SOLVE = """
import json, sys, time
t0 = time.perf_counter()
import numpy as np
from core import Target, robot_from_dict, solve_ik
from core.kernel_cache import compiling, wait_for_builds
robot = robot_from_dict(json.loads(sys.argv[1]))
t = time.perf_counter()
solution = solve_ik(robot, Target(position=np.array([0.03, 0.01, 0.4]), axis=np.array([0.0, 0, 1])))
first = time.perf_counter() - t
pending = len(compiling())
t = time.perf_counter()
wait_for_builds()
print(json.dumps({"import_s": t - t0 - first, "first_solve_s": first, "status": solution.status,
                  "compiling": pending, "background_build_s": time.perf_counter() - t}))
"""

IK = {"target": {"position": [0.03, 0.01, 0.4], "axis": [0, 0, 1]}}


def first_solve(robot: dict, env: dict[str, str]) -> dict:
    """The fresh process's first solve_ik, then its background build."""
    run = [sys.executable, "-c", FIRST_SOLVE, json.dumps(robot)]
    out = subprocess.run(run, env=env, cwd=ROOT, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def serve(robot_file: Path, env: dict[str, str], db: Path) -> dict[str, float]:
    """Seconds from launching ``serve`` to its REST line, a first /ik answered, the studio."""
    command = [sys.executable, "-m", "app", "serve", "--port", "0", "--robot", str(robot_file)]
    started = time.perf_counter()
    server = subprocess.Popen(
        [*command, "--db", str(db)], env=env, cwd=ROOT, stdout=subprocess.PIPE, text=True
    )
    seen: dict[str, float] = {}
    try:
        assert server.stdout is not None
        for line in server.stdout:
            if line.startswith("REST API:"):
                seen["rest_s"] = time.perf_counter() - started
                base = line.split()[2]
                answer = httpx.post(f"{base}/ik", json=IK, timeout=300)
                seen["first_ik_s"] = time.perf_counter() - started
                assert answer.status_code == 200, answer.text
            elif line.startswith("Origami Studio:"):
                seen["studio_s"] = time.perf_counter() - started
                break
    finally:
        server.terminate()
        server.wait(60)
    return seen


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--modules", type=int, default=4)
    parser.add_argument("--radius", type=float, default=0.0412, help="tendon radius (m)")
    args = parser.parse_args()
    new = {
        "name": "never-seen",
        "modules": {"count": args.modules, "module": {"radius": args.radius}},
    }
    paper = json.loads((ROOT / "scenes" / "robots" / "origami3.json").read_text())
    print(f"load {os.getloadavg()[0]:.1f}; {args.modules} modules of radius {args.radius} m")
    with tempfile.TemporaryDirectory() as tmp:
        robot_file = Path(tmp) / "never-seen.json"
        robot_file.write_text(json.dumps(new))
        known = first_solve(paper, checkout_env())
        fresh = first_solve(new, checkout_env(ORIGAMI_KERNEL_CACHE=str(Path(tmp) / "a")))
        print(
            f"first solve_ik, fresh process: never-seen robot {fresh['first_solve_s']:.2f} s "
            f"({fresh['status']}, {fresh['compiling']} kernels left compiling, done "
            f"{fresh['background_build_s']:.1f} s later); the paper's arm from the warm cache "
            f"{known['first_solve_s']:.3f} s "
            f"(ratio {fresh['first_solve_s'] / known['first_solve_s']:.0f}x)"
        )
        paper_file = ROOT / "scenes" / "robots" / "origami3.json"
        warm = serve(paper_file, checkout_env(), Path(tmp) / "paper.db")
        cold = serve(
            robot_file,
            checkout_env(ORIGAMI_KERNEL_CACHE=str(Path(tmp) / "b")),
            Path(tmp) / "new.db",
        )
        for label, seen in (("never-seen robot", cold), ("paper's arm, warm cache", warm)):
            print(
                f"serve --robot ({label}): REST {seen['rest_s']:.1f} s, first /ik over HTTP "
                f"{seen['first_ik_s']:.1f} s, studio up {seen['studio_s']:.1f} s after launch"
            )
        print(f"studio ratio never-seen / paper's arm: {cold['studio_s'] / warm['studio_s']:.2f}")


if __name__ == "__main__":
    main()
