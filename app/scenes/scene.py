"""Scene files (``scenes/*.json``): robot placement, obstacles, paths, goals, canvases.

All coordinates are in the world frame, SI units. Obstacles are axis-aligned boxes, spheres,
cylinders and walls with rectangular holes (a wall is stored as the boxes around its holes).
Every field is validated; errors name the scene file and the field.
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from app.resources import SCENES_DIR
from core.errors import InvalidInput, SceneNotFound
from core.grow import ArcPath

Axis = Literal["x", "y", "z"]
_AXES: dict[str, int] = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True, eq=False)
class Box:
    """Axis-aligned box: ``center`` (3,) and full ``size`` (3,) (m)."""

    name: str
    center: NDArray[np.float64]
    size: NDArray[np.float64]
    kind: Literal["box"] = "box"


@dataclass(frozen=True, eq=False)
class Sphere:
    """Sphere: ``center`` (3,), ``radius`` (m)."""

    name: str
    center: NDArray[np.float64]
    radius: float
    kind: Literal["sphere"] = "sphere"


@dataclass(frozen=True, eq=False)
class Cylinder:
    """Cylinder along a world axis: ``center`` (3,), ``radius``, full ``height`` (m)."""

    name: str
    center: NDArray[np.float64]
    radius: float
    height: float
    axis: Axis = "z"
    kind: Literal["cylinder"] = "cylinder"


Shape = Box | Sphere | Cylinder


@dataclass(frozen=True, eq=False)
class Scene:
    """A validated scene.

    Attributes:
        name: Scene name (file stem).
        description: One line for humans.
        base_position: Robot base origin in the world (3,) (m).
        base_axis: Unit direction of the unbent arm (base z) in the world (3,).
        mounting: "upright" or "hanging" (informational: gravity is world -z).
        stage: Largest insertion of a base linear stage along the base axis (m), or None.
        obstacles: Collision shapes.
        objects: Shapes drawn but not collided with (e.g. the object to pick).
        path: A desired path in the base frame, or None.
        goal: A tip goal in the world (3,), or None.
        approach: A tip approach direction in the world (3,), or None.
        canvas: Drawing plane {"center": (3,), "normal": (3,), "size": (2,)}, or None.
        data: The scene's JSON form (validated input, as read).
    """

    name: str
    description: str
    base_position: NDArray[np.float64]
    base_axis: NDArray[np.float64]
    mounting: Literal["upright", "hanging"]
    stage: float | None
    obstacles: tuple[Shape, ...]
    objects: tuple[Shape, ...]
    path: ArcPath | None
    goal: NDArray[np.float64] | None
    approach: NDArray[np.float64] | None
    canvas: dict[str, NDArray[np.float64]] | None
    data: dict[str, Any] = field(repr=False)

    @property
    def T_world_base(self) -> NDArray[np.float64]:
        """Base frame in the world (4x4): the smallest rotation taking world z to the axis."""
        z = np.array([0.0, 0.0, 1.0])
        a = self.base_axis
        v = np.cross(z, a)
        c = float(z @ a)
        T = np.eye(4)
        if np.linalg.norm(v) < 1e-12:
            T[:3, :3] = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        else:
            K = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
            T[:3, :3] = np.eye(3) + K + K @ K / (1.0 + c)
        T[:3, 3] = self.base_position
        return T

    def goal_in_base(self) -> NDArray[np.float64] | None:
        """The goal in the base frame (m), or None."""
        if self.goal is None:
            return None
        T = self.T_world_base
        return T[:3, :3].T @ (self.goal - T[:3, 3])

    def approach_in_base(self) -> NDArray[np.float64] | None:
        """The approach direction in the base frame, or None."""
        if self.approach is None:
            return None
        return self.T_world_base[:3, :3].T @ self.approach


class _Reader:
    """Typed field access with error messages naming the scene and field."""

    def __init__(self, scene: str) -> None:
        self.scene = scene

    def fail(self, where: str, message: str) -> ValueError:
        return ValueError(f"scene {self.scene}: {where}: {message}")

    def obj(self, value: Any, where: str) -> Mapping[str, Any]:
        if not isinstance(value, Mapping):
            raise self.fail(where, f"expected an object, got {type(value).__name__}")
        return value

    def keys(self, value: Mapping[str, Any], where: str, allowed: set[str], required: set[str]):
        unknown = set(value) - allowed
        if unknown:
            raise self.fail(where, f"unknown keys {sorted(unknown)}")
        missing = required - set(value)
        if missing:
            raise self.fail(where, f"missing keys {sorted(missing)}")

    def number(self, value: Any, where: str, *, positive: bool = False, minimum=None) -> float:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            raise self.fail(where, f"must be a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.fail(where, f"must be > 0, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(where, f"must be >= {minimum}, got {value!r}")
        return float(value)

    def vector(self, value: Any, where: str, n: int, *, positive: bool = False):
        if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
            raise self.fail(where, f"must be a list of {n} numbers, got {value!r}")
        return np.array(
            [self.number(v, f"{where}[{i}]", positive=positive) for i, v in enumerate(value)]
        )

    def direction(self, value: Any, where: str) -> NDArray[np.float64]:
        v = self.vector(value, where, 3)
        norm = float(np.linalg.norm(v))
        if norm < 1e-9:
            raise self.fail(where, "must be a non-zero direction")
        return v / norm

    def text(self, value: Any, where: str) -> str:
        if not isinstance(value, str):
            raise self.fail(where, f"must be a string, got {value!r}")
        return value


def _wall_boxes(r: _Reader, raw: Mapping[str, Any], where: str) -> list[Box]:
    r.keys(
        raw,
        where,
        {"type", "name", "axis", "center", "width", "height", "thickness", "holes"},
        {"type", "axis", "center", "width", "height", "thickness"},
    )
    axis = raw["axis"]
    if axis not in _AXES:
        raise r.fail(f"{where}.axis", f"must be 'x', 'y' or 'z' (the wall normal), got {axis!r}")
    name = r.text(raw.get("name", f"wall{where}"), f"{where}.name")
    center = r.vector(raw["center"], f"{where}.center", 3)
    width = r.number(raw["width"], f"{where}.width", positive=True)
    height = r.number(raw["height"], f"{where}.height", positive=True)
    thickness = r.number(raw["thickness"], f"{where}.thickness", positive=True)
    n = _AXES[axis]
    u_axis, v_axis = [i for i in range(3) if i != n]
    holes = raw.get("holes", [])
    if not isinstance(holes, list):
        raise r.fail(f"{where}.holes", "must be a list")
    rects = []
    for j, hole in enumerate(holes):
        hw = f"{where}.holes[{j}]"
        hole = r.obj(hole, hw)
        r.keys(hole, hw, {"offset", "size"}, {"offset", "size"})
        off = r.vector(hole["offset"], f"{hw}.offset", 2)
        size = r.vector(hole["size"], f"{hw}.size", 2, positive=True)
        lo, hi = off - size / 2, off + size / 2
        if lo[0] < -width / 2 or hi[0] > width / 2 or lo[1] < -height / 2 or hi[1] > height / 2:
            raise r.fail(hw, "hole reaches beyond the wall's width/height")
        rects.append((lo, hi))
    us = sorted({-width / 2, width / 2, *[x for lo, hi in rects for x in (lo[0], hi[0])]})
    vs = sorted({-height / 2, height / 2, *[x for lo, hi in rects for x in (lo[1], hi[1])]})
    boxes = []
    for a, b in itertools.pairwise(us):
        for c, d in itertools.pairwise(vs):
            mid = np.array([(a + b) / 2, (c + d) / 2])
            if any(np.all(mid > lo) and np.all(mid < hi) for lo, hi in rects):
                continue
            cell_center = center.copy()
            cell_center[u_axis] += mid[0]
            cell_center[v_axis] += mid[1]
            size = np.zeros(3)
            size[n], size[u_axis], size[v_axis] = thickness, b - a, d - c
            boxes.append(Box(name=f"{name}/{len(boxes)}", center=cell_center, size=size))
    return boxes


def _shapes(r: _Reader, raw: Any, where: str) -> list[Shape]:
    if not isinstance(raw, list):
        raise r.fail(where, "must be a list of shapes")
    shapes: list[Shape] = []
    for i, item in enumerate(raw):
        w = f"{where}[{i}]"
        item = r.obj(item, w)
        kind = item.get("type")
        name = r.text(item.get("name", f"{kind}{i}"), f"{w}.name")
        if kind == "box":
            r.keys(item, w, {"type", "name", "center", "size"}, {"type", "center", "size"})
            shapes.append(
                Box(
                    name,
                    r.vector(item["center"], f"{w}.center", 3),
                    r.vector(item["size"], f"{w}.size", 3, positive=True),
                )
            )
        elif kind == "sphere":
            r.keys(item, w, {"type", "name", "center", "radius"}, {"type", "center", "radius"})
            shapes.append(
                Sphere(
                    name,
                    r.vector(item["center"], f"{w}.center", 3),
                    r.number(item["radius"], f"{w}.radius", positive=True),
                )
            )
        elif kind == "cylinder":
            r.keys(
                item,
                w,
                {"type", "name", "center", "radius", "height", "axis"},
                {"type", "center", "radius", "height"},
            )
            axis = item.get("axis", "z")
            if axis not in _AXES:
                raise r.fail(f"{w}.axis", f"must be 'x', 'y' or 'z', got {axis!r}")
            shapes.append(
                Cylinder(
                    name,
                    r.vector(item["center"], f"{w}.center", 3),
                    r.number(item["radius"], f"{w}.radius", positive=True),
                    r.number(item["height"], f"{w}.height", positive=True),
                    axis,
                )
            )
        elif kind == "wall":
            shapes.extend(_wall_boxes(r, item, w))
        else:
            raise r.fail(
                f"{w}.type", f"must be 'box', 'sphere', 'cylinder' or 'wall', got {kind!r}"
            )
    return shapes


_SCENE_KEYS = {
    "name",
    "description",
    "base",
    "stage",
    "obstacles",
    "objects",
    "path",
    "goal",
    "canvas",
}


def scene_from_dict(data: Mapping[str, Any], *, name: str) -> Scene:
    """Validate a scene's JSON form.

    Raises:
        ValueError: a field is missing, unknown, mistyped or out of range; the message names it.
    """
    r = _Reader(name)
    data = r.obj(data, "scene")
    r.keys(data, "scene", _SCENE_KEYS, set())
    base = r.obj(data.get("base", {}), "base")
    r.keys(base, "base", {"position", "axis", "mounting"}, set())
    position = r.vector(base.get("position", [0, 0, 0]), "base.position", 3)
    axis = r.direction(base.get("axis", [0, 0, 1]), "base.axis")
    mounting = base.get("mounting", "upright")
    if mounting not in ("upright", "hanging"):
        raise r.fail("base.mounting", f"must be 'upright' or 'hanging', got {mounting!r}")
    stage = None
    if data.get("stage") is not None:
        st = r.obj(data["stage"], "stage")
        r.keys(st, "stage", {"max_insertion"}, {"max_insertion"})
        stage = r.number(st["max_insertion"], "stage.max_insertion", positive=True)
    path = None
    if data.get("path") is not None:
        raw = data["path"]
        if not isinstance(raw, list) or not raw:
            raise r.fail("path", "must be a non-empty list of arcs")
        rows = []
        for i, arc in enumerate(raw):
            arc = r.obj(arc, f"path[{i}]")
            r.keys(arc, f"path[{i}]", {"length", "curvature", "direction"}, {"length", "curvature"})
            rows.append(
                [
                    r.number(arc["length"], f"path[{i}].length", positive=True),
                    r.number(arc["curvature"], f"path[{i}].curvature", minimum=0.0),
                    r.number(arc.get("direction", 0.0), f"path[{i}].direction"),
                ]
            )
        path = ArcPath.from_rows(np.array(rows))
    goal = approach = None
    if data.get("goal") is not None:
        g = r.obj(data["goal"], "goal")
        r.keys(g, "goal", {"position", "approach"}, {"position"})
        goal = r.vector(g["position"], "goal.position", 3)
        if g.get("approach") is not None:
            approach = r.direction(g["approach"], "goal.approach")
    canvas = None
    if data.get("canvas") is not None:
        c = r.obj(data["canvas"], "canvas")
        r.keys(c, "canvas", {"center", "normal", "size"}, {"center", "normal", "size"})
        canvas = {
            "center": r.vector(c["center"], "canvas.center", 3),
            "normal": r.direction(c["normal"], "canvas.normal"),
            "size": r.vector(c["size"], "canvas.size", 2, positive=True),
        }
    return Scene(
        name=name,
        description=r.text(data.get("description", ""), "description"),
        base_position=position,
        base_axis=axis,
        mounting=mounting,
        stage=stage,
        obstacles=tuple(_shapes(r, data.get("obstacles", []), "obstacles")),
        objects=tuple(_shapes(r, data.get("objects", []), "objects")),
        path=path,
        goal=goal,
        approach=approach,
        canvas=canvas,
        data=dict(data),
    )


def scene_names(directory: Path = SCENES_DIR) -> list[str]:
    """Names of the scene files in ``directory`` (sorted)."""
    return sorted(p.stem for p in directory.glob("*.json"))


def load_scene(name: str, directory: Path = SCENES_DIR) -> Scene:
    """Load and validate ``scenes/<name>.json``.

    Raises:
        SceneNotFound: no such scene (the message lists the names there are).
        InvalidInput: the file is not JSON or fails validation.
    """
    if not name.replace("_", "").replace("-", "").isalnum():
        raise SceneNotFound(name, f"scene {name!r}: names are letters, digits, '_' and '-'")
    p = directory / f"{name}.json"
    try:
        found = p.is_file()
    except OSError:  # e.g. a name longer than the file system allows
        found = False
    if not found:
        raise SceneNotFound(name, f"scene {name!r} not found; scenes are {scene_names(directory)}")
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InvalidInput(
            f"scene {name}", f"not valid JSON ({exc.msg} at line {exc.lineno})"
        ) from exc
    return scene_from_dict(data, name=name)


def shape_to_dict(shape: Shape) -> dict[str, Any]:
    """JSON form of a collision shape (walls appear as their boxes)."""
    if isinstance(shape, Box):
        return {
            "type": "box",
            "name": shape.name,
            "center": shape.center.tolist(),
            "size": shape.size.tolist(),
        }
    if isinstance(shape, Sphere):
        return {
            "type": "sphere",
            "name": shape.name,
            "center": shape.center.tolist(),
            "radius": shape.radius,
        }
    return {
        "type": "cylinder",
        "name": shape.name,
        "center": shape.center.tolist(),
        "radius": shape.radius,
        "height": shape.height,
        "axis": shape.axis,
    }
