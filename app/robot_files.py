"""Reading robot files (JSON under ``scenes/robots/``)."""

from __future__ import annotations

import json
from pathlib import Path

from core.robot import Robot, robot_from_dict

PROJECT_ROOT = Path(__file__).resolve().parent.parent
ROBOTS_DIR = PROJECT_ROOT / "scenes" / "robots"
DEFAULT_ROBOT_FILE = ROBOTS_DIR / "origami3.json"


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
        raise ValueError(f"robot file {p}: cannot be read ({exc.strerror})") from exc
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"robot file {p}: not valid JSON ({exc.msg} at line {exc.lineno})"
        ) from exc
    try:
        return robot_from_dict(data)
    except ValueError as exc:
        raise ValueError(f"robot file {p}: {exc}") from exc
