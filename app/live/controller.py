"""The live studio's state and actions, shared by the viser GUI and the REST API.

Implements :class:`app.live.port.StudioPort`. Owns the device, its safety layer and the
control loop, and so motion: which playback is the current one and who started it (``play``
returns a :class:`~app.live.playback_handle.PlaybackHandle`), whether it or the teleop target
drives the arm, where the plans go (``route_commands``). The viser studio (``app.studio``) and
its panels only draw: they subscribe to frames and target changes and call these methods.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.devices.base import Device, DeviceState
from app.devices.measurements import (
    CarriesPayload,
    FollowsScene,
    Homes,
    MeasuresTip,
    NoPayload,
    NoTwin,
    ReportsExtras,
    ResetsTwin,
    tip_to_dict,
)
from app.devices.mocap import PoseSource
from app.devices.motion_refused import HomingRefused, ResetRefused
from app.devices.safety import SafetyLayer
from app.live.collision_guard import ArmContact, CollisionGuard
from app.live.control_loop import ContactCheck, ControlFrame, ControlLoop
from app.live.playback import TrajectoryPlayback
from app.live.playback_handle import PlaybackHandle
from app.live.pose_feedback_loop import PoseFeedbackLoop, device_truth
from app.live.target_reach import check_reach
from app.live.way_to_pose import way_to_pose
from core.control import FeedbackGains, ModelMismatch
from core.errors import InvalidInput
from core.ik import IKMethod, solve_trajectory
from core.kinematics import forward_kinematics
from core.presets import pick_and_place_targets
from core.robot import Robot
from core.targets import Target, TargetKind

START_EXTENSION = 0.05
"""Tendon extension of the straight arm the studio starts at and resets to (m)."""

TargetListener = Callable[[Target, str], None]
FrameListener = Callable[[ControlFrame], None]

TAKE_OVER_NOTES = {
    "gizmo": "you took over with the gizmo",
    "api": "a REST target took over",
    "snap": "Snap target to tip took over",
    "reset": "Reset to straight took over",
}
"""Why a playback paused, by the source of the target that took over from it."""


def target_to_dict(target: Target) -> dict[str, Any]:
    """JSON form of a target (SI, base frame)."""
    return {
        "kind": target.kind,
        "position": target.position.tolist(),
        "axis": None if target.axis is None else target.axis.tolist(),
        "rotation": None if target.rotation is None else target.rotation.tolist(),
    }


def contact_to_dict(contact: ArmContact | None) -> dict[str, Any] | None:
    """JSON form of the measured arm against the scene (None without obstacles)."""
    if contact is None:
        return None
    return {
        "clearance": contact.check.min_clearance,
        "collides": contact.check.collides,
        "obstacles": list(contact.obstacles),
    }


class StudioController:
    """The live robot: a device behind a safety layer, driven by a control loop.

    Args:
        robot: The robot.
        device: The device (connected by :meth:`start`).
        rate_hz: Control loop rate (Hz).
        clock: Monotonic clock (s) of the control loop and the safety layer (tests step it).
    """

    def __init__(
        self,
        robot: Robot,
        device: Device,
        *,
        rate_hz: float = 30.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.robot = robot
        self.device = device
        self.safety = SafetyLayer(device, robot, clock=clock)
        straight = robot.straight_tendons(extension=self._start_extension())
        self.loop = ControlLoop(
            robot,
            self.safety,
            rate_hz=rate_hz,
            initial_target=self.tip_target(straight),
            on_frame=self._on_frame,
            on_target=lambda target: self._announce_target(target, "playback"),
            clock=clock,
        )
        self.loop.reset_plan(straight, target=self.tip_target(straight))
        self._listeners_lock = threading.Lock()
        self._frame_listeners: list[FrameListener] = []
        self._target_listeners: list[TargetListener] = []
        self._preset: tuple[NDArray[np.float64], str] | None = None
        self._motion_lock = threading.Lock()
        self._handle: PlaybackHandle | None = None  # of the latest playback played
        self.led_drawing: dict[str, Any] | None = None
        """What the studio's LED "Plan" uses now: ``tip_speed`` (m/s) and ``plane`` (origin,
        normal, up; base frame, m); None without a studio."""
        self.faults_at_reset: tuple[str, ...] = ()
        """The device's faults at the last e-stop reset: dealt with, not shown again."""
        self._guard: CollisionGuard | None = None

    def _start_extension(self) -> float:
        return float(min(START_EXTENSION, self.robot.tendon_upper.min()))

    # Lifecycle.
    def start(self) -> None:
        """Connect the device and start the control loop.

        An e-stop before this (``POST /device/stop`` while the studio is built) holds: the
        device is stopped again as soon as it is connected, before the loop runs.
        """
        self.device.connect()
        if self.safety.stop_latched:
            self.safety.estop()  # a serial link could not take the stop before it connected
        self.loop.start()

    def close(self) -> None:
        """Stop the loop and close the device."""
        self.loop.stop()
        self.device.close()

    # Subscriptions (the viser studio).
    def add_frame_listener(self, listener: FrameListener) -> None:
        """Call ``listener(frame)`` after every control-loop iteration (loop thread)."""
        with self._listeners_lock:
            self._frame_listeners.append(listener)

    def add_target_listener(self, listener: TargetListener) -> None:
        """Call ``listener(target, source)`` whenever the target is moved."""
        with self._listeners_lock:
            self._target_listeners.append(listener)

    def _on_frame(self, frame: ControlFrame) -> None:
        with self._listeners_lock:
            listeners = list(self._frame_listeners)
        for listener in listeners:
            listener(frame)

    def _announce_target(self, target: Target, source: str) -> None:
        with self._listeners_lock:
            listeners = list(self._target_listeners)
        for listener in listeners:
            listener(target, source)

    # StudioPort.
    def state(self) -> dict[str, Any]:
        """Target, commanded and measured tendons, IK and device state (SI units)."""
        frame = self.loop.latest
        device = self.safety.state()
        solution = frame.solution if frame is not None else None
        playback = self.loop.playback
        status = playback.status() if playback is not None else None
        return {
            "target": target_to_dict(self.loop.target),
            "target_kind": self.loop.target_kind,
            "method": self.loop.method,
            "planned_tendons": (frame.planned if frame else device.commanded_tendons).tolist(),
            "commanded_tendons": device.commanded_tendons.tolist(),
            "measured_tendons": device.measured_tendons.tolist(),
            "ik": None
            if solution is None
            else {
                "status": solution.status,
                "position_error": solution.position_error,
                "orientation_error": solution.orientation_error,
                "solve_time": solution.solve_time,
                "iterations": solution.iterations,
            },
            "playback": None
            if status is None
            else {
                "name": status.name,
                "step": status.step,
                "steps": status.steps,
                "playing": status.playing,
                "speed": status.speed,
                "dt": status.dt,
                "drives": self.loop.drives(playback) if playback is not None else False,
            },
            "device": self._device_block(device),
            "contact": None if frame is None else contact_to_dict(frame.contact),
            "led_drawing": None
            if self.led_drawing is None
            else {
                **self.led_drawing,
                "initial_tendons": np.clip(
                    device.measured_tendons, self.robot.tendon_lower, self.robot.tendon_upper
                ).tolist(),
            },
        }

    def _device_block(self, device: DeviceState) -> dict[str, Any]:
        block: dict[str, Any] = {
            "kind": self.device.kind,
            "connected": device.connected,
            "estopped": device.estopped,
            "why": [reason.to_dict() for reason in device.why],
            "needs_homing": device.needs_homing,
            "led": device.led,
            "faults": list(device.faults),
            "timestamp": device.timestamp,
        }
        if isinstance(self.device, MeasuresTip):
            block["measured_tip"] = tip_to_dict(self.device.measured_tip())
        if isinstance(self.device, ReportsExtras):
            block.update(self.device.extra_state())
        return block

    def set_target(
        self,
        target: Target,
        *,
        kind: TargetKind | None = None,
        source: str = "api",
        refuse_out_of_reach: bool = False,
    ) -> TargetKind:
        """Move the teleop target; the control loop solves and drives the device.

        Args:
            target: The new target (base frame).
            kind: Which part of it IK meets from now on (e.g. the REST caller's own target's
                kind); None keeps the studio's current target type.
            source: Who moved it ("gizmo", "api", ...), for the listeners.
            refuse_out_of_reach: Check first that the arm can put its tip on the target (as
                IK meets ``kind`` of it), and refuse it if not (a REST target); a dragged
                gizmo is not checked, the arm shows its best effort.

        Returns:
            The target kind IK meets.

        Raises:
            EStopActive: the e-stop is active; nothing changes.
            TargetOutOfReach: ``refuse_out_of_reach`` and the arm cannot get there (the
                field names the part of the target); nothing changes.
        """
        self.safety.check_motion()
        if refuse_out_of_reach:
            goal = self.loop.effective_target(target, kind or self.loop.target_kind)
            commanded = self.safety.state().commanded_tendons
            start = np.clip(commanded, self.robot.tendon_lower, self.robot.tendon_upper)
            check_reach(self.robot, goal, initial=start)
        if kind is not None:
            self.loop.set_target_kind(kind)
        self._took_over(self.loop.set_target(target), source)
        self._announce_target(target, source)
        return self.loop.target_kind

    def _took_over(self, playback: TrajectoryPlayback | None, source: str) -> None:
        handle = self._handle
        if playback is not None and handle is not None and handle.playback is playback:
            handle.note = TAKE_OVER_NOTES.get(source, f"{source} took over")

    def play(
        self,
        playback: TrajectoryPlayback | ArrayLike,
        *,
        dt: float | None = None,
        name: str = "trajectory",
        owner: str = "the REST API",
    ) -> PlaybackHandle:
        """Make ``playback`` the current playback: it drives the arm from the next frame on
        (a paused one holds its step), and the one before stops.

        Args:
            playback: A playback, or tendons (K, N, 3) (m) to play at ``dt`` s per step.
            dt: Seconds per step of tendons (not given with a playback).
            name: What the tendons are called in readouts.
            owner: Who plays it, as the user knows it (the note of the one it stops).

        Returns:
            The handle the caller keeps to follow, resume, seek and stop its playback.

        Raises:
            EStopActive: the e-stop is active; nothing changes.
            InvalidInput: wrong shape, non-finite or out-of-bound tendons, or no ``dt``;
                nothing changes.
        """
        self.safety.check_motion()
        samples = (
            playback.tendons
            if isinstance(playback, TrajectoryPlayback)
            else np.asarray(playback, dtype=float)
        )
        n = self.robot.n_modules
        if samples.ndim != 3 or samples.shape[1:] != (n, 3) or samples.shape[0] < 1:
            raise InvalidInput("tendons", f"expected shape (K, {n}, 3), got {samples.shape}")
        for k, step in enumerate(samples):
            self.robot.check_tendons(step, name=f"tendons[{k}]")
        if isinstance(playback, TrajectoryPlayback):
            chosen = playback
        elif dt is None:
            raise InvalidInput("dt", "tendons need dt, the seconds per step")
        else:
            chosen = TrajectoryPlayback(samples, dt=dt, name=name)
        handle = PlaybackHandle(
            chosen,
            owner=owner,
            drives=self.loop.drives,
            current=lambda p: self.loop.playback is p,
        )
        with self._motion_lock:
            before = self._handle
            self.loop.set_playback(chosen)
            self._handle = handle
        if before is not None and before.playback is not chosen and before.phase == "stopped":
            before.note = f"{owner} took over"
        return handle

    @property
    def current_playback(self) -> PlaybackHandle | None:
        """The handle of the current playback (None without one, or for a playback the
        control loop was given directly)."""
        handle = self._handle
        return handle if handle is not None and handle.current else None

    def stop_playback(self, handle: PlaybackHandle) -> bool:
        """End ``handle``'s playback if it is the current one: the arm holds where it is and
        the target moves to its tip. Returns whether it was the current one."""
        stopped = self.loop.stop_playback(handle.playback)
        if stopped:
            handle.note = ""  # its owner stopped it: nothing to explain
        return stopped

    def seek_playback(self, handle: PlaybackHandle, step: float) -> None:
        """Pause ``handle``'s playback at ``step`` (fractional, clamped into its steps); it
        drives the arm there, also after a target took over.

        Raises:
            EStopActive: the e-stop is active; nothing changes.
            InvalidInput: it is not the current playback, or ``step`` is not finite (field
                ``playback``).
        """
        self.loop.seek_playback(handle.playback, step)
        handle.note = ""

    def set_payload(self, grams: float) -> None:
        """Hang ``grams`` at the device's tip (0 removes it).

        Raises:
            NoPayload: the device carries no payload (only the physics twin does).
            InvalidInput: ``grams`` out of range (field ``payload``).
        """
        if not isinstance(self.device, CarriesPayload):
            raise NoPayload(
                f"the {self.device.kind!r} device carries no payload: start the server with "
                "--device physics"
            )
        self.device.set_payload(grams)

    def reset_twin(self) -> Target:
        """Put the physics twin back in its start state (its body at rest in the start shape,
        its motors there, the start payload) and hold the plan there; any playback is dropped
        and the target moves to the start tip. Commands restart from the twin's measured start
        (rate-limited as always), where its motors already are: nothing jumps.

        Returns:
            The new target.

        Raises:
            NoTwin: the device has no start state to return to (only the physics twin has).
            EStopActive: the e-stop is active; nothing changes.
        """
        device = self.device
        if not isinstance(device, ResetsTwin):
            raise NoTwin(
                f"the {device.kind!r} device has no twin to reset: start the server with "
                "--device physics"
            )
        self.safety.check_motion()
        handle = self.current_playback
        if handle is not None:
            handle.note = "the twin reset dropped it"
        with self.loop.between_frames():  # no frame in flight sends the plan it replaces
            start = self.safety.restart(device.reset_twin)
            target = self.tip_target(start)
            self.loop.hold_at(start, target=target)
        self._announce_target(target, "reset-twin")
        return target

    def stop(self) -> None:
        """E-stop: halt playback and the device at once."""
        playback = self.loop.playback
        if playback is not None:
            playback.pause()
        self.safety.estop()
        handle = self.current_playback
        if handle is not None:
            handle.note = "E-STOP"

    def resume_playback(self, handle: PlaybackHandle | None = None) -> None:
        """Resume ``handle``'s playback (default the current one; from the start if it has
        ended): it drives the arm again, also after a target took over.

        Raises:
            EStopActive: the e-stop is active.
            InvalidInput: no trajectory is loaded, or ``handle``'s is no longer the current
                playback (field ``playback``).
        """
        resumed = handle or self.current_playback
        self.loop.resume_playback(None if handle is None else handle.playback)
        if resumed is not None:
            resumed.note = ""

    # Where the plans go, what the arm touches, what the device follows.
    def route_commands(self, feedback: PoseFeedbackLoop | None) -> None:
        """Send the control loop's plans through ``feedback`` (None: straight to the safety
        layer again).

        Each plan becomes the feedback loop's feed-forward, and the plan's model tip (reduced
        to the teleop target kind) the pose it holds the measured tip to; the feedback loop
        streams plan + correction through this controller's safety layer at its own rate.
        """
        if feedback is None:
            self.loop.command_route = None
            return
        lower, upper = self.robot.tendon_lower, self.robot.tendon_upper

        def route(planned: NDArray[np.float64]) -> NDArray[np.float64]:
            plan = np.clip(planned, lower, upper)
            goal = self.loop.effective_target(self.tip_target(plan), self.loop.target_kind)
            feedback.set_target(goal, plan)
            return np.clip(plan + feedback.offset, lower, upper)

        route(np.asarray(self.state()["planned_tendons"]))  # a target before the first frame
        self.loop.command_route = route

    def feedback_loop(
        self, source: PoseSource, *, gains: FeedbackGains | None = None
    ) -> PoseFeedbackLoop:
        """A pose feedback loop on ``source`` that sends through this controller's safety
        layer (not started, not routed: see :meth:`route_commands`)."""
        return PoseFeedbackLoop(self.safety, self.robot, source, gains=gains)

    def mocap_truth(self, mismatch: ModelMismatch) -> Callable[[], NDArray[np.float64]]:
        """What simulated mocap of this device sees (T_base_tip (4, 4)): the tip the device
        measures (the physics twin), else the simulated arm under ``mismatch``."""
        return device_truth(self.robot, mismatch, self.device)

    def set_contact_check(self, check: ContactCheck | None) -> None:
        """Check the measured arm against the scene with ``check`` (e.g. the collision
        guard's :meth:`~app.live.collision_guard.CollisionGuard.contact`) for every frame's
        ``contact``; None: no check. Independent of the guard that refuses commands."""
        self.loop.contact_check = check

    def set_stage(self, insertion: float) -> None:
        """Move a device's base stage that rides the scene (the physics twin's) to
        ``insertion`` (m) along the base axis; other devices have none."""
        if isinstance(self.device, FollowsScene):
            self.device.set_stage(insertion)

    @property
    def estopped(self) -> bool:
        """Whether the e-stop is active (ours or the device's)."""
        return self.safety.estopped

    def check_motion(self) -> None:
        """Raise :class:`~app.devices.motion_refused.EStopActive` if nothing may move now."""
        self.safety.check_motion()

    @property
    def max_tendon_speed(self) -> float:
        """The safety layer's tendon speed limit (m/s)."""
        return self.safety.max_speed

    @property
    def device_kind(self) -> str:
        """What the device is ("sim", "physics", "serial", ...)."""
        return self.device.kind

    def measured_tendons(self) -> NDArray[np.float64]:
        """The tendons the device measures (N, 3) (m), clipped into the bounds."""
        return np.clip(
            self.safety.state().measured_tendons, self.robot.tendon_lower, self.robot.tendon_upper
        )

    @property
    def target(self) -> Target:
        """The teleop target (base frame); on the arm's tip while a playback drives it."""
        return self.loop.target

    @property
    def target_kind(self) -> TargetKind:
        """Which part of the target IK meets."""
        return self.loop.target_kind

    # Studio actions.
    def reset_estop(self) -> Target:
        """Clear the e-stop without moving: the target snaps to the measured tip.

        Any playback is dropped and nothing queued during the stop is driven; the arm moves
        again only on a new target or playback. Returns the new target.

        Raises:
            ResetRefused: a cause of the stop persists (e.g. the serial link is down, a module
                is missing); the arm stays stopped.
        """
        measured = np.clip(
            self.safety.state().measured_tendons, self.robot.tendon_lower, self.robot.tendon_upper
        )
        target = self.tip_target(measured)
        handle = self.current_playback
        if handle is not None:
            handle.note = "the e-stop reset dropped it"
        self.loop.hold_at(measured, target=target)  # before the reset: no stale plan is sent
        self.safety.reset()
        state = self.safety.state()
        self.loop.hold_at(state.measured_tendons, target=target)
        if state.estopped:
            raise ResetRefused(state.why)
        self.faults_at_reset = state.faults
        self._announce_target(target, "reset-estop")
        return target

    def home_device(self) -> None:
        """Confirm the home pose: the arm, stopped, stands at its home pose (straight, fully
        compressed: every tendon at extension 0), which becomes encoder count 0 from now on;
        clears ``needs_homing``. The e-stop stays active until :meth:`reset_estop`; nothing
        moves.

        Raises:
            HomingRefused: the device has no encoders to home, is not connected, the arm is
                not stopped, or the device refused (the reason is given); nothing changes.
        """
        if not isinstance(self.device, Homes):
            raise HomingRefused(f"The {self.device.kind!r} device has no encoders to home.")
        state = self.safety.state()
        if not state.connected:
            raise HomingRefused("Homing refused: the device is not connected.")
        if not state.estopped:
            raise HomingRefused(
                "Homing refused: press the e-stop first, then put the arm at its home pose "
                "(straight, fully compressed)."
            )
        refusal = self.device.home()
        if refusal:
            raise HomingRefused(f"Homing refused: {refusal}.")
        measured = np.clip(
            self.safety.state().measured_tendons, self.robot.tendon_lower, self.robot.tendon_upper
        )
        target = self.tip_target(measured)
        self.loop.hold_at(measured, target=target)  # the arm is where it now measures
        self._announce_target(target, "home")

    def set_collision_guard(self, guard: CollisionGuard | None) -> None:
        """Check every command against ``guard`` (the scene's collision check) before it is
        sent, and the ways of :meth:`go_to_pose` before they are played; None: no check."""
        self._guard = guard
        self.safety.set_guard(guard)

    def go_to_pose(self, tendons: ArrayLike, *, name: str, owner: str) -> PlaybackHandle:
        """Drive the arm from where it is measured to ``tendons`` (N, 3) (m) along a way the
        collision guard lets through at every step, played as the current playback ``name``
        of ``owner`` (:func:`~app.live.way_to_pose.way_to_pose`: retracting tip first, else
        straight in tendon space).

        Raises:
            EStopActive: the e-stop is active; nothing moves.
            InvalidInput: ``tendons`` of the wrong shape or out of bounds (field ``pose``).
            NoClearWay: the guard would refuse a step of every way; nothing moves.
        """
        self.safety.check_motion()
        way = way_to_pose(
            self.robot,
            self.measured_tendons(),
            np.asarray(tendons, dtype=float),
            guard=self._guard,
            max_tendon_speed=self.safety.max_speed,
        )
        return self.play(way.tendons, dt=way.dt, name=f"{name} ({way.how})", owner=owner)

    def set_method(self, method: IKMethod) -> None:
        """Switch the IK method."""
        self.loop.set_method(method)

    def set_target_kind(self, kind: TargetKind) -> None:
        """Switch which part of the target IK meets."""
        self.loop.set_target_kind(kind)

    def tip_target(self, tendons: ArrayLike) -> Target:
        """The full-pose target at the tip of ``tendons`` (N, 3) (m)."""
        return Target.from_transform(forward_kinematics(self.robot, tendons))

    def measured_tip_target(self) -> Target:
        """The full-pose target at the measured arm's tip (tendons clipped to their limits)."""
        measured = self.safety.state().measured_tendons
        return self.tip_target(np.clip(measured, self.robot.tendon_lower, self.robot.tendon_upper))

    def snap_target_to_tip(self) -> Target:
        """Put the target where the measured arm's tip is."""
        target = self.measured_tip_target()
        self.set_target(target, source="snap")
        return target

    def reset_to_straight(self) -> Target:
        """Plan a straight arm at the start extension and put the target at its tip.

        Raises:
            EStopActive: the e-stop is active; nothing changes.
        """
        self.safety.check_motion()
        straight = self.robot.straight_tendons(extension=self._start_extension())
        target = self.tip_target(straight)
        self._took_over(self.loop.reset_plan(straight, target=target), "reset")
        self._announce_target(target, "reset")
        return target

    def pick_and_place(self, *, steps: int = 100) -> tuple[NDArray[np.float64], str]:
        """The paper's pick-and-place preset, solved once (cached).

        Returns:
            Tendons (K, N, 3) (m) and how many steps converged, e.g. "100/100".
        """
        if self._preset is None:
            targets = pick_and_place_targets(self.robot, steps=steps)
            solution = solve_trajectory(self.robot, targets, method="cost3")
            reached = sum(status == "converged" for status in solution.statuses)
            self._preset = (solution.tendons, f"{reached}/{len(targets)}")
        return self._preset
