"""``python -m app serve --device physics``: the twin is built from the robot file and scene."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.devices.physics import PhysicsDevice
from app.scenes.robots import load_robot
from app.scenes.scene import load_scene
from app.serve import main, make_device
from core import Robot, robot_to_dict


def test_make_device_builds_the_twin_with_the_scene_and_payload(robot: Robot) -> None:
    device = make_device("physics", robot, scene=load_scene("maze"), payload=50.0)
    assert isinstance(device, PhysicsDevice) and device.kind == "physics"
    state = device.extra_state()
    assert state["payload"] == pytest.approx(0.05)
    assert "obstacle:left_wall" in device.twin.xml
    with pytest.raises(ValueError) as info:
        make_device("physics", robot, payload=-5.0)
    assert getattr(info.value, "field", None) == "payload"


def test_bad_physics_in_the_robot_file_stops_serve_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = robot_to_dict(Robot())
    data["physics"] = {"tendon_stiffness": -1.0}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=r"robot\.physics\.tendon_stiffness"):
        load_robot(path)
    code = main(["--robot", str(path), "--device", "physics", "--api-port", "1"])
    assert code == 2
    assert "robot.physics.tendon_stiffness" in capsys.readouterr().err


def test_a_payload_needs_the_physics_device(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--payload", "50"]) == 2
    assert "--payload" in capsys.readouterr().err
