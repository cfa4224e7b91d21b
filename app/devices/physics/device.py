"""The physics device: the arm's MuJoCo twin, driven by the motor model, as a :class:`Device`.

A daemon thread keeps the twin in step with the wall clock at its physics rate (1 kHz by
default): each step advances every tendon motor (:func:`core.control.motor_step`), sets the
tendons' rest lengths from the motor positions and steps MuJoCo once. Measurements are the
motors' encoder readings, as on the hardware; the twin adds what the hardware does not report
but a tracker would see: the tip pose, every link's pose and the contacts.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from app.devices.motor_device import MotorDevice
from app.devices.physics.holding import Holding, floor_of, holding
from app.devices.physics.scene_shapes import twin_options
from app.devices.physics.twin import ArmTwin, Contact
from app.process.threads import StoppableThread
from app.scenes import Scene
from core.control import MotorParams, MotorState, encoder_reading, motor_step
from core.errors import InvalidInput
from core.physics import TwinOptions, arm_mjcf
from core.robot import Robot

MAX_CATCH_UP = 0.05
"""Most simulated time one loop iteration runs (s): a twin behind the clock catches up in
pieces, so commands and snapshots are taken between them."""
MAX_LAG = 1.0
"""How far the twin may fall behind the clock and still catch up (s): a stall of the process
(a garbage collection, a long plan holding the interpreter) is made up for at several times real
time; beyond it the lost time is given up (counted in
:attr:`PhysicsSnapshot.real_time_factor`)."""
MAX_PAYLOAD_GRAMS = 5000.0
MOTOR_PERIOD_STEPS = 5
"""Physics steps per motor-model update (5 ms at 1 kHz: the motor positions, and so the
tendon rest lengths, are held for that long, as a 200 Hz motor controller would; MuJoCo runs
those steps in one call)."""
THREAD_PERIOD = 0.005
"""Seconds between the physics thread's catch-ups with the wall clock."""
RECENT_WINDOW = 2.0
"""Wall time over which :attr:`PhysicsSnapshot.recent_real_time_factor` is measured (s)."""
START_SETTLE = 1.0
"""Most simulated time the twin settles in its start state, when built and when reset (s)."""
REST_SPEED = 1e-3
"""Joint speed (rad/s or m/s) below which every joint counts as at rest."""


@dataclass(frozen=True, eq=False)
class PhysicsSnapshot:
    """What the twin looked like after its latest step.

    Attributes:
        time: Simulated time (s).
        T_base_tip: Tip pose (4, 4), base frame (m).
        link_poses: Every link then every end plate (B, 4, 4), base frame (m).
        contacts: Arm-obstacle contacts.
        tendon_tensions: Tension of every tendon (N, 3) (N).
        payload: Tip payload (kg).
        real_time_factor: Simulated over wall time since connect (1 = real time).
        step_cost: Mean wall time of one physics step, motor model included (s).
        recent_real_time_factor: Simulated over wall time in the last ``RECENT_WINDOW``
            seconds (the rate now, without start-up).
        at_rest: Whether every joint moves slower than ``REST_SPEED``.
    """

    time: float
    T_base_tip: NDArray[np.float64]
    link_poses: NDArray[np.float64]
    contacts: tuple[Contact, ...]
    tendon_tensions: NDArray[np.float64]
    payload: float
    real_time_factor: float
    step_cost: float
    recent_real_time_factor: float = math.nan
    at_rest: bool = False


