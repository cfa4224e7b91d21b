"""The arm's physics twin as a MuJoCo model (MJCF text), generated from the robot file.

Each module is cut into K rigid links (``robot.physics.links_per_module``). Its length is the
sum of K + 1 pieces, a half piece at each end and K - 1 full pieces between, with a joint
between pieces (a tangent polygon of the constant-curvature arc). Each of the K link bodies
carries, at its joint:

- ``axial``: a slide along the parent's axis that lengthens the piece below the joint,
- ``bend_x`` / ``bend_y``: two hinges bending the link (the module's two bending DOF),
- ``twist``: a hinge about the link axis (the torsionally stiff origami body), only with
  ``robot.physics.twist_joints``.

Stiffnesses per joint are the module's times the number of joints in series; damping is
stiffness x ``damping_time``. Three spatial tendons per module run through sites at the tendon
radius on every link, from the module's base plate to its end plate; each is pulled by a
position actuator on its length (the tendon's stiffness and damping; it can pull, never push,
so a tendon longer than its spool's rest length goes slack). The actuator's control is the
tendon's rest length ``L0 + l_j``, set from the motor model by the caller.

Frames: the model's world is the robot base frame at zero stage insertion (z along the unbent
arm); gravity is given in that frame. The base is a mocap body that a base linear stage moves
along z. SI units. Pure strings and numpy: MuJoCo compiles the text elsewhere.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal
from xml.sax.saxutils import quoteattr

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.kinematics import arc_parameters
from core.robot import TENDONS_PER_MODULE, Robot

ShapeKind = Literal["box", "sphere", "cylinder", "plane"]

ARM_GROUP = 1
"""contype of the arm's geoms; the obstacles' conaffinity (the arm never collides with itself)."""
OBSTACLE_GROUP = 2
"""contype of the obstacles' geoms; the arm's conaffinity."""
PLATE_HALF_THICKNESS = 0.0025
"""Half thickness of a drawn/colliding end plate (m)."""
CONTACT_TIME_CONSTANT = 0.002
"""Contact stiffness as MuJoCo's time constant (s), on every geom (a pair mixes its two), and
at least two time steps (what MuJoCo keeps stable): an arm folding onto the floor under a
payload sinks under a millimetre into it, ten times less than at MuJoCo's default 0.02 s."""


@dataclass(frozen=True, eq=False)
class ObstacleShape:
    """A fixed collision shape in the model's world (the robot base frame).

    Attributes:
        name: Shape name (reported with contacts).
        kind: "box", "sphere", "cylinder" or "plane" (an endless floor: solid below it).
        center: Centre (3,) (m); for a plane, any point on it.
        size: Box full extents (3,); sphere (radius,); cylinder (radius, height) along the
            shape's local z (m); a plane has none (0,).
        rotation: Orientation of the shape (3, 3), base frame; a plane's local z is its
            normal, pointing out of the solid side.
    """

    name: str
    kind: ShapeKind
    center: NDArray[np.float64]
    size: NDArray[np.float64]
    rotation: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))


