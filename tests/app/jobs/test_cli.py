"""``python -m app batch``: in-process and against a running server."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from origami_testing import http

from app.http import create_api
from app.http.local_server import serve_in_thread
from app.jobs.cli import main
from core import Robot

pytestmark = pytest.mark.processes

SWEEP = {"kind": "sweep", "params": {"preset_steps": 8, "methods": ["cost3"]}}


def test_in_process_run_writes_the_result(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    job_file = tmp_path / "sweep.json"
    job_file.write_text(json.dumps(SWEEP))
    db = tmp_path / "jobs.db"
    assert main([str(job_file), "--db", str(db)]) == 0
    result = json.loads((tmp_path / "sweep.result.json").read_text())
    assert [p["method"] for p in result["points"]] == ["cost3"]
    err = capsys.readouterr().err
    assert "100.0%" in err and "result written" in err
    assert db.exists()


def test_bad_job_files_exit_2_with_a_message(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    job_file = tmp_path / "bad.json"
    job_file.write_text(json.dumps({"kind": "ik_batch", "params": {"targets": []}}))
    assert main([str(job_file), "--db", str(tmp_path / "jobs.db")]) == 2
    assert "params.targets" in capsys.readouterr().err
    job_file.write_text("{oops")
    assert main([str(job_file)]) == 2
    assert "cannot read job file" in capsys.readouterr().err


def test_server_run_writes_csv_and_png(tmp_path: Path) -> None:
    job_file = tmp_path / "sweep.json"
    job_file.write_text(json.dumps(SWEEP))
    app = create_api(robot=Robot(), db_path=tmp_path / "server.db", max_workers=1)
    with serve_in_thread(app) as url:
        assert main([str(job_file), "--server", url, "--out", str(tmp_path / "s.csv")]) == 0
        assert main([str(job_file), "--server", url, "--format", "png"]) == 0
        jobs = http.get(f"{url}/api/v1/jobs").json()["jobs"]
    assert (tmp_path / "s.csv").read_text().startswith("method,")
    assert (tmp_path / "sweep.result.png").read_bytes()[:4] == b"\x89PNG"
    assert len(jobs) == 2 and {j["status"] for j in jobs} == {"done"}


def test_a_one_chunk_job_runs_in_this_process(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import multiprocessing
    import threading

    from core import pick_and_place_targets

    robot = Robot()
    targets = [
        {"position": t.position.tolist(), "axis": list(t.axis if t.axis is not None else ())}
        for t in pick_and_place_targets(robot, steps=30)
    ]
    job_file = tmp_path / "batch.json"
    job_file.write_text(json.dumps({"kind": "ik_batch", "params": {"targets": targets}}))
    before = {child.pid for child in multiprocessing.active_children()}
    seen_children: list[int] = []
    done = threading.Event()

    def watch() -> None:
        while not done.wait(0.01):
            children = {child.pid for child in multiprocessing.active_children()}
            seen_children.append(len(children - before))

    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        assert main([str(job_file), "--db", str(tmp_path / "jobs.db")]) == 0
    finally:
        done.set()
        watcher.join()
    assert max(seen_children, default=0) == 0  # no worker pool was spawned
    result = json.loads((tmp_path / "batch.result.json").read_text())
    assert len(result["results"]) == 30
    assert "result written" in capsys.readouterr().err


def test_an_ik_batch_run_loads_only_what_it_runs(tmp_path: Path) -> None:
    """A fresh ``python -m app batch`` of IK targets imports neither the server, the studio
    nor the other job kinds (a user waits for every module a fresh process imports)."""
    import subprocess
    import sys

    job_file = tmp_path / "batch.json"
    target = {"position": [0.05, 0.0, 0.40], "axis": [0.0, 0.0, 1.0]}
    job_file.write_text(json.dumps({"kind": "ik_batch", "params": {"targets": [target] * 3}}))
    code = (
        "import sys; from app.__main__ import main; "
        f"rc = main(['batch', {str(job_file)!r}, '--db', {str(tmp_path / 'jobs.db')!r}]); "
        "print(' '.join(sorted(sys.modules))); sys.exit(rc)"
    )
    root = Path(__file__).resolve().parents[3]
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr[-2000:]
    modules = set(done.stdout.split())
    assert "app.jobs.kinds.ik_batch" in modules
    unexpected = {"fastapi", "viser", "app.http", "app.studio", "app.jobs.kinds.draw"}
    unexpected |= {"app.jobs.kinds.grow", "app.jobs.kinds.workspace", "app.schemas.grow"}
    assert not unexpected & modules, sorted(unexpected & modules)
    assert len(json.loads((tmp_path / "batch.result.json").read_text())["results"]) == 3
