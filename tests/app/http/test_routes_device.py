"""/api/v1/device: the studio's device over REST, on the real serial path (link process, pty,
emulated bridge): state with reasons, stop, reset refused (409) while the cause persists,
homing after a bridge restart, and the same state as the studio's."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from origami_testing import PATIENT_LINK, PATIENT_WATCHDOG, RunningStudio, api_client, wait_for

from app.devices.emulator import EmulatedBridge
from app.devices.link_process import LinkProcessDevice
from app.devices.simulator import SimulatorDevice
from app.http import create_api
from app.live import StudioController
from core import Robot

pytestmark = pytest.mark.processes

ROBOT = Robot()
TARGET = {"position": [0.01, 0.0, 0.3]}


def codes(body: dict) -> set[str]:
    return {reason["code"] for reason in body["why"]}


@pytest.fixture
def bridge(tmp_path: Path) -> Iterator[EmulatedBridge]:
    with EmulatedBridge(ROBOT, link_path=tmp_path / "ttyEMU0", watchdog=PATIENT_WATCHDOG) as em:
        yield em


@pytest.fixture
def client(tmp_path: Path, bridge: EmulatedBridge) -> Iterator[httpx.Client]:
    device = LinkProcessDevice(ROBOT, port=bridge.port, **PATIENT_LINK)
    controller = StudioController(ROBOT, device)
    controller.start()
    app = create_api(robot=ROBOT, db_path=tmp_path / "s.db", studio=controller)
    try:
        with api_client(app) as c:
            yield c
    finally:
        controller.close()


def test_device_reports_kind_link_firmware_and_modules(client: httpx.Client) -> None:
    body = client.get("/api/v1/device").json()
    assert body["kind"] == "serial" and body["connected"] and not body["estopped"], body["why"]
    assert body["firmware"] == "1.1" and body["watchdog_ms"] == PATIENT_WATCHDOG * 1000
    assert body["modules"] == ["0x10", "0x11", "0x12"]
    assert body["link"]["replies"] > 0 and body["link"]["link_losses"] == 0


def test_stop_refuses_targets_and_reset_clears_it(client: httpx.Client) -> None:
    stopped = client.post("/api/v1/device/stop")
    assert stopped.status_code == 200
    assert stopped.json()["estopped"] and codes(stopped.json()) == {"estop"}
    studio = client.get("/api/v1/studio/state").json()["device"]
    assert studio["estopped"] and studio["why"] == stopped.json()["why"]  # one state
    refused = client.post("/api/v1/studio/target", json=TARGET)
    assert refused.status_code == 409 and "E-stop active" in refused.json()["detail"]
    reset = client.post("/api/v1/device/reset")
    assert reset.status_code == 200 and not reset.json()["estopped"]
    assert client.post("/api/v1/studio/target", json=TARGET).status_code == 200


def test_reset_is_refused_while_the_link_is_down_and_needed_after_it_returns(
    client: httpx.Client, bridge: EmulatedBridge
) -> None:
    bridge.unplug()
    body = wait_for(
        lambda: (b := client.get("/api/v1/device").json()) and not b["connected"] and b,
        what="the link loss over REST",
    )
    assert body["estopped"] and {"link_lost", "disconnected"} <= codes(body)
    assert client.post("/api/v1/studio/target", json=TARGET).status_code == 409
    refused = client.post("/api/v1/device/reset")
    assert refused.status_code == 409 and "is down" in refused.json()["detail"]
    bridge.replug()
    wait_for(lambda: client.get("/api/v1/device").json()["connected"], what="the reconnect")
    body = client.get("/api/v1/device").json()
    assert body["estopped"] and "link_lost" in codes(body)
    assert client.post("/api/v1/studio/target", json=TARGET).status_code == 409
    assert client.post("/api/v1/device/reset").status_code == 200
    assert not client.get("/api/v1/device").json()["estopped"]


def test_a_missing_module_refuses_the_reset_with_the_reason(
    client: httpx.Client, bridge: EmulatedBridge
) -> None:
    bridge.set_faults(dead_modules={1})
    wait_for(lambda: client.get("/api/v1/device").json()["estopped"], what="the fault stop")
    refused = client.post("/api/v1/device/reset")
    assert refused.status_code == 409 and "Module 1 is not responding" in refused.json()["detail"]
    bridge.set_faults(dead_modules=set())
    wait_for(
        lambda: client.post("/api/v1/device/reset").status_code == 200, what="a reset to succeed"
    )


def test_a_restarted_bridge_refuses_motion_until_the_arm_is_homed_and_reset(
    client: httpx.Client, bridge: EmulatedBridge
) -> None:
    assert client.get("/api/v1/device").json()["needs_homing"] is False
    bridge.restart()  # a power blip: the arm stays, its counts restart at 0
    body = wait_for(
        lambda: (b := client.get("/api/v1/device").json()) and b["needs_homing"] and b,
        what="needs_homing over REST",
    )
    assert body["estopped"] and "needs_homing" in codes(body) and body["connected"]
    refused = client.post("/api/v1/studio/target", json=TARGET)
    assert (
        refused.status_code == 409 and "confirm it (Confirm home pose)" in refused.json()["detail"]
    )
    refused = client.post("/api/v1/device/reset")
    assert refused.status_code == 409 and "The bridge restarted" in refused.json()["detail"]
    homed = client.post("/api/v1/device/home")
    assert homed.status_code == 200, homed.text
    assert not homed.json()["needs_homing"] and homed.json()["estopped"]
    assert client.post("/api/v1/studio/target", json=TARGET).status_code == 409
    assert client.post("/api/v1/device/reset").status_code == 200
    assert client.post("/api/v1/studio/target", json=TARGET).status_code == 200


def test_homing_is_refused_while_the_arm_may_move(client: httpx.Client) -> None:
    refused = client.post("/api/v1/device/home")
    assert refused.status_code == 409 and "press the e-stop first" in refused.json()["detail"]
    assert not client.get("/api/v1/device").json()["estopped"]


def test_the_simulator_and_no_studio(tmp_path: Path) -> None:
    controller = StudioController(ROBOT, SimulatorDevice(ROBOT))
    app = create_api(robot=ROBOT, db_path=tmp_path / "s.db", studio=controller)
    with api_client(app) as client:
        body = client.get("/api/v1/device").json()
        assert body["kind"] == "sim" and not body["estopped"] and body["link"] is None
        assert codes(client.post("/api/v1/device/stop").json()) == {"estop"}
        assert not client.post("/api/v1/device/reset").json()["estopped"]
        refused = client.post("/api/v1/device/home")
        assert refused.status_code == 409 and "no encoders" in refused.json()["detail"]
    bare = create_api(robot=ROBOT, db_path=tmp_path / "b.db")
    with api_client(bare) as client:
        assert client.get("/api/v1/device").status_code == 503
        assert client.post("/api/v1/device/reset").status_code == 503


def test_the_studio_shows_the_state_rest_reports(
    tmp_path: Path, bridge: EmulatedBridge, running_studio: RunningStudio
) -> None:
    device = LinkProcessDevice(ROBOT, port=bridge.port, **PATIENT_LINK)
    with running_studio(device=device, start=True) as studio:
        app = create_api(robot=ROBOT, db_path=tmp_path / "s.db", studio=studio.controller)
        with api_client(app) as client:
            bridge.unplug()
            wait_for(lambda: not client.get("/api/v1/device").json()["connected"], what="loss")
            why = client.get("/api/v1/device").json()["why"]
            wait_for(
                lambda: all(r["text"] in studio.device_readout.content for r in why),
                what="the studio's device line to give the same reasons",
            )
            assert "e-stop **ACTIVE**" in studio.device_readout.content
            bridge.replug()
            wait_for(lambda: client.get("/api/v1/device").json()["connected"], what="link")
            assert client.post("/api/v1/device/reset").status_code == 200
            wait_for(
                lambda: "e-stop **off**" in studio.device_readout.content,
                what="the studio to show the reset",
            )


def test_the_studio_shows_needs_homing_until_the_arm_is_homed(
    tmp_path: Path, bridge: EmulatedBridge, running_studio: RunningStudio
) -> None:
    device = LinkProcessDevice(ROBOT, port=bridge.port, **PATIENT_LINK)
    with running_studio(device=device, start=True) as studio:
        app = create_api(robot=ROBOT, db_path=tmp_path / "s.db", studio=studio.controller)
        with api_client(app) as client:
            assert studio.confirm_home is not None  # a device with encoders gets the button
            bridge.restart()
            wait_for(
                lambda: "**needs homing**" in studio.device_readout.content,
                what="the studio's device line to ask for homing",
            )
            why = client.get("/api/v1/device").json()["why"]
            assert all(r["text"] in studio.device_readout.content for r in why)
            assert client.post("/api/v1/device/home").status_code == 200
            wait_for(
                lambda: "**needs homing**" not in studio.device_readout.content,
                what="the device line after homing",
            )
    with running_studio() as studio:
        assert studio.confirm_home is None  # the simulator has no encoders to home
