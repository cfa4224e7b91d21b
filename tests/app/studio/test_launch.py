"""The studio built on a background thread: what it made is stopped once, a failure reported."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

from app.studio.launch import StudioLaunch

pytestmark = pytest.mark.processes


def test_what_the_build_made_is_closed_once_at_stop() -> None:
    closed: list[str] = []
    failures: list[BaseException] = []
    launch = StudioLaunch(build=lambda: "studio", close=closed.append, on_failure=failures.append)
    launch.start()
    assert launch.ready.wait(30)
    launch.stop()
    launch.stop()
    assert closed == ["studio"] and failures == [] and launch.failed is None


def test_stop_waits_for_a_build_under_way() -> None:
    release = threading.Event()
    closed: list[str] = []

    def slow_build() -> str:
        release.wait(30)
        return "studio"

    launch = StudioLaunch(build=slow_build, close=closed.append, on_failure=lambda exc: None)
    launch.start()
    stopper = threading.Thread(target=launch.stop)
    stopper.start()
    stopper.join(0.2)
    assert stopper.is_alive() and closed == []  # still building: nothing to stop yet
    release.set()
    stopper.join(30)
    assert closed == ["studio"]


def test_stop_without_waiting_leaves_the_build_to_close_what_it_made() -> None:
    release = threading.Event()
    closed = threading.Event()

    def slow_build() -> str:
        release.wait(30)
        return "studio"

    launch = StudioLaunch(
        build=slow_build, close=lambda studio: closed.set(), on_failure=lambda exc: None
    )
    launch.start()
    launch.stop(wait_for_build=False)  # returns while the build is still under way
    assert not closed.is_set() and not launch.ready.is_set()
    release.set()
    assert closed.wait(30)  # the build ended and closed what it made at once


def test_a_failed_build_is_reported_and_nothing_is_closed() -> None:
    failures: list[BaseException] = []
    closed: list[object] = []

    def broken() -> str:
        raise RuntimeError("the bridge did not answer")

    launch = StudioLaunch(build=broken, close=closed.append, on_failure=failures.append)
    launch.start()
    launch.stop()
    assert [str(f) for f in failures] == ["the bridge did not answer"]
    assert isinstance(launch.failed, RuntimeError) and not launch.ready.is_set()
    assert closed == []


def test_stop_before_start_does_nothing() -> None:
    launch = StudioLaunch(build=lambda: "studio", close=lambda s: None, on_failure=lambda e: None)
    launch.stop()
    assert not launch.ready.is_set()


def test_a_process_the_build_starts_lives_until_stop() -> None:
    # The serial link's process dies with the thread that started it (parent-death signal).
    code = "import os, time; from app.process.parent_death import die_with_parent; "
    code += "die_with_parent(os.getppid()); print('up', flush=True); time.sleep(120)"
    children: list[subprocess.Popen[str]] = []

    def start_child() -> subprocess.Popen[str]:
        child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
        children.append(child)
        assert child.stdout is not None and child.stdout.readline() == "up\n"
        return child

    def kill(child: subprocess.Popen[str]) -> None:
        child.kill()
        child.wait(30)

    launch = StudioLaunch(build=start_child, close=kill, on_failure=lambda exc: None)
    launch.start()
    try:
        assert launch.ready.wait(60)
        time.sleep(0.5)
        assert children[0].poll() is None, "the process died when the build ended"
    finally:
        launch.stop()
    assert children[0].poll() is not None
