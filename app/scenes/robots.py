"""Reading robot files (JSON under ``scenes/robots/``)."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from app.resources import DEFAULT_ROBOT_FILE
from core.errors import InvalidInput
from core.robot import Robot, robot_from_dict


def load_robot(path: str | Path = DEFAULT_ROBOT_FILE) -> Robot:
    """Load and validate a robot file.

    Raises:
        ValueError: the file is missing, not JSON, or fails validation; the message names the
            file and the field.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InvalidInput(f"robot file {p}", f"cannot be read ({exc.strerror})") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInput(
            f"robot file {p}", f"not valid JSON ({exc.msg} at line {exc.lineno})"
        ) from exc
    try:
        return robot_from_dict(data)
    except ValueError as exc:
        raise InvalidInput(f"robot file {p}", f"{exc}") from exc


def job_robot(robot_json: Mapping[str, Any] | None) -> Robot:
    """The robot a job names in its params (robot-file JSON), else the paper's arm.

    Raises:
        InvalidInput: a bad robot description (the field is named, e.g. ``robot.modules``).
    """
    return Robot() if robot_json is None else robot_from_dict(robot_json)
