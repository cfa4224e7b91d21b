"""Scene and robot files, and collision checking against a scene's obstacles."""

from app.scenes.collision import SceneCollider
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
