"""What the studio's panels share: one explicit object instead of the studio's attributes.

The :class:`~app.studio.studio.Studio` makes one :class:`StudioContext` and hands it to every
panel; a panel reads the server, the controller and the robot from it and moves the arm's mount
or the teleop gizmo only through its methods.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import viser
from numpy.typing import NDArray

from app.live import StudioController
from app.studio.arm_drawing import wxyz_from_matrices
from core import Robot, Target


@dataclass
class StudioContext:
    """Shared state of one studio.

    Attributes:
        server: The viser server (scene and GUI).
        controller: The live robot: device, safety layer, control loop, playback.
        robot: The robot shown.
        scene_name: The scene file shown (``scenes/<name>.json``).
        T_world_base: Where the arm's base is mounted in the viser world (4, 4) (m); changed
            only through :meth:`mount`.
        collision_status: What the measured arm's contact with the scene (each control
            frame's ``contact``) says (markdown, "" when nothing is to say); shown in Teleop
            and Device.
    """

    server: viser.ViserServer
    controller: StudioController
    robot: Robot
    scene_name: str
    T_world_base: NDArray[np.float64]
    collision_status: str = ""
    _gizmo_mover: Callable[[Target], None] | None = field(default=None, repr=False)

    def mount(self, T_world_base: NDArray[np.float64]) -> None:
        """Move the arm's base to ``T_world_base`` (4, 4) and the gizmo with it."""
        self.T_world_base = np.array(T_world_base, dtype=np.float64)
        robot = self.server.scene.get_handle_by_name("/robot")
        if robot is not None:
            robot.wxyz = wxyz_from_matrices(self.T_world_base[:3, :3])
            robot.position = self.T_world_base[:3, 3]
        self.move_gizmo(self.controller.target)

    def move_gizmo(self, target: Target) -> None:
        """Put the teleop gizmo on ``target`` (base frame) without moving the arm."""
        if self._gizmo_mover is not None:
            self._gizmo_mover(target)

    def world_point(self, p_base: NDArray[np.float64]) -> NDArray[np.float64]:
        """A point (3,) in the base frame -> the viser world frame (m)."""
        return (self.T_world_base @ np.append(np.asarray(p_base, dtype=float), 1.0))[:3]
