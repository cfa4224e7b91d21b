"""/api/v1/studio/*: 503 without a studio; commands reach the studio; bad input is 422; the
e-stop refuses motion with 409; the caller's target kind is used and reported."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import api_client

from app.devices.motion_refused import ESTOP_MESSAGE
from app.devices.simulator import SimulatorDevice
from app.http import create_api
from app.live import StudioController
from core import Robot, forward_kinematics

pytestmark = pytest.mark.processes

BENT = np.array([[0.02, 0.0, 0.0], [0.0, 0.03, 0.0], [0.01, 0.01, 0.04]])
"""Tendons (m) of an arm bent in two directions: its tip pose is reachable, twist and all."""
NEAREST = re.compile(r"nearest reachable point is \[([^\]]+)\] m")


def test_without_a_studio_every_studio_route_is_503(tmp_path: Path) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "s.db")
    with api_client(app) as client:
        responses = [
            client.get("/api/v1/studio/state"),
            client.post("/api/v1/studio/target", json={"position": [0, 0, 0.3]}),
            client.post("/api/v1/studio/play", json={"tendons": [[[0.0] * 3] * 3]}),
            client.post("/api/v1/studio/led-plan"),
            client.post("/api/v1/studio/stop"),
        ]
        for response in responses:
            assert response.status_code == 503
            assert "no live studio" in response.json()["detail"]
        assert client.get("/api/v1/robot").status_code == 200


def test_studio_commands_reach_the_studio(tmp_path: Path, recording_studio: Any) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "s.db", studio=recording_studio)
    with api_client(app) as client:
        target = client.post(
            "/api/v1/studio/target", json={"position": [0.01, 0.0, 0.3], "axis": [0, 0, 2]}
        )
        assert target.status_code == 200 and target.json()["status"] == "ok"
        assert recording_studio.targets[-1].kind == "position_axis"
        assert np.allclose(recording_studio.targets[-1].axis, [0, 0, 1])

        state = client.get("/api/v1/studio/state").json()
        assert state["target"]["position"] == pytest.approx([0.01, 0.0, 0.3])
        assert state["device"]["kind"] == "simulator"
        assert set(state) == {
            "target",
            "commanded_tendons",
            "measured_tendons",
            "device",
            "contact",  # the measured arm against the scene (None without obstacles)
            "led_drawing",  # what the studio's LED Plan uses (None without a studio)
        }

        steps = [[[0.01 * k] * 3] * 3 for k in range(5)]
        play = client.post("/api/v1/studio/play", json={"tendons": steps, "dt": 0.05})
        assert play.json()["status"] == "playing"
        assert play.json()["steps"] == 5 and play.json()["duration"] == pytest.approx(0.25)
        played, dt = recording_studio.played[-1]
        assert played.shape == (5, 3, 3) and dt == 0.05

        assert client.post("/api/v1/studio/stop").json()["status"] == "stopped"
        assert recording_studio.stops == 1


def test_studio_rejects_bad_commands(tmp_path: Path, recording_studio: Any) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "s.db", studio=recording_studio)
    with api_client(app) as client:
        out_of_bounds = [[[0.0] * 3] * 3, [[0.0, 0.0, 0.5]] * 3]
        bad_play = client.post("/api/v1/studio/play", json={"tendons": out_of_bounds})
        assert bad_play.status_code == 422
        assert "tendons[1]" in bad_play.json()["message"]
        bad_dt = client.post("/api/v1/studio/play", json={"tendons": [[[0.0] * 3] * 3], "dt": 0})
        assert bad_dt.status_code == 422 and "dt" in bad_dt.json()["message"]
        bad_target = client.post("/api/v1/studio/target", json={"position": [0, 0]})
        assert bad_target.status_code == 422
        assert recording_studio.played == [] and recording_studio.targets == []


def test_a_full_rotation_is_honoured_whatever_the_studio_target_type(tmp_path: Path) -> None:
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    assert controller.loop.target_kind == "position_axis"  # the studio's default
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    bent = forward_kinematics(robot, BENT)  # a pose the arm reaches
    rotation, position = bent[:3, :3].tolist(), bent[:3, 3].tolist()
    with api_client(app) as client:
        pose = client.post(
            "/api/v1/studio/target", json={"position": position, "rotation": rotation}
        )
        assert pose.status_code == 200 and pose.json()["target_kind"] == "pose"
        assert controller.loop.target_kind == "pose"
        frame = controller.loop.step()
        assert frame.target_kind == "pose" and frame.target.rotation is not None
        axis = client.post(
            "/api/v1/studio/target", json={"position": [0.0, 0.0, 0.3], "axis": [0, 0, 1]}
        )
        assert axis.json()["target_kind"] == "position_axis"


def test_the_estop_refuses_rest_motion_with_one_message(tmp_path: Path) -> None:
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    with api_client(app) as client:
        assert client.post("/api/v1/studio/stop").json()["status"] == "stopped"
        before = controller.state()["target"]
        target = client.post("/api/v1/studio/target", json={"position": [0.02, 0.0, 0.3]})
        play = client.post("/api/v1/studio/play", json={"tendons": [[[0.02] * 3] * 3]})
        for response in (target, play):
            assert response.status_code == 409
            assert response.json()["detail"] == ESTOP_MESSAGE
        assert controller.state()["target"] == before
        assert controller.loop.playback is None
        controller.reset_estop()
        again = client.post("/api/v1/studio/target", json={"position": [0.02, 0.0, 0.3]})
        assert again.status_code == 200


def test_the_state_tells_what_the_studios_led_plan_uses(tmp_path: Path) -> None:
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    plane = {"origin": [0.25, 0.0, 0.3], "normal": [1.0, 0.0, 0.0], "up": [0.0, 0.0, 1.0]}
    controller.led_drawing = {"tip_speed": 0.015, "plane": plane}  # as the LED panel sets it
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    with api_client(app) as client:
        drawing = client.get("/api/v1/studio/state").json()["led_drawing"]
    assert drawing is not None, "the /draw page would plan with the API's defaults"
    assert drawing["tip_speed"] == 0.015 and drawing["plane"] == plane
    measured = controller.state()["measured_tendons"]
    np.testing.assert_allclose(drawing["initial_tendons"], measured, atol=1e-9)


def test_the_state_tells_the_measured_arms_clearance_to_the_scene(tmp_path: Path) -> None:
    from app.grow.service import scene_collider
    from app.live.collision_guard import CollisionGuard

    robot = Robot()
    # Straight and fully extended through wall_a's hole: it runs into wall_b.
    controller = StudioController(
        robot, SimulatorDevice(robot, initial=robot.straight_tendons(extension=0.1))
    )
    collider = scene_collider("wall_two_holes")
    guard = CollisionGuard(
        robot, collider=lambda: collider, T_world_base=lambda: collider.scene.T_world_base
    )
    controller.set_contact_check(guard.contact)
    controller.loop.step()
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    with api_client(app) as client:
        contact = client.get("/api/v1/studio/state").json()["contact"]
    assert contact["collides"] and contact["obstacles"] == ["wall_b"]
    assert contact["clearance"] < -0.01


@pytest.mark.parametrize(
    ("body", "field", "says"),
    [
        ({"position": [0.6, 0.0, 0.1]}, "position", "nearest reachable point is ["),
        ({"position": [0.0, 0.0, 0.3], "axis": [0, 0, -1]}, "axis", "with this axis"),
        (
            {"position": [0.0, 0.0, 0.3], "rotation": [[0, -1, 0], [1, 0, 0], [0, 0, 1]]},
            "rotation",
            "cannot twist",
        ),
    ],
)
def test_a_target_out_of_reach_is_refused_naming_the_field(
    tmp_path: Path, body: dict[str, Any], field: str, says: str
) -> None:
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    app = create_api(robot=robot, db_path=tmp_path / "s.db", studio=controller)
    before = controller.state()["target"]
    with api_client(app) as client:
        refused = client.post("/api/v1/studio/target", json=body)
        assert refused.status_code == 422
        answer = refused.json()
        assert answer["detail"][0]["loc"] == ["body", field]
        assert answer["message"].startswith(f"{field}: the target is out of reach")
        assert says in answer["message"]
        assert controller.state()["target"] == before  # nothing moved
        assert client.get("/api/v1/studio/state").status_code == 200  # and it serves on
        nearest = NEAREST.search(answer["message"])
        if nearest is not None:  # the point it names is one the arm reaches
            point = [float(v) for v in nearest.group(1).split(",")]
            moved = client.post("/api/v1/studio/target", json={"position": point})
            assert moved.status_code == 200, moved.text
            assert controller.state()["target"]["position"] == pytest.approx(point)
