"""The reachable region stored beside the compiled kernels: same result as sampling it, reused
by later calls, a damaged file sampled again, nothing stored with the cache off."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.paths.regions import stored_reachable_region
from core import Robot
from core.kernel_cache import CACHE_ENV, clear_cache
from core.paths import ReachableRegion, default_drawing_plane, reachable_region

ROBOT = Robot()


def _assert_same(a: ReachableRegion, b: ReachableRegion) -> None:
    np.testing.assert_array_equal(a.u, b.u)
    np.testing.assert_array_equal(a.v, b.v)
    np.testing.assert_array_equal(a.reachable, b.reachable)
    assert a.rectangle == b.rectangle and a.spacing == b.spacing


def _stored(directory: Path) -> list[Path]:
    return sorted(directory.glob("reachable_region-*.npz"))


def test_a_stored_region_equals_the_sampled_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    plane = default_drawing_plane(ROBOT)
    sampled = reachable_region(ROBOT, plane)
    _assert_same(stored_reachable_region(ROBOT, plane), sampled)
    (file,) = _stored(tmp_path)
    # A second directory holding a copy: loaded from the file, not sampled.
    other = tmp_path / "copy"
    other.mkdir()
    (other / file.name).write_bytes(file.read_bytes())
    monkeypatch.setenv(CACHE_ENV, str(other))
    _assert_same(stored_reachable_region(ROBOT, plane), sampled)
    clear_cache(tmp_path)  # what `python -m app kernels clear` does
    assert not _stored(tmp_path)


def test_a_damaged_file_is_sampled_again_and_replaced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    plane = default_drawing_plane(ROBOT)
    first = tmp_path / "first"
    monkeypatch.setenv(CACHE_ENV, str(first))
    stored_reachable_region(ROBOT, plane)
    (file,) = _stored(first)
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    (damaged / file.name).write_bytes(b"not a region")
    monkeypatch.setenv(CACHE_ENV, str(damaged))
    region = stored_reachable_region(ROBOT, plane)
    _assert_same(region, reachable_region(ROBOT, plane))
    assert "sampling it again" in caplog.text
    assert (damaged / file.name).read_bytes() == file.read_bytes()


def test_nothing_is_stored_with_the_cache_off(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(CACHE_ENV, "off")
    monkeypatch.chdir(tmp_path)
    plane = default_drawing_plane(ROBOT)
    _assert_same(stored_reachable_region(ROBOT, plane), reachable_region(ROBOT, plane))
    assert not list(tmp_path.rglob("*.npz"))
