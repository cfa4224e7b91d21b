"""Scene and robot files, and collision checking against a scene's obstacles."""

from typing import TYPE_CHECKING, Any

from app.scenes.robots import DEFAULT_ROBOT_FILE, job_robot, load_robot
from app.scenes.scene import (
    Box,
    Cylinder,
    Scene,
    Shape,
    Sphere,
    load_scene,
    scene_from_dict,
    scene_names,
    shape_to_dict,
)

if TYPE_CHECKING:
    from app.scenes.collision import SceneCollider


def __getattr__(name: str) -> Any:
    # The collider pulls in FCL: loaded when first asked for, so a server answers its first
    # requests without it (the studio and the control loop load it while it already serves).
    if name == "SceneCollider":
        from app.scenes.collision import SceneCollider

        return SceneCollider
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "DEFAULT_ROBOT_FILE",
    "Box",
    "Cylinder",
    "Scene",
    "SceneCollider",
    "Shape",
    "Sphere",
    "job_robot",
    "load_robot",
    "load_scene",
    "scene_from_dict",
    "scene_names",
    "shape_to_dict",
]
