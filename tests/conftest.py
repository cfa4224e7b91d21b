"""Shared fixtures: the paper's robot, an empty kernel cache, a small file system, and a
running studio."""

from __future__ import annotations

import multiprocessing
import subprocess
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
from origami_testing import RunningStudio
from simavr_bridge import (
    BridgeUnderTest,
    FirmwareBuild,
    SimavrBridge,
    build_firmware,
    missing_toolchain,
)

from core.robot import Robot

if TYPE_CHECKING:
    from app.studio.studio import Studio


@pytest.fixture(autouse=True, scope="module")
def _request_workers_end_with_their_module() -> Iterator[None]:
    """An API used without its lifespan (a bare ``TestClient``) starts its request workers on
    the first heavy request and never shuts them down: stop them when the test module ends,
    so they neither pile up over the session nor count as a later test's worker processes."""
    yield
    for child in multiprocessing.active_children():
        if child.name == "compute-worker":
            child.kill()
            child.join(timeout=5.0)


@pytest.fixture(autouse=True, scope="session")
def _user_data_in_a_temporary_directory(
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[None]:
    """``XDG_DATA_HOME`` points into the session's temporary directory: a server started
    without ``--db`` (the servers the tests start pass one) keeps its job database there, not
    in the user's own data directory. Processes the tests start inherit it."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("XDG_DATA_HOME", str(tmp_path_factory.mktemp("xdg-data")))
        yield


@pytest.fixture(scope="session")
def robot() -> Robot:
    """The paper's robot (Santoso & Onal, Table 1)."""
    return Robot()


@pytest.fixture
def empty_kernel_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A kernel cache of this test's own, empty (every kernel a miss, compiled by gcc in the
    background); skips without gcc. Waits for the background builds at the end, so that none
    runs on into the next test."""
    from core.kernel_cache import CACHE_ENV, compiler_version, wait_for_builds

    if compiler_version() is None:
        pytest.skip("needs gcc")
    cache = tmp_path / "kernels"
    monkeypatch.setenv(CACHE_ENV, str(cache))
    yield cache
    wait_for_builds(600.0)


@pytest.fixture
def small_filesystem(tmp_path: Path) -> Iterator[Callable[[int], Path]]:
    """``small_filesystem(kib)`` -> the directory of a new tmpfs of ``kib`` KiB under
    ``tmp_path``: a real filesystem that fills up. Unmounted at the end; skips where mounting
    is not permitted (it needs root, as the CI has)."""
    mounted: list[Path] = []

    def mount(kib: int) -> Path:
        directory = tmp_path / f"tmpfs{len(mounted)}"
        directory.mkdir()
        command = ["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(directory)]
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=30)
        except FileNotFoundError:
            pytest.skip("no mount command to make a small filesystem with")
        if done.returncode != 0:
            pytest.skip(f"mounting a small tmpfs is not permitted here: {done.stderr.strip()}")
        mounted.append(directory)
        return directory

    try:
        yield mount
    finally:
        for directory in reversed(mounted):
            # SQLite connections of finished threads close when collected: files may be open.
            if subprocess.run(["umount", str(directory)], capture_output=True).returncode:
                subprocess.run(["umount", "--lazy", str(directory)], check=True)


@contextmanager
def _running_studio(
    *,
    robot: Robot | None = None,
    device: Any = None,
    scene_name: str = "default",
    start: bool = False,
    work_file: Path | None = None,
) -> Iterator[Studio]:
    from app.devices.simulator import SimulatorDevice
    from app.live import StudioController
    from app.studio.studio import Studio

    robot = robot or Robot()
    controller = StudioController(robot, device or SimulatorDevice(robot))
    studio = Studio(controller, port=0, scene_name=scene_name, work_file=work_file)
    if start:
        controller.start()
    try:
        yield studio
    finally:
        studio.feedback_panel.close()
        controller.close()
        studio.stop()


@pytest.fixture(scope="session")
def running_studio() -> RunningStudio:
    """``with running_studio(robot=..., device=..., scene_name=..., start=..., work_file=...)
    as studio:`` a real viser studio on a free port, on the simulator unless ``device`` is
    given; ``start`` runs its control loop; ``work_file`` keeps its work. Everything is
    stopped on exit."""
    return _running_studio


@pytest.fixture(scope="session")
def firmware_build(tmp_path_factory: pytest.TempPathFactory) -> FirmwareBuild:
    """Both sketches built for their MCUs (avr-gcc) and the simavr harness, once a session;
    skips (with the missing packages named) where the AVR toolchain or simavr is absent."""
    why = missing_toolchain()
    if why is not None:
        pytest.skip(why)
    return build_firmware(tmp_path_factory.mktemp("avr-firmware"))


@pytest.fixture
def firmware_bridge(firmware_build: FirmwareBuild, tmp_path: Path) -> Iterator[SimavrBridge]:
    """The compiled bridge firmware running in simavr, its UART on a pty behind
    ``tmp_path / "ttyFW0"``, three module boards on its I2C bus."""
    with SimavrBridge(firmware_build, Robot(), link_path=tmp_path / "ttyFW0") as bridge:
        yield bridge


@pytest.fixture(params=["emulator", "firmware"])
def bridge(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[BridgeUnderTest]:
    """A bridge on a pty for the default robot: the Python emulator, then the compiled
    firmware in simavr (:func:`firmware_bridge`): a test using it runs against both."""
    if request.param == "firmware":
        yield request.getfixturevalue("firmware_bridge")
        return
    from app.devices.emulator import EmulatedBridge

    with EmulatedBridge(Robot(), link_path=tmp_path / "ttyEMU0") as emulated:
        yield emulated
