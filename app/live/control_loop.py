"""The fixed-rate teleop loop: latest target -> warm-started IK -> safety layer -> device.

GUI callbacks and REST requests only store the latest target (:meth:`ControlLoop.set_target`);
the loop thread picks it up at its own rate, solves IK warm-started from the previous solution,
commands the device through the :class:`~app.devices.safety.SafetyLayer` and hands a
:class:`ControlFrame` to its listener (the studio pushes the scene inside ``server.atomic()``).
While a trajectory plays, the playback supplies the plan instead of IK.

One source drives the arm at a time, the current playback or the teleop target:

- While a playback drives, the target follows the measured arm's tip (the gizmo drawn on it),
  so a new target always starts from where the arm is.
- A new target during a playback takes over: the playback pauses and stays the current one
  (it can be resumed), and IK starts from the measured arm, not from the playback's plan.

The rules of motion live here and in the safety layer, not in the panels that start motion:

- While the e-stop is active nothing moves: new targets and playbacks are refused with
  :class:`~app.devices.motion_refused.EStopActive` (one message for every source), a playback
  is paused and its clock does not run, and the plan is held at the measured arm ("held").
- A command the safety layer's guard refuses (a collision with the loaded scene) is not sent:
  the arm stays at the last safe configuration, the frame says why, and a playback pauses.
- When a playback stops advancing (it ends, pauses or is refused) the target moves to the tip
  of where the arm was sent, so teleop resumes from there instead of from a stale target.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.devices.base import DeviceState
from app.devices.motion_refused import ESTOP_MESSAGE, CollisionRefused, EStopActive
from app.devices.safety import SafetyLayer
from app.live.collision_guard import ArmContact
from app.live.playback import PlaybackStatus, TrajectoryPlayback
from core.errors import InvalidInput
from core.ik import IKMethod, IKOptions, IKSolution, check_method, solve_ik
from core.kernel_cache import kernels_built
from core.kinematics import forward_kinematics
from core.robot import Robot
from core.targets import Target, TargetKind

_log = logging.getLogger(__name__)

TARGET_KINDS: tuple[TargetKind, ...] = ("pose", "position_axis", "position")

TELEOP_IK_OPTIONS = IKOptions(restarts=0)
"""Live teleop keeps to one warm-started solve per target: restarts cost frames."""
CONTACT_PERIOD = 0.25
"""Least time between checks of the measured arm against the scene (s): a check costs
milliseconds, a readout needs no more."""

MotionSource = Literal["teleop", "playback"]
"""What supplies the plan: IK towards the teleop target, or the current playback."""
CommandRoute = Callable[[NDArray[np.float64]], NDArray[np.float64]]
"""Where plans go instead of ``safety.command``; returns what was commanded."""
ContactCheck = Callable[[NDArray[np.float64]], ArmContact | None]
"""The measured arm's body (tendons (N, 3), m) against the scene; None without one."""


@dataclass(frozen=True, eq=False)
class ControlFrame:
    """What one loop iteration did.

    Attributes:
        time: Monotonic time of the iteration (s).
        target: The target being tracked (base frame).
        target_kind: Which part of the target IK was asked to meet.
        method: IK method in use.
        planned: The plan (N, 3) (m): the IK solution, or the playback sample.
        commanded: What the safety layer actually sent (N, 3) (m); the last sent if none.
        measured: What the device reports (N, 3) (m).
        solution: The latest IK solution (None before the first solve).
        solved: Whether this iteration ran a new IK solve.
        device: The device's state.
        playback: Playback status, or None when teleoperating.
        rejected: Why the last command was refused, or "".
        held: Whether the e-stop holds the arm (the plan is the measured arm).
        blocked: Whether the last command was refused by the collision guard.
        first_use: How the latest solve's time was spent: "compiling" (it built a kernel:
            the time is the compiler's), "loading" (the first solve of this loop: kernels
            loaded), or "" (a plain solve).
        source: What supplied the plan: the teleop target's IK or the current playback
            (``playback`` is the current playback's status either way).
        contact: The measured arm against the scene (at most :data:`CONTACT_PERIOD` old),
            or None without a scene or a check.
    """

    time: float
    target: Target
    target_kind: TargetKind
    method: IKMethod
    planned: NDArray[np.float64]
    commanded: NDArray[np.float64]
    measured: NDArray[np.float64]
    solution: IKSolution | None
    solved: bool
    device: DeviceState
    playback: PlaybackStatus | None
    rejected: str = ""
    held: bool = False
    blocked: bool = False
    first_use: str = ""
    source: MotionSource = "teleop"
    contact: ArmContact | None = None


