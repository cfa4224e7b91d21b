"""Starting the server as the README says: ``make run ARGS="..."`` passes its options to
``python -m app serve``, which prints the studio's and the API's addresses; without ``--db``
the job database is in the user's data directory, wherever the server is started from."""

from __future__ import annotations

import os
import shutil
import sys
from collections.abc import Callable
from pathlib import Path

import httpx
import pytest
from origami_testing import serving

from app.resources import PROJECT_ROOT, default_job_database
from core.kernel_cache import CACHE_ENV, cache_directory

pytestmark = pytest.mark.processes


def _printed_addresses(printed: str, port: int) -> list[str]:
    """The lines that name an address, as the README quotes them."""
    base = f"http://127.0.0.1:{port}"
    assert f"Origami Studio: {base}/studio/" in printed.splitlines(), printed
    assert f"REST API:       {base}/api/v1  (docs: {base}/docs)" in printed.splitlines(), printed
    return [line for line in printed.splitlines() if "http://" in line]


def test_make_run_passes_args_to_the_server(tmp_path: Path, free_port: Callable[[], int]) -> None:
    make = shutil.which("make")
    if make is None:
        pytest.skip("needs make")
    port, db = free_port(), tmp_path / "chosen" / "jobs.db"
    options = f"--port {port} --viser-port {free_port()} --db {db}"
    command = [
        make,
        "--no-print-directory",
        "-C",
        str(PROJECT_ROOT),
        f"BIN={Path(sys.executable).parent}",  # the interpreter running the tests
        "--old-file=.venv/.installed",  # installed and built already: only run
        "--old-file=.venv/.kernels",
        "run",
        f"ARGS={options}",
    ]
    with serving(command, tmp_path) as (_, out, _err):
        robot = httpx.get(f"http://127.0.0.1:{port}/api/v1/robot", timeout=60)
        assert robot.status_code == 200
        assert db.is_file()  # the job database given, not the default one
        assert len(_printed_addresses(out.read_text(), port)) == 2


@pytest.mark.parametrize("xdg", ["unset", "set"])
def test_the_default_job_database_is_in_the_users_data_directory(
    tmp_path: Path, free_port: Callable[[], int], xdg: str
) -> None:
    home, elsewhere = tmp_path / "home", tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "XDG_DATA_HOME"}
    env["HOME"] = str(home)
    env[CACHE_ENV] = str(cache_directory() or "off")  # the kernels cached already
    env["PYTHONPATH"] = str(PROJECT_ROOT)
    expected = home / ".local" / "share" / "origami-studio" / "studio.db"
    if xdg == "set":
        env["XDG_DATA_HOME"] = str(tmp_path / "xdg")
        expected = tmp_path / "xdg" / "origami-studio" / "studio.db"
    port = free_port()
    command = [sys.executable, "-m", "app", "serve", "--port", str(port)]
    command += ["--viser-port", str(free_port())]
    with serving(command, tmp_path, cwd=elsewhere, env=env) as (_, out, _err):
        assert httpx.get(f"http://127.0.0.1:{port}/api/v1/jobs", timeout=60).status_code == 200
        assert expected.is_file()
        assert list(elsewhere.iterdir()) == []  # nothing where it was started
        _printed_addresses(out.read_text(), port)


def test_a_relative_xdg_data_home_is_ignored(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_DATA_HOME", "relative/data")  # the XDG spec: not a valid value
    expected = tmp_path / ".local" / "share" / "origami-studio" / "studio.db"
    assert default_job_database() == expected