class PhysicsDevice(MotorDevice):
    """The arm simulated in MuJoCo behind the motor model.

    Args:
        robot: The robot file (modules, actuation, physics block).
        options: Gravity (base frame), payload, time step and obstacles of the twin.
        initial: Starting tendon extensions (N, 3) (m); default the straight, compressed arm.
            :meth:`reset_twin` returns to them (and to the payload of ``options``).
        clock: Monotonic clock (s).

    Raises:
        InvalidInput: bad robot physics parameters or options (the field is named).
    """

    kind = "physics"

    def __init__(
        self,
        robot: Robot,
        *,
        options: TwinOptions | None = None,
        initial: NDArray[np.float64] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.robot = robot
        self.params = MotorParams.from_actuation(robot.actuation)
        start = robot.check_tendons(
            robot.straight_tendons() if initial is None else initial, name="initial"
        )
        self.twin = ArmTwin(robot, options=options, tendons=start)
        self.twin.settle(max_time=START_SETTLE)
        self._start = start.copy()
        self._start_payload = self.twin.payload
        self._clock = clock
        self._lock = threading.Lock()
        self._step_lock = threading.Lock()  # held while the twin steps, rebuilds or resets
        self._motors = MotorState.at_rest(start)
        self._target = start.copy()
        self._measured = self._read_encoders(start)
        self._pending_payload: float | None = None
        self._pending_stage: float | None = None
        self._pending_options: TwinOptions | None = None
        self._motor_clock = 0  # physics steps since the last motor update
        self._progress: list[tuple[float, float]] = []  # (wall, simulated) time per advance
        self._timestamp = clock()
        self._connected = False
        self._estopped = False
        self._led = False
        self._faults: list[str] = []
        self._wall_start = 0.0
        self._sim_start = 0.0
        self._step_time = 0.0
        self._steps = 0
        self._snapshot = self._take_snapshot(real_time_factor=0.0)
        self.commands_received = 0
        self._worker = StoppableThread(self._run, name="physics-device")

    def _read_encoders(self, position: NDArray[np.float64]) -> NDArray[np.float64]:
        return encoder_reading(position, metres_per_count=self.params.metres_per_count)

    # Device.
    def connect(self) -> None:
        """Start the physics thread (idempotent)."""
        with self._lock:
            if self._worker.running:
                return
            self._connected = True
            self._timestamp = self._clock()
            self._wall_start, self._sim_start = self._clock(), self.twin.time
            self._worker.start()

    def _run(self, stop: threading.Event) -> None:
        dt = self.twin.timestep
        wall_origin, sim_origin = self._clock(), self.twin.time
        while not stop.wait(THREAD_PERIOD):
            behind = (self._clock() - wall_origin) - (self.twin.time - sim_origin)
            if behind > MAX_LAG:  # too far behind: give up the lost time
                wall_origin += behind - MAX_LAG
                behind = MAX_LAG
            n = min(math.floor(behind / dt), round(MAX_CATCH_UP / dt))
            if n > 0:
                self.advance(n)

    def advance(self, steps: int) -> None:
        """Run ``steps`` physics steps now (the thread does this; callable without it)."""
        with self._step_lock:
            self._advance(steps)

    def _advance(self, steps: int) -> None:
        dt = self.twin.timestep
        with self._lock:
            target = self._motors.position if self._estopped else self._target
            payload, self._pending_payload = self._pending_payload, None
            stage, self._pending_stage = self._pending_stage, None
            options, self._pending_options = self._pending_options, None
        if options is not None:  # a new scene: rebuild the twin where the motors are
            twin = ArmTwin(self.robot, options=options, tendons=self._motors.position)
            twin.settle(max_time=0.5)
            twin.data.time = self.twin.time  # the clock runs on
            self.twin = twin
        if payload is not None:
            self.twin.set_payload(payload)
        if stage is not None:
            self.twin.set_stage(stage)
        motors = self._motors
        t0 = time.perf_counter()
        left = steps
        while left > 0:
            if self._motor_clock == 0:  # a motor update, held for MOTOR_PERIOD_STEPS steps
                motors = motor_step(
                    motors,
                    target,
                    dt * MOTOR_PERIOD_STEPS,
                    params=self.params,
                    lower=self.robot.tendon_lower,
                    upper=self.robot.tendon_upper,
                )
                self.twin.set_valid_tendons(motors.position)
            n = min(left, MOTOR_PERIOD_STEPS - self._motor_clock)
            self.twin.step(n)
            self._motor_clock = (self._motor_clock + n) % MOTOR_PERIOD_STEPS
            left -= n
        elapsed = time.perf_counter() - t0
        wall = self._clock() - self._wall_start
        rtf = (self.twin.time - self._sim_start) / wall if wall > 0 else 0.0
        now = self._clock()
        self._progress.append((now, self.twin.time))
        while len(self._progress) > 2 and now - self._progress[1][0] >= RECENT_WINDOW:
            self._progress.pop(0)
        (w0, s0), (w1, s1) = self._progress[0], self._progress[-1]
        recent = (s1 - s0) / (w1 - w0) if w1 > w0 else math.nan
        with self._lock:
            self._steps += steps
            self._step_time += elapsed
            if self._estopped:  # stopped while stepping: halt where the motors got to
                motors = MotorState.at_rest(motors.position)
                self._target = motors.position.copy()
            self._motors = motors
            self._measured = self._read_encoders(motors.position)
            self._timestamp = self._clock()
            self._snapshot = self._take_snapshot(real_time_factor=rtf, recent=recent)

    def _take_snapshot(
        self, *, real_time_factor: float, recent: float = math.nan
    ) -> PhysicsSnapshot:
        return PhysicsSnapshot(
            time=self.twin.time,
            T_base_tip=self.twin.tip_pose(),
            link_poses=self.twin.link_poses(),
            contacts=tuple(self.twin.contacts()),
            tendon_tensions=self.twin.tendon_tensions(),
            payload=self.twin.payload,
            real_time_factor=real_time_factor,
            step_cost=self._step_time / self._steps if self._steps else math.nan,
            recent_real_time_factor=recent,
            at_rest=self.twin.max_joint_speed() < REST_SPEED,
        )

    # What the twin adds.
    def measured_tip(self) -> NDArray[np.float64]:
        """T_base_tip (4, 4) of the twin's tip after the latest step (m)."""
        with self._lock:
            return self._snapshot.T_base_tip.copy()

    def snapshot(self) -> PhysicsSnapshot:
        """Link poses, contacts, tensions and timing after the latest step."""
        with self._lock:
            return self._snapshot

    def extra_state(self) -> dict[str, Any]:
        """The twin's readouts for the studio state: payload, whether it holds its pose (not
        beyond what the arm can hold), has folded onto the floor, is at rest, its real-time
        factor and contacts."""
        snap = self.snapshot()
        hold = self.holding(snap)
        return {
            "payload": snap.payload,
            "holds": hold.holds,
            "folded": hold.fold_clearance is not None,
            "at_rest": snap.at_rest,
            "simulated_time": snap.time,
            "real_time_factor": snap.real_time_factor,
            "recent_real_time_factor": snap.recent_real_time_factor,
            "contacts": [
                {
                    "obstacle": c.obstacle,
                    "module": c.module,
                    "link": c.link,
                    "position": list(c.position),
                    "force": c.force,
                }
                for c in snap.contacts
            ],
        }

    @property
    def start_payload(self) -> float:
        """The payload (kg) the twin started with and :meth:`reset_twin` returns to."""
        return self._start_payload

    def holding(self, snapshot: PhysicsSnapshot | None = None) -> Holding:
        """Whether the twin (of ``snapshot``, default the latest) holds the pose of its measured
        tendons, or has folded onto the floor or sags beyond what the arm can hold."""
        snap = snapshot or self.snapshot()
        measured = np.clip(
            self.read_state().measured_tendons, self.robot.tendon_lower, self.robot.tendon_upper
        )
        options = self.twin.options
        return holding(
            self.robot,
            T_base_tip=snap.T_base_tip,
            contacts=snap.contacts,
            tendons=measured,
            gravity=options.gravity,
            floor=floor_of(options.obstacles),
        )

    def reset_twin(self) -> NDArray[np.float64]:
        """Put the twin back in its start state: the body at rest in the shape of the start
        tendons (settled as when built), the motors there and stopped, the start payload.
        The scene, the base stage, the e-stop and the clock carry on.

        Returns:
            The start tendons (N, 3) (m): the motors' position and target now.
        """
        with self._step_lock:
            twin = self.twin
            clock, stage = twin.time, twin.stage
            twin.set_payload(self._start_payload)
            twin.reset(self._start)
            twin.set_stage(stage)
            twin.settle(max_time=START_SETTLE)
            twin.data.time = clock  # the clock runs on
            with self._lock:
                self._pending_payload = None
                self._motors = MotorState.at_rest(self._start)
                self._target = self._start.copy()
                self._measured = self._read_encoders(self._start)
                self._motor_clock = 0
                self._timestamp = self._clock()
                before = self._snapshot
                self._snapshot = self._take_snapshot(
                    real_time_factor=before.real_time_factor,
                    recent=before.recent_real_time_factor,
                )
        return self._start.copy()

    def set_payload(self, grams: float) -> None:
        """Hang ``grams`` at the tip from the next step on (0 removes it).

        Raises:
            InvalidInput: not a number in [0, 5000] g (field ``payload``).
        """
        if not math.isfinite(grams) or not 0.0 <= grams <= MAX_PAYLOAD_GRAMS:
            raise InvalidInput("payload", f"must be in [0, {MAX_PAYLOAD_GRAMS:g}] g, got {grams}")
        with self._lock:
            self._pending_payload = grams / 1000.0
        if not self._worker.running:
            self.advance(1)

    def set_stage(self, insertion: float) -> None:
        """Move the base stage to ``insertion`` (m) along the base axis from the next step."""
        if not math.isfinite(insertion):
            raise InvalidInput("stage", f"must be finite, got {insertion}")
        with self._lock:
            self._pending_stage = float(insertion)

    def set_scene(self, scene: Scene | None) -> None:
        """Collide with ``scene``'s obstacles (None: none) and take its gravity, from the next
        step; the twin is rebuilt where the motors are, the payload kept, the stage at 0."""
        options = twin_options(self.robot, scene, payload_grams=self.twin.payload * 1000.0)
        same = arm_mjcf(self.robot, options=options) == self.twin.xml
        with self._lock:
            if not same:  # the scene the twin has already: nothing to rebuild
                self._pending_options = options
            self._pending_stage = 0.0
        if not self._worker.running:
            self.advance(1)

    def obstacle_names(self) -> list[str]:
        """Names of the obstacles the twin collides with now."""
        return self.twin.obstacle_names()