class ControlLoop:
    """Drives the device at a fixed rate towards the latest target or a playback.

    Args:
        robot: The robot.
        safety: The safety layer in front of the device.
        rate_hz: Loop rate (Hz), >= 1.
        method: Initial IK method.
        target_kind: Which part of targets IK meets: "pose", "position_axis" or "position".
        initial_target: Starting target; default the tip of the measured arm.
        options: IK options for live solves.
        on_frame: Called with every :class:`ControlFrame`, in the loop thread.
        on_target: Called with the new target when the loop itself moves it (a playback
            stopped advancing), in the loop thread.
        clock: Monotonic clock (s).
    """

    def __init__(
        self,
        robot: Robot,
        safety: SafetyLayer,
        *,
        rate_hz: float = 30.0,
        method: IKMethod = "cost3",
        target_kind: TargetKind = "position_axis",
        initial_target: Target | None = None,
        options: IKOptions = TELEOP_IK_OPTIONS,
        on_frame: Callable[[ControlFrame], None] | None = None,
        on_target: Callable[[Target], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not np.isfinite(rate_hz) or rate_hz < 1:
            raise InvalidInput("control loop", f"rate_hz must be >= 1, got {rate_hz}")
        self.robot = robot
        self.safety = safety
        self.rate_hz = float(rate_hz)
        self.options = options
        self.on_frame = on_frame
        self.on_target = on_target
        self._clock = clock
        self._check_method(method)
        self._check_kind(target_kind)
        measured = safety.state().measured_tendons
        if initial_target is None:
            initial_target = Target.from_transform(forward_kinematics(robot, measured))
        self._lock = threading.Lock()
        # Held through a whole frame, from reading the plan to commanding it: a change that
        # must not interleave with a frame (a twin reset and its new plan) takes it too.
        self._frame_lock = threading.RLock()
        self._target = initial_target
        self._method: IKMethod = method
        self._kind: TargetKind = target_kind
        self._revision = 1  # bumped by every input change; solved when it differs
        self._solved_revision = 0
        self._planned = robot.check_tendons(measured)
        self._commanded = self._planned.copy()
        self._solution: IKSolution | None = None
        self._playback: TrajectoryPlayback | None = None
        self._playback_drives = False  # False while a teleop target has taken over from it
        self._last_time: float | None = None
        self._rejected = ""
        self._blocked = False
        self._first_use = ""
        self._solves = 0
        self._synced_playback: tuple[int, float] | None = None  # (playback id, step) snapped to
        self._latest: ControlFrame | None = None
        self._led_driven = False  # whether a playback switched the LED on
        self.command_route: CommandRoute | None = None
        """Where plans go instead of ``safety.command`` (e.g. a feedback loop); returns what
        was commanded. It must send through the same safety layer."""
        self.contact_check: ContactCheck | None = None
        """Checks the measured arm against the scene for :attr:`ControlFrame.contact`."""
        self._contact: ArmContact | None = None
        self._contact_time = -np.inf
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None

    @staticmethod
    def _check_method(method: str) -> None:
        check_method(method)

    @staticmethod
    def _check_kind(kind: str) -> None:
        if kind not in TARGET_KINDS:
            raise InvalidInput(
                "target kind", f"must be one of {', '.join(TARGET_KINDS)}; got {kind!r}"
            )

    # Inputs: cheap, thread-safe, latest wins.
    def set_target(self, target: Target) -> TrajectoryPlayback | None:
        """Track ``target`` from the next iteration on.

        A playback that drives the arm is taken over: it pauses (it stays the current one
        and can be resumed) and IK starts from the measured arm.

        Returns:
            The playback taken over, or None.

        Raises:
            EStopActive: the e-stop is active; the target does not change.
        """
        if not isinstance(target, Target):
            raise InvalidInput("target", f"expected a Target, got {type(target).__name__}")
        self.safety.check_motion()
        with self._lock:
            self._target = target
            self._revision += 1
            return self._take_over()

    def _take_over(self) -> TrajectoryPlayback | None:
        """Pause a driving playback; plan from the measured arm (call with the lock held)."""
        playback = self._playback if self._playback_drives else None
        if playback is None:
            return None
        playback.pause()
        self._playback_drives = False
        self._planned = self._measured_plan()
        self._solution = None
        return playback

    def _measured_plan(self) -> NDArray[np.float64]:
        measured = self.safety.state().measured_tendons
        return self.robot.check_tendons(
            np.clip(measured, self.robot.tendon_lower, self.robot.tendon_upper)
        )

    def set_method(self, method: IKMethod) -> None:
        """Switch the IK method once its kernels are loaded: they load on a background thread
        (:mod:`app.live.kernel_preload`) and the loop keeps the old method until then."""
        self._check_method(method)

        def switch() -> None:
            with self._lock:
                self._method = method
                self._revision += 1

        from app.live.kernel_preload import switch_when_loaded

        with self._lock:
            goal = self.effective_target(self._target, self._kind)
        switch_when_loaded(
            owner=self,
            robot=self.robot,
            method=method,
            target=goal,
            options=self.options,
            switch=switch,
        )

    def set_target_kind(self, kind: TargetKind) -> None:
        """Switch which part of the target IK meets."""
        self._check_kind(kind)
        with self._lock:
            self._kind = kind
            self._revision += 1

    def reset_plan(self, tendons: ArrayLike, *, target: Target) -> TrajectoryPlayback | None:
        """Restart from ``tendons`` (N, 3) (m) with ``target`` (e.g. "reset to straight"); a
        driving playback is taken over (paused), as by :meth:`set_target`.

        Returns:
            The playback taken over, or None.
        """
        plan = self.robot.check_tendons(tendons)
        with self._lock:
            taken = self._take_over()
            self._planned = plan
            self._target = target
            self._solution = None
            self._revision += 1
            return taken

    def set_playback(self, playback: TrajectoryPlayback | None) -> None:
        """Play ``playback`` (None returns to teleop at the current target).

        Raises:
            EStopActive: the e-stop is active and ``playback`` is not None; nothing changes.
        """
        if playback is not None:
            self.safety.check_motion()
        with self._lock:
            self._playback = playback
            self._playback_drives = playback is not None
            if playback is None:
                self._revision += 1

    def resume_playback(self, playback: TrajectoryPlayback | None = None) -> TrajectoryPlayback:
        """Resume the current playback (from the start if it has ended); it drives the arm
        again. Returns it.

        Args:
            playback: The playback meant; refused unless it is the current one (None: the
                current one, whichever it is).

        Raises:
            EStopActive: the e-stop is active.
            InvalidInput: there is no playback to resume, or ``playback`` is not the current
                one (field ``playback``).
        """
        self.safety.check_motion()
        with self._lock:
            current = self._current(playback)
            current.play()
            self._playback_drives = True
            self._synced_playback = None
        return current

    def seek_playback(self, playback: TrajectoryPlayback, step: float) -> None:
        """Pause the current ``playback`` at ``step``; it drives the arm there.

        Raises:
            EStopActive: the e-stop is active.
            InvalidInput: ``playback`` is not the current one, or ``step`` is not finite
                (field ``playback``).
        """
        self.safety.check_motion()
        with self._lock:
            current = self._current(playback)
            current.pause()
            current.seek(step)
            self._playback_drives = True

    def stop_playback(self, playback: TrajectoryPlayback) -> bool:
        """End ``playback`` if it is the current one: the arm holds where it is measured and
        the target moves to its tip. Returns whether it was the current one."""
        with self._lock:
            if self._playback is not playback:
                return False
            playback.pause()
            plan = self._measured_plan()
            self._target = Target.from_transform(forward_kinematics(self.robot, plan))
            self._planned = plan
            self._playback = None
            self._playback_drives = False
            self._solution = None
            self._revision += 1
            self._solved_revision = self._revision
            target = self._target
        if self.on_target is not None:
            self.on_target(target)
        return True

    def _current(self, playback: TrajectoryPlayback | None) -> TrajectoryPlayback:
        current = self._playback
        if current is None:
            raise InvalidInput("playback", "no trajectory is loaded")
        if playback is not None and playback is not current:
            raise InvalidInput("playback", f"{playback.name} is no longer the current playback")
        return current

    def hold_at(self, tendons: ArrayLike, *, target: Target) -> None:
        """Plan to stay at ``tendons`` (N, 3) (m) with ``target`` and drop any playback.

        Used by the e-stop reset: nothing is solved, so nothing moves until a new input.
        """
        plan = self.robot.check_tendons(
            np.clip(tendons, self.robot.tendon_lower, self.robot.tendon_upper)
        )
        with self._lock:
            self._planned = plan
            self._commanded = plan.copy()
            self._target = target
            self._playback = None
            self._playback_drives = False
            self._solution = None
            self._revision += 1
            self._solved_revision = self._revision

    @property
    def playback(self) -> TrajectoryPlayback | None:
        """The current playback, if any (driving the arm or taken over by a target)."""
        return self._playback

    def drives(self, playback: TrajectoryPlayback) -> bool:
        """Whether ``playback`` is the current playback and supplies the plan now."""
        with self._lock:
            return self._playback is playback and self._playback_drives

    @property
    def target(self) -> Target:
        """The latest target."""
        return self._target

    @property
    def method(self) -> IKMethod:
        """The IK method in use."""
        return self._method

    @property
    def target_kind(self) -> TargetKind:
        """Which part of the target IK meets."""
        return self._kind

    @property
    def latest(self) -> ControlFrame | None:
        """The most recent frame."""
        return self._latest

    def effective_target(self, target: Target, kind: TargetKind) -> Target:
        """``target`` reduced to ``kind`` where it has the parts (else as given)."""
        try:
            return target.with_kind(kind)
        except ValueError:
            return target

    def step(self) -> ControlFrame:
        """Run one iteration now (the thread calls this at ``rate_hz``)."""
        with self._frame_lock:
            return self._step()

    @contextmanager
    def between_frames(self) -> Iterator[None]:
        """Run the block between two frames: no frame reads the plan or commands the device
        meanwhile, so a frame begun before the block cannot send a plan the block replaced
        (the block waits for that frame to end)."""
        with self._frame_lock:
            yield

    def _step(self) -> ControlFrame:
        now = self._clock()
        elapsed = 0.0 if self._last_time is None else now - self._last_time
        self._last_time = now
        with self._lock:
            target, kind, method = self._target, self._kind, self._method
            revision, playback = self._revision, self._playback
            driving = playback if self._playback_drives else None
            planned = self._planned
        solved = False
        if self.safety.estopped:
            return self._hold(now, target, kind, method, playback)
        if driving is not None:
            driving.advance(elapsed)
            planned = self.robot.check_tendons(
                np.clip(driving.sample(), self.robot.tendon_lower, self.robot.tendon_upper)
            )
        elif revision != self._solved_revision:
            goal = self.effective_target(target, kind)
            built = kernels_built()
            solution = solve_ik(
                self.robot,
                goal,
                method=method,
                initial=planned,
                previous=planned,
                options=self.options,
            )
            solved = True
            self._first_use = (
                "compiling" if kernels_built() > built else "loading" if self._solves == 0 else ""
            )
            self._solves += 1
            self._solved_revision = revision
            planned = solution.tendons
            self._solution = solution
        with self._lock:
            if self._revision == revision:  # not when a new target took over meanwhile
                self._planned = planned
        try:
            self._commanded = (self.command_route or self.safety.command)(planned)
            self._rejected, self._blocked = "", False
        except CollisionRefused as exc:
            self._rejected, self._blocked = exc.reason, True
            if driving is not None:
                driving.pause()  # stop at the last safe configuration
        except EStopActive as exc:  # stopped between the check above and the command
            self._rejected, self._blocked = exc.reason, False
        except ValueError as exc:
            self._rejected, self._blocked = str(exc), False
        device = self.safety.state()
        led = driving.led_on() if driving is not None else None
        if (led is None and self._led_driven) or (led and device.estopped):
            led = False  # the playback that switched the LED on has ended, or the arm stopped
        if led is not None and led != self._led_driven:
            self.safety.device.set_led(led)
            self._led_driven = led
            device = self.safety.state()
        if driving is not None:  # after the LED: a finished drawing's LED goes off first
            self._follow_arm(driving, device.measured_tendons)
            with self._lock:
                target = self._target
        frame = ControlFrame(
            time=now,
            target=target,
            target_kind=kind,
            method=method,
            planned=planned.copy(),
            commanded=self._commanded.copy(),
            measured=device.measured_tendons,
            solution=self._solution,
            solved=solved,
            device=device,
            playback=playback.status() if playback is not None else None,
            rejected=self._rejected,
            blocked=self._blocked,
            first_use=self._first_use,
            source="playback" if driving is not None else "teleop",
            contact=self._check_contact(now, device.measured_tendons),
        )
        return self._publish(frame)

    def _check_contact(self, now: float, measured: NDArray[np.float64]) -> ArmContact | None:
        """The measured arm against the scene, checked at most every :data:`CONTACT_PERIOD`."""
        check = self.contact_check
        if check is None:
            self._contact = None
        elif now - self._contact_time >= CONTACT_PERIOD or now < self._contact_time:
            self._contact_time = now
            try:
                self._contact = check(measured)
            except Exception:  # a readout must not stop the arm's commands
                _log.exception("the measured arm's contact check failed")
                self._contact = None
        return self._contact

    def _publish(self, frame: ControlFrame) -> ControlFrame:
        self._latest = frame
        if self.on_frame is not None:
            self.on_frame(frame)
        return frame

    def _hold(
        self,
        now: float,
        target: Target,
        kind: TargetKind,
        method: IKMethod,
        playback: TrajectoryPlayback | None,
    ) -> ControlFrame:
        """One iteration under the e-stop: pause any playback, plan the measured arm."""
        if playback is not None:
            playback.pause()
        if self._led_driven:
            self.safety.device.set_led(False)
            self._led_driven = False
        device = self.safety.state()
        measured = np.clip(
            device.measured_tendons, self.robot.tendon_lower, self.robot.tendon_upper
        )
        with self._lock:
            self._planned = measured
            self._solved_revision = self._revision  # nothing queued is solved after the stop
        self._rejected, self._blocked = ESTOP_MESSAGE, False
        return self._publish(
            ControlFrame(
                time=now,
                target=target,
                target_kind=kind,
                method=method,
                planned=measured.copy(),
                commanded=self._commanded.copy(),
                measured=device.measured_tendons,
                solution=self._solution,
                solved=False,
                device=device,
                playback=playback.status() if playback is not None else None,
                rejected=ESTOP_MESSAGE,
                held=True,
                contact=self._check_contact(now, device.measured_tendons),
            )
        )

    def _follow_arm(self, playback: TrajectoryPlayback, measured: NDArray[np.float64]) -> None:
        """Keep the target on the arm a playback drives: on the measured tip while it plays,
        and once it stops advancing, on the tip of where the arm was sent (where it stops)."""
        status = playback.status()
        if status.playing:
            self._synced_playback = None
            tendons = np.clip(measured, self.robot.tendon_lower, self.robot.tendon_upper)
        else:
            key = (id(playback), status.step)
            if self._synced_playback == key:
                return
            self._synced_playback = key
            tendons = self._commanded if self._blocked else self._planned
        target = Target.from_transform(forward_kinematics(self.robot, tendons))
        with self._lock:
            if self._playback is not playback or not self._playback_drives:
                return  # a new target or playback took over meanwhile
            self._target = target
        if self.on_target is not None:
            self.on_target(target)

    def start(self) -> None:
        """Start the loop thread (idempotent)."""
        if self._thread is not None:
            return
        self._stop_event.clear()
        self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        period = 1.0 / self.rate_hz
        next_time = time.monotonic()
        while not self._stop_event.is_set():
            try:
                self.step()
            except Exception as exc:  # keep serving: a bad frame must not end teleop
                self._rejected = f"control loop error: {exc}"
                _log.exception("control loop iteration failed")
            next_time += period
            delay = next_time - time.monotonic()
            if delay < 0:  # fell behind (e.g. a first-call JIT compile): do not burst
                next_time = time.monotonic()
                delay = 0.0
            self._stop_event.wait(delay)

    def stop(self) -> None:
        """Stop the loop thread and wait for it."""
        self._stop_event.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
