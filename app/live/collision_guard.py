"""The scene collision check every tendon command passes before it is sent.

Installed in the :class:`~app.devices.safety.SafetyLayer` (``safety.set_guard``), so teleop,
playback, growth, LED paths, REST and feedback are all checked by the same rule: a command
whose body (a tube of the module radius along the backbone) would penetrate an obstacle of the
loaded scene is not sent, unless it penetrates less than the last command sent (moving out of
a contact is allowed). The arm then stays at the last safe configuration. The same check of
the *measured* arm (:meth:`CollisionGuard.contact`) is what the readouts report as a contact.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.scenes.collision import BodyCheck, SceneCollider
from core.kinematics import backbone_points
from core.robot import Robot

POINTS_PER_MODULE = 5
"""Backbone points per module of the check (16 points, 15 tube segments for 3 modules)."""
PENETRATION_TOLERANCE = 1e-3
"""Penetration (m) still allowed: the tube approximation and a one-frame lag of a moving base
stage are below it; a real push into a wall is tens of millimetres."""


def obstacle_label(name: str) -> str:
    """The scene's name of an obstacle: a wall's boxes ("wall/4") are the wall ("wall")."""
    return name.split("/", 1)[0]


@dataclass(frozen=True)
class GuardVerdict:
    """The last refusal of the guard.

    Attributes:
        obstacles: Scene names of the obstacles the refused command would hit.
        clearance: The refused command's smallest body clearance (m, negative = penetration).
    """

    obstacles: tuple[str, ...]
    clearance: float

    @property
    def hit(self) -> str:
        """What the command would do, e.g. "would hit wall (clearance -12.7 mm)"."""
        return f"would hit {', '.join(self.obstacles)} (clearance {self.clearance * 1e3:.1f} mm)"

    @property
    def reason(self) -> str:
        """The user-facing sentence."""
        return f"{self.hit}: held at the last safe configuration"


@dataclass(frozen=True, eq=False)
class ArmContact:
    """An arm's body against the loaded scene at one instant.

    Attributes:
        backbone: The backbone points checked (P, 3) (world, m).
        check: The clearance of each segment between them (P - 1 segments).
        tolerance: The penetration the guard allows (m): a contact no deeper is touching,
            deeper is a collision.
    """

    backbone: NDArray[np.float64]
    check: BodyCheck
    tolerance: float = PENETRATION_TOLERANCE

    @property
    def penetrates(self) -> bool:
        """Whether the body is deeper in an obstacle than the guard allows (a collision)."""
        return self.check.min_clearance < -self.tolerance

    @property
    def within_tolerance(self) -> bool:
        """Whether the body touches an obstacle, but no deeper than the guard allows."""
        return self.check.collides and not self.penetrates

    @property
    def touching(self) -> frozenset[str]:
        """Names of the obstacles the body touches, as the scene's shapes are named
        ("wall/4")."""
        return frozenset(self.check.nearest_obstacle[i] for i in self.check.colliding_segments)

    @property
    def obstacles(self) -> tuple[str, ...]:
        """The scene's names of the obstacles touched ("wall"), sorted."""
        return tuple(sorted({obstacle_label(name) for name in self.touching}))


def body_contact(
    robot: Robot,
    tendons: NDArray[np.float64],
    *,
    collider: SceneCollider,
    T_world_base: NDArray[np.float64],
    tolerance: float = PENETRATION_TOLERANCE,
) -> ArmContact | None:
    """The body at ``tendons`` (N, 3) (m, clipped into the bounds) against ``collider``'s
    obstacles with the arm's base at ``T_world_base`` (4, 4) (world, m); None for a scene
    without obstacles. E.g. the measured arm in a scene not shown yet. A contact no deeper
    than ``tolerance`` (m) is touching, not a collision."""
    if not collider.scene.obstacles:
        return None
    clipped = np.clip(tendons, robot.tendon_lower, robot.tendon_upper)
    backbone = backbone_points(robot, clipped, points_per_module=POINTS_PER_MODULE)
    T = np.asarray(T_world_base, dtype=np.float64)
    world = backbone @ T[:3, :3].T + T[:3, 3]
    check = collider.check_body(world, float(robot.radii.max()))
    return ArmContact(world, check, tolerance=tolerance)


class CollisionGuard:
    """Refuses tendon commands that push the arm's body into the scene's obstacles.

    Args:
        robot: The robot.
        collider: Returns the loaded scene's collider, or None (then every command passes);
            called per check, so a scene change is followed.
        T_world_base: Returns where the arm's base is now (4, 4) (world, m); called per check,
            so a moving base stage is followed.
        tolerance: Penetration (m) still allowed.
    """

    def __init__(
        self,
        robot: Robot,
        *,
        collider: Callable[[], SceneCollider | None],
        T_world_base: Callable[[], NDArray[np.float64]],
        tolerance: float = PENETRATION_TOLERANCE,
    ) -> None:
        self.robot = robot
        self.collider = collider
        self.T_world_base = T_world_base
        self.tolerance = float(tolerance)
        self._lock = threading.Lock()
        self._last_refusal: GuardVerdict | None = None

    def check(self, tendons: NDArray[np.float64]) -> BodyCheck | None:
        """The body at ``tendons`` (N, 3) (m) against the obstacles (None without a scene)."""
        contact = self.contact(tendons)
        return None if contact is None else contact.check

    def contact(self, tendons: NDArray[np.float64]) -> ArmContact | None:
        """The body at ``tendons`` (N, 3) (m) against the obstacles, with the backbone
        checked (None without a scene); e.g. the measured arm's, for the readouts."""
        collider = self.collider()
        if collider is None:
            return None
        return body_contact(
            self.robot,
            tendons,
            collider=collider,
            T_world_base=self.T_world_base(),
            tolerance=self.tolerance,
        )

    def verdict(
        self, command: NDArray[np.float64], previous: NDArray[np.float64]
    ) -> GuardVerdict | None:
        """The refusal of ``command`` after ``previous`` (both (N, 3), m), or None to send it;
        nothing is recorded (a way is checked this way before it is played)."""
        check = self.check(command)
        if check is None or check.min_clearance >= -self.tolerance:
            return None
        before = self.check(previous)
        if before is not None and check.min_clearance > before.min_clearance:
            return None  # already in contact: moving out of it is allowed
        hit = np.flatnonzero(check.segment_clearance < -self.tolerance)
        names = tuple(sorted({obstacle_label(check.nearest_obstacle[i]) for i in hit}))
        return GuardVerdict(obstacles=names, clearance=check.min_clearance)

    def __call__(self, command: NDArray[np.float64], previous: NDArray[np.float64]) -> str:
        """Why ``command`` must not follow ``previous`` (both (N, 3), m), or "" to send it."""
        verdict = self.verdict(command, previous)
        if verdict is None:
            return ""
        with self._lock:
            self._last_refusal = verdict
        return verdict.reason

    @property
    def last_refusal(self) -> GuardVerdict | None:
        """The most recent refusal of a command, if any."""
        return self._last_refusal
