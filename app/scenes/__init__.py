"""Scene and robot files, and collision checking against a scene's obstacles.

Modules:
    scene: scene files (robot placement, obstacles, paths, goals, canvases).
    robots: robot files (``scenes/robots/*.json``).
    mounting: where the arm's base stands in the world (on its motor block, hanging, or as a
        scene puts it).
    collision: the robot body against a scene's obstacles (python-fcl: imported from its module
        where something collides, so a server answers its first requests without it).
"""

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
    "Shape",
    "Sphere",
    "job_robot",
    "load_robot",
    "load_scene",
    "scene_from_dict",
    "scene_names",
    "shape_to_dict",
]