@dataclass(frozen=True, eq=False)
class TwinOptions:
    """What the twin adds to the robot file.

    Attributes:
        gravity: Gravity in the base frame (3,) (m/s²); zeros for none.
        payload: Mass hung at the tip plate (kg), >= 0; changeable at run time.
        timestep: Physics time step (s).
        obstacles: Collision shapes (base frame).
    """

    gravity: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    payload: float = 0.0
    timestep: float = 0.001
    obstacles: tuple[ObstacleShape, ...] = ()

    def __post_init__(self) -> None:
        g = np.asarray(self.gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise InvalidInput("gravity", "expected 3 finite numbers (m/s²)")
        object.__setattr__(self, "gravity", g)
        if not math.isfinite(self.payload) or not 0.0 <= self.payload <= 5.0:
            raise InvalidInput("payload", f"must be in [0, 5] kg, got {self.payload!r}")
        if not math.isfinite(self.timestep) or not 1e-5 <= self.timestep <= 0.01:
            raise InvalidInput("timestep", f"must be in [1e-5, 0.01] s, got {self.timestep!r}")


def link_body(module: int, link: int) -> str:
    """Name of link ``link`` of module ``module``."""
    return f"m{module}_l{link}"


def plate_body(module: int) -> str:
    """Name of the end plate of module ``module``."""
    return f"m{module}_plate"


def tendon_name(module: int, tendon: int) -> str:
    """Name of tendon ``tendon`` (0..2) of module ``module`` (and of its actuator)."""
    return f"m{module}_t{tendon}"


BASE_BODY = "base"
PAYLOAD_BODY = "payload"


@dataclass(frozen=True)
class _ModuleNumbers:
    L0: float
    extension: float
    radius: float
    k_axial: float
    k_bend: float
    k_twist: float
    link_mass: float
    plate_mass: float


def _module_numbers(robot: Robot, i: int) -> _ModuleNumbers:
    m = robot.modules[i]
    p = robot.physics
    parts = p.mass_fractions()
    K = p.links_per_module
    return _ModuleNumbers(
        L0=m.min_length,
        extension=m.max_extension,
        radius=m.radius,
        k_axial=m.axial_stiffness,
        k_bend=p.module_bending_stiffness(axial_stiffness=m.axial_stiffness, radius=m.radius),
        k_twist=m.torsional_stiffness,
        link_mass=m.mass * (parts["body"] + parts["wires"]) / K,
        plate_mass=m.mass * (parts["motors"] + parts["pcb"]),
    )


def _f(x: float) -> str:
    return f"{x:.9g}"


def _v(xs: ArrayLike) -> str:
    return " ".join(_f(float(x)) for x in np.asarray(xs, dtype=float).ravel())


def _quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) of a rotation matrix."""
    m = np.asarray(R, dtype=float)
    w = math.sqrt(max(0.0, 1.0 + m[0, 0] + m[1, 1] + m[2, 2])) / 2.0
    x = math.copysign(
        math.sqrt(max(0.0, 1.0 + m[0, 0] - m[1, 1] - m[2, 2])) / 2.0, m[2, 1] - m[1, 2]
    )
    y = math.copysign(
        math.sqrt(max(0.0, 1.0 - m[0, 0] + m[1, 1] - m[2, 2])) / 2.0, m[0, 2] - m[2, 0]
    )
    z = math.copysign(
        math.sqrt(max(0.0, 1.0 - m[0, 0] - m[1, 1] + m[2, 2])) / 2.0, m[1, 0] - m[0, 1]
    )
    q = np.array([w, x, y, z])
    return q / np.linalg.norm(q)


def _obstacle_xml(shape: ObstacleShape) -> str:
    size = np.asarray(shape.size, dtype=float)
    if shape.kind == "box":
        if size.shape != (3,) or np.any(size <= 0):
            raise InvalidInput(f"obstacles.{shape.name}.size", "a box needs 3 extents > 0 (m)")
        geom_size = _v(size / 2.0)
    elif shape.kind == "sphere":
        if size.shape != (1,) or size[0] <= 0:
            raise InvalidInput(f"obstacles.{shape.name}.size", "a sphere needs a radius > 0 (m)")
        geom_size = _v(size)
    elif shape.kind == "cylinder":
        if size.shape != (2,) or np.any(size <= 0):
            raise InvalidInput(
                f"obstacles.{shape.name}.size", "a cylinder needs radius and height > 0 (m)"
            )
        geom_size = _v([size[0], size[1] / 2.0])
    elif shape.kind == "plane":
        if size.size != 0:
            raise InvalidInput(f"obstacles.{shape.name}.size", "a plane has no size")
        geom_size = "0 0 1"  # endless (MuJoCo draws it with 1 m grid lines)
    else:
        raise InvalidInput(f"obstacles.{shape.name}.kind", f"unknown shape {shape.kind!r}")
    return (
        f'    <geom name={quoteattr("obstacle:" + shape.name)} type="{shape.kind}" '
        f'size="{geom_size}" pos="{_v(shape.center)}" quat="{_v(_quat(shape.rotation))}" '
        f'contype="{OBSTACLE_GROUP}" conaffinity="{ARM_GROUP}" rgba="0.6 0.6 0.65 0.4"/>'
    )


def _ring_inertia(mass: float, radius: float) -> str:
    ixx = max(mass * radius**2 / 2.0, 1e-9)
    return _v([ixx, ixx, 1.9 * ixx])  # a ring, a little short of A + B = C


def arm_mjcf(robot: Robot, *, options: TwinOptions | None = None) -> str:
    """The MJCF text of ``robot``'s physics twin.

    Args:
        robot: The robot file (modules, actuation, physics block).
        options: Gravity, payload, time step and obstacles.

    Returns:
        A complete ``<mujoco>`` document; bodies, joints, tendons and actuators are named by
        :func:`link_body`, :func:`plate_body`, :func:`tendon_name` and ``{link}_{joint}``.
    """
    opts = options or TwinOptions()
    K = robot.physics.links_per_module
    tau = robot.physics.damping_time
    armature = f' armature="{_f(robot.physics.armature)}"'
    lines = [
        f"<mujoco model={quoteattr(robot.name + '_twin')}>",
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(opts.timestep)}" gravity="{_v(opts.gravity)}" '
        'integrator="implicitfast"/>',
        "  <default>",
        f'    <geom solref="{_f(max(CONTACT_TIME_CONSTANT, 2.0 * opts.timestep))} 1"/>',
        "  </default>",
        "  <worldbody>",
    ]
    lines.extend(_obstacle_xml(shape) for shape in opts.obstacles)
    lines.append(f'    <body name="{BASE_BODY}" mocap="true">')
    close = ["    </body>"]
    indent = "      "
    sigma = 2.0 * np.pi * np.arange(TENDONS_PER_MODULE) / TENDONS_PER_MODULE
    for i in range(robot.n_modules):
        n = _module_numbers(robot, i)
        h0 = n.L0 / K
        h_mid = (n.L0 + 0.5 * n.extension) / K
        ext_full = n.extension / K
        rest = robot.physics.rest_length_fraction
        for j in range(TENDONS_PER_MODULE):
            x, y = n.radius * math.cos(sigma[j]), n.radius * math.sin(sigma[j])
            lines.append(f'{indent}<site name="{tendon_name(i, j)}_s0" pos="{_v([x, y, 0])}"/>')
        for k in range(K):
            half = k == 0
            ext = ext_full / 2.0 if half else ext_full
            k_axial = n.k_axial * (2 * K if half else K)
            k_bend, k_twist = n.k_bend * K, n.k_twist * K
            piece = h_mid / 2.0 if k == K - 1 else h_mid
            name = link_body(i, k)
            lines.append(f'{indent}<body name="{name}" pos="0 0 {_f(h0 / 2 if half else h0)}">')
            lines.append(
                f'{indent}  <inertial pos="0 0 {_f(piece / 2)}" mass="{_f(n.link_mass)}" '
                f'diaginertia="{_ring_inertia(n.link_mass, n.radius)}"/>'
            )
            lines.append(
                f'{indent}  <joint name="{name}_axial" type="slide" axis="0 0 1" '
                f'range="{_f(-0.02 * ext)} {_f(1.02 * ext)}" stiffness="{_f(k_axial)}" '
                f'springref="{_f(rest * ext)}" damping="{_f(tau * k_axial)}"{armature}/>'
            )
            hinges = (("1 0 0", "bend_x"), ("0 1 0", "bend_y"))
            # Alternate the hinge order link by link: the twist that two finite rotations in
            # one order leave behind cancels in the next link instead of adding up.
            for axis, label in hinges if k % 2 == 0 else hinges[::-1]:
                lines.append(
                    f'{indent}  <joint name="{name}_{label}" type="hinge" axis="{axis}" '
                    f'stiffness="{_f(k_bend)}" damping="{_f(tau * k_bend)}"{armature}/>'
                )
            if robot.physics.twist_joints:
                lines.append(
                    f'{indent}  <joint name="{name}_twist" type="hinge" axis="0 0 1" '
                    f'stiffness="{_f(k_twist)}" damping="{_f(tau * k_twist)}"{armature}/>'
                )
            # Capsules collide fast and analytically; their round ends overlap the next link,
            # except at the arm's tip, which is a flat cylinder like the plate it ends at.
            shape = "cylinder" if i == robot.n_modules - 1 and k == K - 1 else "capsule"
            lines.append(
                f'{indent}  <geom name="{name}_body" type="{shape}" '
                f'size="{_f(n.radius)} {_f(piece / 2)}" pos="0 0 {_f(piece / 2)}" '
                f'contype="{ARM_GROUP}" conaffinity="{OBSTACLE_GROUP}" mass="0" '
                'rgba="0.59 0.7 0.84 0.5"/>'
            )
            for j in range(TENDONS_PER_MODULE if k < K - 1 else 0):
                # At the middle of the full piece above the joint: where a tangent polygon
                # touches the arc, so the site lies on the constant-curvature tendon path.
                x, y = n.radius * math.cos(sigma[j]), n.radius * math.sin(sigma[j])
                site = _v([x, y, h_mid / 2])
                lines.append(f'{indent}  <site name="{tendon_name(i, j)}_s{k + 1}" pos="{site}"/>')
            close.append(f"{indent}</body>")
            indent += "  "
        plate = plate_body(i)
        ext = ext_full / 2.0
        k_axial = n.k_axial * 2 * K
        lines.append(f'{indent}<body name="{plate}" pos="0 0 {_f(h0 / 2)}">')
        lines.append(
            f'{indent}  <inertial pos="0 0 0" mass="{_f(n.plate_mass)}" '
            f'diaginertia="{_ring_inertia(n.plate_mass / 2, n.radius)}"/>'
        )
        lines.append(
            f'{indent}  <joint name="{plate}_axial" type="slide" axis="0 0 1" '
            f'range="{_f(-0.02 * ext)} {_f(1.02 * ext)}" stiffness="{_f(k_axial)}" '
            f'springref="{_f(rest * ext)}" damping="{_f(tau * k_axial)}"{armature}/>'
        )
        lines.append(
            f'{indent}  <geom name="{plate}_geom" type="cylinder" '
            f'size="{_f(n.radius)} {_f(PLATE_HALF_THICKNESS)}" contype="{ARM_GROUP}" '
            f'conaffinity="{OBSTACLE_GROUP}" mass="0" rgba="0.67 0.84 0.92 0.8"/>'
        )
        for j in range(TENDONS_PER_MODULE):
            x, y = n.radius * math.cos(sigma[j]), n.radius * math.sin(sigma[j])
            lines.append(f'{indent}  <site name="{tendon_name(i, j)}_s{K}" pos="{_v([x, y, 0])}"/>')
        close.append(f"{indent}</body>")
        indent += "  "
    payload = max(opts.payload, 1e-9)
    lines.append(f'{indent}<body name="{PAYLOAD_BODY}" pos="0 0 0">')
    lines.append(
        f'{indent}  <inertial pos="0 0 0" mass="{_f(payload)}" diaginertia="1e-9 1e-9 1e-9"/>'
    )
    lines.append(f"{indent}</body>")
    lines.extend(reversed(close))
    lines.append("  </worldbody>")
    lines.append("  <tendon>")
    for i in range(robot.n_modules):
        for j in range(TENDONS_PER_MODULE):
            lines.append(f'    <spatial name="{tendon_name(i, j)}" width="0.001">')
            lines.extend(f'      <site site="{tendon_name(i, j)}_s{s}"/>' for s in range(K + 1))
            lines.append("    </spatial>")
    lines.append("  </tendon>")
    lines.append("  <actuator>")
    k_t, c_t = robot.physics.tendon_stiffness, robot.physics.tendon_damping
    for i in range(robot.n_modules):
        for j in range(TENDONS_PER_MODULE):
            lines.append(
                f'    <position name="{tendon_name(i, j)}" tendon="{tendon_name(i, j)}" '
                f'kp="{_f(k_t)}" kv="{_f(c_t)}" forcerange="-1000 0"/>'
            )
    lines.append("  </actuator>")
    lines.append("</mujoco>")
    return "\n".join(lines) + "\n"


def tendon_rest_lengths(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """Actuator controls: the rest length of every tendon (N, 3) (m) at extensions ``tendons``.

    A real tendon of length ``L0 + l_j`` follows its arc; the twin's tendon is a polyline
    through one site per piece, which is shorter than the arc it spans by the chord factor
    ``sin(b/2) / (b/2)`` for a bend ``b = theta / K`` per joint. The rest length is scaled by
    that factor (theta from the same extensions), so the chain bends by theta and not by
    theta over the chord factor; what is left is of fourth order in ``b``.
    """
    return rest_lengths_of_valid(robot, robot.check_tendons(tendons))


def rest_lengths_of_valid(robot: Robot, tendons: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`tendon_rest_lengths` of extensions (N, 3) already known to be valid (fast path)."""
    l1, l2, l3 = tendons[:, 0], tendons[:, 1], tendons[:, 2]
    spread = l1 * l1 + l2 * l2 + l3 * l3 - l1 * l2 - l1 * l3 - l2 * l3
    theta = 2.0 * np.sqrt(np.maximum(spread, 0.0)) / (3.0 * robot.radii)  # paper A1.3
    half_bend = theta / (2.0 * robot.physics.links_per_module)
    chord = np.sinc(half_bend / np.pi)  # numpy's sinc is sin(pi x) / (pi x)
    return (robot.min_lengths[:, None] + tendons) * chord[:, None]


def joint_positions(robot: Robot, tendons: ArrayLike) -> dict[str, float]:
    """Joint positions of the twin's chain bent into the constant-curvature arcs of ``tendons``.

    A starting state close to the static equilibrium without gravity (the twin then settles).

    Returns:
        Joint name -> position (m or rad).
    """
    arcs = arc_parameters(robot, tendons)
    K = robot.physics.links_per_module
    out: dict[str, float] = {}
    for i, (S, theta, phi) in enumerate(np.asarray(arcs, dtype=float)):
        ext = (S - robot.modules[i].min_length) / K
        beta = theta / K
        for k in range(K):
            name = link_body(i, k)
            out[f"{name}_axial"] = ext / 2.0 if k == 0 else ext
            out[f"{name}_bend_x"] = -beta * math.sin(phi)
            out[f"{name}_bend_y"] = beta * math.cos(phi)
            if robot.physics.twist_joints:
                out[f"{name}_twist"] = 0.0
        out[f"{plate_body(i)}_axial"] = ext / 2.0
    return out


def obstacle_names(shapes: Sequence[ObstacleShape]) -> list[str]:
    """Geom names of ``shapes`` in the model."""
    return ["obstacle:" + s.name for s in shapes]
