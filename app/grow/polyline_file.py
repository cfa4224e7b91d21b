"""Centreline polylines from files: CSV rows ``x, y, z``, a JSON list ``[[x, y, z], ...]`` or
``{"points": [...]}``, or a scene file's ``path`` of arcs (sampled along it). Metres, robot base
frame (a scene path is in the stage base frame, which is the base frame without a stage)."""

from __future__ import annotations

import csv
import io
import json
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.grow.arcs import path_from_arcs
from app.schemas.grow import MAX_CENTRELINE_POINTS
from core.errors import InvalidInput

SCENE_PATH_SPACING = 0.005
"""Distance between the points sampled along a scene file's path (m)."""


def path_points(arcs: list[dict[str, float]], *, spacing: float = SCENE_PATH_SPACING) -> Any:
    """Points (k, 3) every ``spacing`` m along a path of arcs, both ends included."""
    path = path_from_arcs(arcs)
    n = max(2, int(np.ceil(path.total_length / spacing)) + 1)
    return path.points_at(np.linspace(0.0, path.total_length, n))


def parse_polyline(name: str, data: bytes) -> NDArray[np.float64]:
    """The polyline (k, 3) (m) in a CSV or JSON file named ``name``.

    Raises:
        InvalidInput: not UTF-8, not a polyline or scene file, non-finite values, too many
            points (field ``file``).
    """
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InvalidInput("file", f"{name}: not a UTF-8 text file") from None
    stripped = text.lstrip()
    if name.lower().endswith(".json") or stripped.startswith(("[", "{")):
        points = _json_points(name, text)
    else:
        points = _csv_points(name, text)
    P = np.asarray(points, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] < 1:
        raise InvalidInput("file", f"{name}: expected points [x, y, z], got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InvalidInput("file", f"{name}: the points must be finite numbers (m)")
    if P.shape[0] > MAX_CENTRELINE_POINTS:
        raise InvalidInput(
            "file", f"{name}: at most {MAX_CENTRELINE_POINTS} points, got {P.shape[0]}"
        )
    return P


def _json_points(name: str, text: str) -> Any:
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidInput(
            "file", f"{name}: not valid JSON ({exc.msg}, line {exc.lineno})"
        ) from None
    if isinstance(data, dict):
        if isinstance(data.get("points"), list):
            data = data["points"]
        elif isinstance(data.get("path"), list):
            try:
                return path_points(data["path"])
            except (KeyError, TypeError, ValueError) as exc:
                raise InvalidInput(
                    "file", f"{name}: its path is not a list of arcs: {exc}"
                ) from None
        else:
            raise InvalidInput("file", f'{name}: expected "points" or a scene\'s "path"')
    try:
        return np.asarray(data, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInput("file", f"{name}: expected a list of [x, y, z] numbers") from None


def _csv_points(name: str, text: str) -> Any:
    rows = []
    for i, row in enumerate(csv.reader(io.StringIO(text))):
        cells = [c.strip() for c in row if c.strip()]
        if not cells or cells[0].startswith("#"):
            continue
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if not rows:  # a header line
                continue
            raise InvalidInput("file", f"{name}: line {i + 1} is not numbers: {row}") from None
        if len(values) != 3:
            raise InvalidInput("file", f"{name}: line {i + 1} has {len(values)} values, not 3")
        rows.append(values)
    if not rows:
        raise InvalidInput("file", f"{name}: no points")
    return rows
