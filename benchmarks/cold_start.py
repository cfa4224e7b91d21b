"""First use in a fresh process, with the kernel cache disabled vs warm.

Every figure is one fresh Python process (``ORIGAMI_KERNEL_CACHE=off``, then a temporary cache
directory that a first, unmeasured run of the same scenario filled). "first call" is the time
of the operation inside the process after its imports; "process" is the whole process from
launch to exit, imports included.

The server figures come from ``python -m app serve`` on the simulator, used over REST as a user
would: launch until the API answers, the first ``POST /ik``, and an ``ik_batch`` job of 400
targets submitted to the running server (submit to result; the server started its worker
pool at launch), each the median of ``--server-runs`` fresh servers. The server's CPU time
until its first ``/ik`` answer (all its threads, from ``/proc``) moves less with the load of a
shared machine than the wall times do. The method switch and the studio's first paint are
:mod:`method_switch` and :mod:`studio_first_paint`, run the same way.

Both columns run with compiled bytecode (a first, unmeasured process writes it to the run's
temporary directory; ``--no-bytecode`` keeps ``PYTHONDONTWRITEBYTECODE`` as the shell has it).

Run: ``.venv/bin/python benchmarks/cold_start.py [--skip-batch-cli] [--skip-browser]``.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

from _harness import checkout_env, free_port

ROOT = Path(__file__).resolve().parent.parent

_PRELUDE = """
import json, time
from app.scenes.robots import load_robot
robot = load_robot()
"""

_IK = """
from core import Target, solve_ik
target = Target(position=[0.05, 0.0, 0.40], axis=[0.0, 0.0, 1.0])
t0 = time.perf_counter()
solve_ik(robot, target, method={method!r})
first = time.perf_counter() - t0
"""

_GROW = """
from core import grow_to_shape
from core.grow import inverted_s
t0 = time.perf_counter()
grow_to_shape(robot, inverted_s(), method="full", steps=60)
first = time.perf_counter() - t0
"""

_WPI = """
from app.paths.regions import stored_reachable_region
from app.paths.text_strokes import text_strokes
from core import plan_led_path
from core.paths import default_drawing_plane
t0 = time.perf_counter()
plane = default_drawing_plane(robot)
strokes = text_strokes("WPI", stored_reachable_region(robot, plane), height=0.08)
plan_led_path(robot, strokes, plane=plane)
first = time.perf_counter() - t0
"""

_IK_BATCH = """
import tempfile
from pathlib import Path
from app.jobs.kinds import IkBatchParams
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from core import pick_and_place_targets, robot_to_dict
targets = [
    {{"position": t.position.tolist(), "axis": t.axis.tolist()}}
    for t in pick_and_place_targets(robot, steps={count})
]
with tempfile.TemporaryDirectory() as tmp:
    t0 = time.perf_counter()
    store = JobStore(Path(tmp) / "bench.db")
    with JobRunner(store, robot=robot) as runner:
        params = IkBatchParams.model_validate({{"targets": targets}}).model_dump(mode="json")
        job = store.submit("ik_batch", params, robot_to_dict(robot))
        runner.wake()
        while (record := store.get(job)) is not None and record.status not in (
            "done", "failed", "cancelled"
        ):
            time.sleep(0.005)
        first = time.perf_counter() - t0
    assert record is not None and record.status == "done", record
"""

_FINAL = ("done", "failed", "cancelled")

_EPILOGUE = """
print("RESULT " + json.dumps({"first": first}))
"""


_BYTECODE: dict[str, str] = {}
"""Where this run's processes keep their bytecode (set by :func:`_warm_bytecode`)."""

_IMPORTS = "import app.serve, app.jobs.cli, app.studio, app.jobs.kinds.ik_batch, app.paths.regions"


def _env(cache: str) -> dict[str, str]:
    env = checkout_env(ORIGAMI_KERNEL_CACHE=cache, **_BYTECODE)
    if _BYTECODE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def _warm_bytecode(directory: Path) -> None:
    """Give every measured process compiled bytecode, as a user's second run has.

    With ``PYTHONDONTWRITEBYTECODE`` set (as in some shells and CI), each fresh process would
    compile every module from source; that is neither the kernel cache's business nor what a
    user meets. The bytecode goes to ``directory`` (nothing is written next to the sources).
    """
    _BYTECODE["PYTHONPYCACHEPREFIX"] = str(directory)
    subprocess.run([sys.executable, "-c", _IMPORTS], cwd=ROOT, env=_env("off"), check=True)


