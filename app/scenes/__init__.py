"""Scene and robot files, and collision checking against a scene's obstacles.

Modules:
    scene: scene files (robot placement, obstacles, paths, goals, canvases).
    robots: robot files (``scenes/robots/*.json``).
    mounting: where the arm's base stands in the world (on its motor block, hanging, or as a
        scene puts it).
    collision: the robot body against a scene's obstacles (python-fcl, loaded on first use).
"""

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
