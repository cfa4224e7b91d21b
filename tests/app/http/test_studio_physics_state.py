"""/api/v1/studio/state on the physics twin: its kind and the tip it measures; its payload and
its reset over REST."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import api_client, wait_for

from app.devices.physics import PhysicsDevice, twin_options
from app.http import create_api
from app.live.controller import StudioController
from app.scenes.scene import load_scene
from core import Robot
from core.kinematics import forward_kinematics

pytestmark = pytest.mark.processes


def test_state_carries_the_physics_kind_and_the_measured_tip(tmp_path: Path, robot: Robot) -> None:
    start = robot.straight_tendons(extension=0.05)
    controller = StudioController(robot, PhysicsDevice(robot, initial=start))
    controller.start()
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    try:
        with api_client(app) as client:
            device = wait_for(
                lambda: (
                    (d := client.get("/api/v1/studio/state").json()["device"])["connected"] and d
                ),
                what="the physics device to connect",
            )
            assert device["kind"] == "physics"
            tip = device["measured_tip"]
            rotation = np.array(tip["rotation"])
            assert rotation.shape == (3, 3)
            assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6)
            model = forward_kinematics(robot, start)
            # Upright under gravity: within a few millimetres of the model's straight arm.
            assert np.linalg.norm(np.array(tip["position"]) - model[:3, 3]) < 0.005
            assert device["contacts"] == [] and device["payload"] == 0.0
    finally:
        controller.close()


def test_the_payload_is_set_over_rest_and_sags_the_twin(tmp_path: Path, robot: Robot) -> None:
    start = np.array([[0.0, 0.04, 0.04]] * 3)  # bent: the weight sags it
    controller = StudioController(robot, PhysicsDevice(robot, initial=start))
    controller.start()
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    try:
        with api_client(app) as client:
            wait_for(
                lambda: client.get("/api/v1/studio/state").json()["device"]["connected"],
                what="the physics device to connect",
            )
            before = client.get("/api/v1/studio/state").json()["device"]["measured_tip"]
            refused = client.post("/api/v1/studio/payload", json={"grams": 9000})
            assert refused.status_code == 422
            assert refused.json()["detail"][0]["loc"] == ["body", "grams"]
            answer = client.post("/api/v1/studio/payload", json={"grams": 200})
            assert answer.status_code == 200, answer.text
            state = wait_for(
                lambda: (
                    (d := client.get("/api/v1/studio/state").json()["device"])["payload"] > 0 and d
                ),
                what="the twin to carry the payload",
            )
            assert state["payload"] == 0.2  # kg
            wait_for(
                lambda: (
                    client.get("/api/v1/studio/state").json()["device"]["measured_tip"]["position"][
                        2
                    ]
                    < before["position"][2] - 1e-3
                ),
                timeout=60,
                what="the tip to sink under 200 g",
            )
    finally:
        controller.close()


def test_a_device_without_a_payload_answers_409(tmp_path: Path, recording_studio: Any) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "s.db", studio=recording_studio)
    with api_client(app) as client:
        answer = client.post("/api/v1/studio/payload", json={"grams": 50})
    assert answer.status_code == 409
    assert "carries no payload" in answer.json()["detail"]


def test_the_twin_is_reset_to_its_start_over_rest(tmp_path: Path, robot: Robot) -> None:
    start = robot.straight_tendons(extension=0.05)
    options = twin_options(robot, load_scene("default"))  # as serve builds the twin
    fresh = PhysicsDevice(robot, options=options, initial=start).measured_tip()
    controller = StudioController(robot, PhysicsDevice(robot, options=options, initial=start))
    controller.start()
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    bent = start.copy()
    bent[:, 0] -= 0.02

    try:
        with api_client(app) as client:

            def device() -> dict[str, Any]:
                return client.get("/api/v1/studio/state").json()["device"]

            wait_for(lambda: device()["connected"], what="the physics device to connect")
            assert client.post("/api/v1/studio/payload", json={"grams": 300}).status_code == 200
            body = {"tendons": [bent.tolist()], "dt": 0.1}
            played = client.post("/api/v1/studio/play", json=body)
            assert played.status_code == 200, played.text
            wait_for(
                lambda: (
                    np.allclose(
                        client.get("/api/v1/studio/state").json()["measured_tendons"],
                        bent,
                        atol=2e-5,
                    )
                    and device()["payload"] == 0.3
                ),
                timeout=60,
                what="the twin to bend under 300 g",
            )
            answer = client.post("/api/v1/studio/twin/reset")
            assert answer.status_code == 200, answer.text
            state = client.get("/api/v1/studio/state").json()
            assert np.allclose(state["measured_tendons"], start, atol=2e-5)
            assert state["device"]["payload"] == 0.0 and not state["device"]["folded"]
            tip = np.array(state["device"]["measured_tip"]["position"])
            assert np.linalg.norm(tip - fresh[:3, 3]) < 1e-3
            assert client.post("/api/v1/studio/stop").status_code == 200
            refused = client.post("/api/v1/studio/twin/reset")
            assert refused.status_code == 409 and "E-stop" in refused.json()["detail"]
    finally:
        controller.close()


def test_a_device_without_a_twin_answers_409_to_a_reset(
    tmp_path: Path, recording_studio: Any
) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "s.db", studio=recording_studio)
    with api_client(app) as client:
        answer = client.post("/api/v1/studio/twin/reset")
    assert answer.status_code == 409
    assert "no twin to reset" in answer.json()["detail"]