def _run_snippet(code: str, cache: str) -> tuple[float, float]:
    """(first call s, process s) of ``code`` in a fresh interpreter."""
    source = textwrap.dedent(_PRELUDE) + textwrap.dedent(code) + textwrap.dedent(_EPILOGUE)
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-c", source],
        cwd=ROOT,
        env=_env(cache),
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-2000:])
    line = next(s for s in done.stdout.splitlines() if s.startswith("RESULT "))
    return float(json.loads(line.removeprefix("RESULT "))["first"]), wall


def _run_batch_cli(job_file: Path, db: Path, cache: str) -> tuple[float, float]:
    """``python -m app batch`` end to end (no in-process split: both figures are the process)."""
    db.unlink(missing_ok=True)
    command = [sys.executable, "-m", "app", "batch", str(job_file), "--db", str(db)]
    t0 = time.perf_counter()
    done = subprocess.run(command, cwd=ROOT, env=_env(cache), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-2000:])
    return wall, wall


def _cpu_seconds(pid: int) -> float:
    """CPU time (s) every thread of process ``pid`` has used so far (Linux), else NaN."""
    total = 0
    try:
        for stat in Path(f"/proc/{pid}/task").glob("*/schedstat"):
            total += int(stat.read_text().split()[0])  # ns on a CPU
    except (OSError, ValueError):
        return float("nan")
    return total / 1e9 if total else float("nan")


def _run_server(job_file: Path, tmp: Path, cache: str) -> dict[str, float]:
    """Figures of a fresh ``python -m app serve`` (s): up, first /ik, the server's CPU time
    until then, an ik_batch job."""
    import httpx

    api, studio_port = free_port(), free_port()
    db = tmp / f"serve-{api}.db"
    command = [sys.executable, "-m", "app", "serve", "--api-port", str(api)]
    command += ["--viser-port", str(studio_port), "--db", str(db)]
    job = json.loads(job_file.read_text())
    job["params"]["targets"] = job["params"]["targets"][:400]
    figures: dict[str, float] = {}
    log = (tmp / f"serve-{api}.log").open("w")  # a file: a full pipe would stall the server
    t0 = time.perf_counter()
    server = subprocess.Popen(
        command,
        cwd=ROOT,
        env=_env(cache),
        stdout=subprocess.DEVNULL,
        stderr=log,
        start_new_session=True,  # its workers and compilers too: see _stop_session
    )
    try:
        with httpx.Client(base_url=f"http://127.0.0.1:{api}/api/v1", timeout=300) as client:
            while True:
                try:
                    if client.get("/robot").status_code == 200:
                        break
                except httpx.HTTPError:
                    pass
                if server.poll() is not None or time.perf_counter() - t0 > 600:
                    raise RuntimeError("server did not start")
                time.sleep(0.005)
            figures["up"] = time.perf_counter() - t0
            body = {"target": {"position": [0.05, 0.0, 0.40], "axis": [0, 0, 1]}}
            t1 = time.perf_counter()
            response = client.post("/ik", json={**body, "method": "cost3"})
            for _ in range(10):  # 503: compiling took longer than the request timeout; retry
                if response.status_code != 503:
                    break
                figures["ik_503"] = figures.get("ik_503", 0.0) + 1.0
                response = client.post("/ik", json={**body, "method": "cost3"})
            response.raise_for_status()
            figures["ik"] = time.perf_counter() - t1
            figures["ik_after_start"] = time.perf_counter() - t0
            figures["ik_cpu"] = _cpu_seconds(server.pid)  # steadier than wall time under load
            t1 = time.perf_counter()
            job_id = client.post("/jobs", json=job).json()["id"]
            while client.get(f"/jobs/{job_id}").json()["status"] not in _FINAL:
                time.sleep(0.005)
            client.get(f"/jobs/{job_id}/result").raise_for_status()
            figures["job"] = time.perf_counter() - t1
    finally:
        server.terminate()
        try:
            server.wait(timeout=30)
        except subprocess.TimeoutExpired:
            server.kill()
        _stop_session(server.pid)
        log.close()
    return figures


