"""The arm's physics twin in MuJoCo: compile the generated model, step it, read it out.

The model text comes from :func:`core.physics.arm_mjcf`; this class owns the compiled
``MjModel``/``MjData`` and offers what the device, the studio and the benchmark need: tendon
rest lengths in, tip and link poses, tendon lengths and contacts out. Not thread-safe: the
physics device steps it from one thread under its lock. Frames: the robot base frame at zero
stage insertion (the model's world), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.devices.physics.engine import mujoco
from core.errors import InvalidInput
from core.physics import (
    BASE_BODY,
    PAYLOAD_BODY,
    TwinOptions,
    arm_mjcf,
    joint_positions,
    link_body,
    plate_body,
    rest_lengths_of_valid,
    tendon_name,
    tendon_rest_lengths,
)
from core.robot import TENDONS_PER_MODULE, Robot


@dataclass(frozen=True)
class Contact:
    """One contact between the arm and an obstacle.

    Attributes:
        obstacle: The obstacle's name in the scene.
        module: Module index of the touching link.
        link: Link index within the module (``links_per_module`` for the end plate).
        position: Contact point, base frame (3,) (m).
        force: Normal force magnitude (N).
    """

    obstacle: str
    module: int
    link: int
    position: tuple[float, float, float]
    force: float


class ArmTwin:
    """A compiled physics twin of ``robot``.

    Args:
        robot: The robot file (its ``physics`` block sets the model).
        options: Gravity, payload, time step and obstacles.
        tendons: Tendon extensions (N, 3) (m) to start from, bent into their arcs;
            default the straight, compressed arm.

    Raises:
        InvalidInput: bad options or a model MuJoCo refuses (field ``robot.physics``).
    """

    def __init__(
        self, robot: Robot, *, options: TwinOptions | None = None, tendons: ArrayLike | None = None
    ) -> None:
        self.robot = robot
        self.options = options or TwinOptions()
        self.xml = arm_mjcf(robot, options=self.options)
        try:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
        except ValueError as exc:
            raise InvalidInput("robot.physics", f"MuJoCo refused the model: {exc}") from exc
        self.data = mujoco.MjData(self.model)
        m = self.model
        n, K = robot.n_modules, robot.physics.links_per_module
        self._actuators = np.array(
            [m.actuator(tendon_name(i, j)).id for i in range(n) for j in range(TENDONS_PER_MODULE)]
        )
        self._tendons = np.array(
            [m.tendon(tendon_name(i, j)).id for i in range(n) for j in range(TENDONS_PER_MODULE)]
        )
        self._link_bodies = np.array(
            [m.body(link_body(i, k)).id for i in range(n) for k in range(K)]
            + [m.body(plate_body(i)).id for i in range(n)]
        )
        self._plates = np.array([m.body(plate_body(i)).id for i in range(n)])
        self._payload = m.body(PAYLOAD_BODY).id
        self._mocap = int(m.body_mocapid[m.body(BASE_BODY).id])
        self._body_part: dict[int, tuple[int, int]] = {}
        for i in range(n):
            for k in range(K):
                self._body_part[m.body(link_body(i, k)).id] = (i, k)
            self._body_part[m.body(plate_body(i)).id] = (i, K)
        self._obstacle_geoms = {
            g: m.geom(g).name.removeprefix("obstacle:")
            for g in range(m.ngeom)
            if m.geom(g).name.startswith("obstacle:")
        }
        self.set_payload(self.options.payload)
        self.reset(robot.straight_tendons() if tendons is None else tendons)

    @property
    def timestep(self) -> float:
        """Physics time step (s)."""
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        """Simulated time since the last reset (s)."""
        return float(self.data.time)

    def reset(self, tendons: ArrayLike) -> None:
        """Put the arm at rest in the constant-curvature shape of ``tendons`` (N, 3) (m)."""
        q = self.robot.check_tendons(tendons, name="tendons")
        mujoco.mj_resetData(self.model, self.data)
        for name, value in joint_positions(self.robot, q).items():
            self.data.qpos[self.model.joint(name).qposadr[0]] = value
        self.set_tendons(q)
        mujoco.mj_forward(self.model, self.data)

    def set_tendons(self, tendons: ArrayLike) -> None:
        """Set the tendon rest lengths from spool extensions (N, 3) (m) (actuator controls)."""
        self.data.ctrl[self._actuators] = tendon_rest_lengths(self.robot, tendons).ravel()

    def set_valid_tendons(self, tendons: NDArray[np.float64]) -> None:
        """:meth:`set_tendons` for in-bound extensions (N, 3) (the motor model's; no checks)."""
        self.data.ctrl[self._actuators] = rest_lengths_of_valid(self.robot, tendons).ravel()

    def set_payload(self, kg: float) -> None:
        """Hang ``kg`` at the tip plate (0 for none); takes effect at the next step."""
        if not np.isfinite(kg) or not 0.0 <= kg <= 5.0:
            raise InvalidInput("payload", f"must be in [0, 5000] g, got {kg * 1e3:g} g")
        self.model.body_mass[self._payload] = max(float(kg), 1e-9)
        self.payload = float(kg)

    def set_stage(self, insertion: float) -> None:
        """Move the base along its axis by ``insertion`` (m) (a base linear stage)."""
        self.data.mocap_pos[self._mocap] = (0.0, 0.0, float(insertion))

    @property
    def stage(self) -> float:
        """Where the base stage has moved the base along its axis (m)."""
        return float(self.data.mocap_pos[self._mocap][2])

    def max_joint_speed(self) -> float:
        """The fastest joint's speed now (rad/s or m/s)."""
        return float(np.abs(self.data.qvel).max())

    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` time steps."""
        mujoco.mj_step(self.model, self.data, nstep=int(n))

    def settle(self, *, max_time: float = 5.0, speed_tol: float = 1e-5) -> float:
        """Step until every joint moves slower than ``speed_tol`` or ``max_time`` passes.

        Returns:
            The simulated time it took (s).
        """
        start = self.data.time
        chunk = max(1, round(0.05 / self.timestep))
        while self.data.time - start < max_time:
            self.step(chunk)
            if np.abs(self.data.qvel).max() < speed_tol:
                break
        return float(self.data.time - start)

    def tip_pose(self) -> NDArray[np.float64]:
        """T_base_tip (4, 4) of the last end plate (m)."""
        return self._pose(int(self._plates[-1]))

    def plate_poses(self) -> NDArray[np.float64]:
        """Pose of every module's end plate (N, 4, 4), base frame (m)."""
        return np.stack([self._pose(int(b)) for b in self._plates])

    def link_poses(self) -> NDArray[np.float64]:
        """Pose of every link (N*K links, module by module, then the N plates) (B, 4, 4)."""
        ids = self._link_bodies
        T = np.zeros((len(ids), 4, 4))
        T[:, :3, :3] = self.data.xmat[ids].reshape(-1, 3, 3)
        T[:, :3, 3] = self.data.xpos[ids]
        T[:, 3, 3] = 1.0
        return T

    def tendon_lengths(self) -> NDArray[np.float64]:
        """Current length of every tendon (N, 3) (m)."""
        return self.data.ten_length[self._tendons].reshape(self.robot.n_modules, 3).copy()

    def tendon_tensions(self) -> NDArray[np.float64]:
        """Tension of every tendon (N, 3) (N); 0 when slack."""
        force = self.data.actuator_force[self._actuators]
        return np.maximum(-force, 0.0).reshape(self.robot.n_modules, 3)

    def contacts(self) -> list[Contact]:
        """Every contact between the arm and an obstacle now, with its normal force."""
        out = []
        wrench = np.zeros(6)
        for c in range(self.data.ncon):
            con = self.data.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            obstacle_geom, arm_geom = (g1, g2) if g1 in self._obstacle_geoms else (g2, g1)
            if obstacle_geom not in self._obstacle_geoms:
                continue
            part = self._body_part.get(int(self.model.geom_bodyid[arm_geom]))
            if part is None:
                continue
            mujoco.mj_contactForce(self.model, self.data, c, wrench)
            out.append(
                Contact(
                    obstacle=self._obstacle_geoms[obstacle_geom],
                    module=part[0],
                    link=part[1],
                    position=(float(con.pos[0]), float(con.pos[1]), float(con.pos[2])),
                    force=float(abs(wrench[0])),
                )
            )
        return out

    def obstacle_names(self) -> list[str]:
        """Names of the scene obstacles in the model (sorted, each once)."""
        return sorted(set(self._obstacle_geoms.values()))

    def _pose(self, body: int) -> NDArray[np.float64]:
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[body].reshape(3, 3)
        T[:3, 3] = self.data.xpos[body]
        return T
