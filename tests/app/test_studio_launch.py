"""The studio built on a background thread: what it made is stopped once, a failure reported."""

from __future__ import annotations

import threading

from app.studio_launch import StudioLaunch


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