def _stop_session(session: int) -> None:
    """Kill what is left of a stopped server's session and wait until it is gone.

    A server stopped while its workers still compile (cache off) leaves them and their gcc
    running for a second or two; the next server measured would share the cores with them.
    """
    try:
        os.killpg(session, signal.SIGKILL)
    except ProcessLookupError:
        return
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.killpg(session, 0)
        except ProcessLookupError:
            return
        time.sleep(0.02)


def _run_benchmark(script: str, args: list[str], cache: str) -> str:
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / script), *args],
        cwd=ROOT,
        env=_env(cache),
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(done.stderr[-2000:])
    return done.stdout


def _first_paint(cache: str) -> tuple[float, float]:
    """(studio, bare scene) median first paint (s) of one ``studio_first_paint`` run."""
    out = _run_benchmark("studio_first_paint.py", ["--rounds", "1"], cache)
    medians = {}
    for line in out.splitlines():
        parts = line.split()
        if "median" in parts:
            medians[" ".join(parts[: parts.index("median")])] = float(
                parts[parts.index("median") + 1]
            )
    return medians["studio"], medians["bare viser scene"]


def main() -> None:
    parser = argparse.ArgumentParser(
        description="First use in a fresh process: kernel cache off vs warm."
    )
    parser.add_argument("--skip-batch-cli", action="store_true", help="skip app batch (1,000)")
    parser.add_argument(
        "--skip-browser", action="store_true", help="skip the studio's first paint (Chromium)"
    )
    parser.add_argument(
        "--serve-only",
        action="store_true",
        help="only the server's figures (launch -> API answers, first /ik, ik_batch job)",
    )
    parser.add_argument(
        "--server-runs",
        type=int,
        default=3,
        help="fresh servers per column; their median is reported (default 3)",
    )
    parser.add_argument(
        "--no-bytecode",
        action="store_true",
        help="keep PYTHONDONTWRITEBYTECODE as set: every process compiles the sources again",
    )
    args = parser.parse_args()
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="cold-start-") as tmp:
        cache = str(Path(tmp) / "kernels")
        if not args.no_bytecode:
            _warm_bytecode(Path(tmp) / "bytecode")
        job_file = Path(tmp) / "job.json"
        targets_code = (
            "from app.scenes.robots import load_robot; from core import pick_and_place_targets;"
            "import json; r = load_robot(); print(json.dumps([{'position': t.position.tolist(),"
            " 'axis': t.axis.tolist()} for t in pick_and_place_targets(r, steps=1000)]))"
        )
        targets = subprocess.run(
            [sys.executable, "-c", targets_code],
            cwd=ROOT,
            env=_env("off"),
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        job_file.write_text(
            json.dumps({"kind": "ik_batch", "params": {"targets": json.loads(targets)}})
        )
        db = Path(tmp) / "batch.db"

        scenarios: list[tuple[str, object]] = (
            []
            if args.serve_only
            else [
                (f"solve_ik {m} (position+axis)", _IK.format(method=m))
                for m in ("dls", "cost3", "cost2")
            ]
        )
        scenarios += (
            []
            if args.serve_only
            else [
                ("grow_to_shape full, 60 steps", _GROW),
                ('"WPI" LED plan (plan_led_path)', _WPI),
                ("ik_batch 400, new JobRunner (pool spawn)", _IK_BATCH.format(count=400)),
            ]
        )
        if not args.skip_batch_cli and not args.serve_only:
            scenarios.append(("python -m app batch, 1,000 targets", None))

        rows = []
        for label, code in scenarios:

            def run(cache_setting: str, code: object = code) -> tuple[float, float]:
                if code is None:
                    return _run_batch_cli(job_file, db, cache_setting)
                assert isinstance(code, str)
                return _run_snippet(code, cache_setting)

            cold = run("off")
            run(cache)  # fills the cache (unmeasured)
            warm = run(cache)
            rows.append((label, cold, warm))
            print(f"  {label:<40} off {cold[0]:7.3f} s   cached {warm[0]:7.3f} s", flush=True)

        # The server as a user meets it: the median of --server-runs fresh servers each.
        def servers(cache_setting: str) -> dict[str, float]:
            runs = [
                _run_server(job_file, Path(tmp), cache_setting) for _ in range(args.server_runs)
            ]
            keys = {key for run in runs for key in run}
            return {key: statistics.median(run.get(key, 0.0) for run in runs) for key in keys}

        server_off = servers("off")
        _run_server(job_file, Path(tmp), cache)  # fills the cache (unmeasured)
        server_cached = servers(cache)
        extra = [
            ("serve: launch -> API answers", "up"),
            ("serve: first POST /ik cost3", "ik"),
            ("serve: launch -> first /ik answered", "ik_after_start"),
            ("serve: CPU time until first /ik", "ik_cpu"),
            ("serve: ik_batch 400 job (REST)", "job"),
        ]
        for name, figures in (("off", server_off), ("cached", server_cached)):
            if figures.get("ik_503"):
                print(f"  serve ({name}): first /ik answered 503 {figures['ik_503']:.0f}x first")
        for label, key in extra:
            cold, warm = server_off[key], server_cached[key]
            rows.append((label, (cold, float("nan")), (warm, float("nan"))))
            print(f"  {label:<40} off {cold:7.3f} s   cached {warm:7.3f} s", flush=True)

        if not args.serve_only:
            sys.path.insert(0, str(ROOT / "benchmarks"))
            import method_switch

            try:
                switch_off = method_switch.measure("off")
                method_switch.measure(cache)  # fills the cache (unmeasured)
                switch_cached = method_switch.measure(cache)
            except RuntimeError as exc:  # one failed scenario must not lose the whole table
                print(f"  method switch failed: {str(exc)[-500:]}", flush=True)
                switch_off = switch_cached = {"baseline": float("nan"), "switches": []}
            for label, key in (
                ("studio: longest frame, method switch", "switch"),
                ("studio: longest frame, no switch", "baseline"),
            ):
                cold, warm = (
                    (
                        max((s["longest"] for s in run["switches"]), default=float("nan"))
                        if key == "switch"
                        else run[key]
                    )
                    for run in (switch_off, switch_cached)
                )
                rows.append((label, (cold, float("nan")), (warm, float("nan"))))
                print(f"  {label:<40} off {cold:7.3f} s   cached {warm:7.3f} s", flush=True)

        if not args.skip_browser and not args.serve_only:
            try:
                paint_off = _first_paint("off")
                _first_paint(cache)  # fills the cache (unmeasured)
                paint_cached = _first_paint(cache)
            except (RuntimeError, KeyError) as exc:
                print(f"  first paint failed: {str(exc)[-500:]}", flush=True)
                paint_off = paint_cached = (float("nan"), float("nan"))
            for label, index in (("studio: first paint", 0), ("bare viser scene: first paint", 1)):
                cold, warm = paint_off[index], paint_cached[index]
                rows.append((label, (cold, float("nan")), (warm, float("nan"))))
                print(f"  {label:<40} off {cold:7.3f} s   cached {warm:7.3f} s", flush=True)
            rows.append(
                (
                    "studio / bare first paint (ratio)",
                    (paint_off[0] / paint_off[1], float("nan")),
                    (paint_cached[0] / paint_cached[1], float("nan")),
                )
            )

    load = ", ".join(
        f"{a:.2f} -> {b:.2f}" for a, b in zip(load_before, os.getloadavg(), strict=True)
    )
    print("\nFirst use in a fresh process (2-core machine), kernel cache off vs warm:")
    print(f"load average (1, 5, 15 min) before -> after: {load}")
    print(
        "bytecode: "
        + ("compiled from source in every process" if args.no_bytecode else "warm in both columns")
    )
    header = (
        f"{'scenario':<40} {'first call, off':>16} {'first call, cached':>19} "
        f"{'process, off':>13} {'process, cached':>16}"
    )
    print(header)
    print("-" * len(header))
    for label, cold, warm in rows:
        unit = "x" if "ratio" in label else "s"
        process = (
            f"{cold[1]:11.2f} s {warm[1]:14.2f} s" if cold[1] == cold[1] else f"{'':13} {'':16}"
        )
        print(f"{label:<40} {cold[0]:14.3f} {unit} {warm[0]:17.3f} {unit} {process}")


if __name__ == "__main__":
    main()
