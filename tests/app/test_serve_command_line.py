"""Starting the server as the README says: ``make run ARGS="..."`` passes its options to
``python -m app serve``, which prints the studio's and the API's addresses; without ``--db``
the job database is in the user's data directory, wherever the server is started from."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import httpx
import pytest
from origami_testing import served_url, serving

from app.resources import PROJECT_ROOT, default_job_database
from core.kernel_cache import CACHE_ENV, cache_directory

pytestmark = pytest.mark.processes


def _printed_addresses(printed: str, base: str) -> list[str]:
    """The lines that name an address (``base``: ``http://127.0.0.1:port``), as the README
    quotes them."""
    assert f"Origami Studio: {base}/studio/" in printed.splitlines(), printed
    assert f"REST API:       {base}/api/v1  (docs: {base}/docs)" in printed.splitlines(), printed
    return [line for line in printed.splitlines() if "http://" in line]


def test_make_run_passes_args_to_the_server(tmp_path: Path) -> None:
    make = shutil.which("make")
    if make is None:
        pytest.skip("needs make")
    db = tmp_path / "chosen" / "jobs.db"
    options = f"--port 0 --db {db}"  # 0: a port of the server's choosing, not the default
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
        base = served_url(out)
        assert not base.endswith(":8000")  # the --port given
        robot = httpx.get(f"{base}/api/v1/robot", timeout=60)
        assert robot.status_code == 200
        assert db.is_file()  # the job database given, not the default one
        assert len(_printed_addresses(out.read_text(), base)) == 2


@pytest.mark.parametrize("xdg", ["unset", "set"])
def test_the_default_job_database_is_in_the_users_data_directory(tmp_path: Path, xdg: str) -> None:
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
    command = [sys.executable, "-m", "app", "serve", "--port", "0"]
    with serving(command, tmp_path, cwd=elsewhere, env=env) as (_, out, _err):
        base = served_url(out)
        assert httpx.get(f"{base}/api/v1/jobs", timeout=60).status_code == 200
        assert expected.is_file()
        assert list(elsewhere.iterdir()) == []  # nothing where it was started
        _printed_addresses(out.read_text(), base)


def test_a_relative_xdg_data_home_is_ignored(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setenv("XDG_DATA_HOME", "relative/data")  # the XDG spec: not a valid value
    expected = tmp_path / ".local" / "share" / "origami-studio" / "studio.db"
    assert default_job_database() == expected
