"""The physics twin in the studio: its links as they are, contact in red, and its readouts.

Shown only when the device is the physics twin (``--device physics``). The twin's links are
drawn under ``/robot`` (the base frame) beside the constant-curvature arm of the measured
tendons (the studio's "actual" arm, which is what the model believes); a "Physics twin" folder
reads out the tip error between the two, the contacts (obstacle or floor, where, force), whether
the twin has folded onto the floor (beyond what the arm can hold) and the real-time factor, sets
the tip payload and resets the twin to its start state.
"""

from __future__ import annotations

import math
import threading
import time
from typing import TYPE_CHECKING

import numpy as np
import trimesh
import viser
from numpy.typing import NDArray

from app.devices.motion_refused import MotionRefused
from app.live.control_loop import ControlFrame
from app.studio.arm_drawing import wxyz_from_matrices
from app.studio.context import StudioContext
from core.kinematics import forward_kinematics
from core.targets import Target

if TYPE_CHECKING:  # MuJoCo is imported only when the device is the twin
    from app.devices.physics import PhysicsDevice, PhysicsSnapshot
    from app.devices.physics.holding import Holding

PHYSICS_COLOUR = (125, 95, 200)
CONTACT_COLOUR = (225, 30, 30)
PUSH_PERIOD = 1.0 / 15.0
"""Least time between two scene updates of the twin (s)."""
PAYLOAD_SLIDER_MAX = 400
"""Largest payload on the slider (g): short of what the paper's arm carries standing straight
at its start pose, 445 g leaning 1 mm the weak way (docs/physics.md, "Payload and the floor").
Bent or extended it may carry less; the readout says when the twin has folded onto the floor."""


def link_segments(
    snapshot: PhysicsSnapshot, n_modules: int
) -> tuple[NDArray[np.float64], list[tuple[int, int]]]:
    """Frames along the twin's backbone, base to tip, and the body each segment starts on.

    Returns:
        Frames (B + 1, 4, 4) in the base frame: the base, then per module its links and its
        end plate; and per segment (between consecutive frames) its (module, link), the base
        segment as (0, -1) and an end plate's as (module, K).
    """
    poses = snapshot.link_poses
    K = (len(poses) - n_modules) // n_modules
    frames = [np.eye(4)]
    owners = [(0, -1)]
    for i in range(n_modules):
        for k in range(K):
            frames.append(poses[i * K + k])
            owners.append((i, k))
        frames.append(poses[n_modules * K + i])
        owners.append((i, K))
    return np.stack(frames), owners[:-1]


def _unit_cylinder() -> trimesh.Trimesh:
    mesh = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=20)
    mesh.apply_translation((0.0, 0.0, 0.5))  # from z = 0 to z = 1
    return mesh


class PhysicsArmView:
    """The twin's links in the scene and the "Physics twin" folder.

    Args:
        context: The studio's shared state (its controller's device must be the twin).
        device: The physics twin.
    """

    def __init__(self, context: StudioContext, device: PhysicsDevice) -> None:
        self.context = context
        self.device = device
        self.robot = context.robot
        self.server = context.server
        self._lock = threading.Lock()
        self._last_push = -math.inf
        snapshot = device.snapshot()
        frames, self._owners = link_segments(snapshot, self.robot.n_modules)
        mesh = _unit_cylinder()
        n = len(self._owners)
        self.links = self.server.scene.add_batched_meshes_simple(
            "/robot/physics/links",
            np.asarray(mesh.vertices),
            np.asarray(mesh.faces),
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
            batched_positions=np.zeros((n, 3)),
            batched_scales=np.ones((n, 3)),
            batched_colors=np.tile(PHYSICS_COLOUR, (n, 1)).astype(np.uint8),
            opacity=0.55,
            lod="off",
            cast_shadow=False,
        )
        grams = round(snapshot.payload * 1e3)
        with self.server.gui.add_folder("Physics twin"):
            self.show = self.server.gui.add_checkbox("Show physics arm", initial_value=True)
            self.payload = self.server.gui.add_slider(
                "Payload (g)",
                min=0,
                max=max(PAYLOAD_SLIDER_MAX, grams),
                step=5,
                initial_value=grams,
            )
            self.reset = self.server.gui.add_button(
                "Reset twin", icon=viser.Icon.REFRESH, hint="Back to the twin's start state"
            )
            self.readout = self.server.gui.add_markdown("Physics twin: …")
        self.show.on_update(lambda _: setattr(self.links, "visible", self.show.value))
        self.payload.on_update(lambda _: self.device.set_payload(float(self.payload.value)))
        self.reset.on_click(self._on_reset)
        self.update(snapshot, frames=frames)
        context.controller.add_frame_listener(self._on_frame)
        context.controller.add_target_listener(self._on_target)

    def _on_reset(self, event: viser.GuiEvent) -> None:
        try:
            self.context.controller.reset_twin()
        except MotionRefused as exc:
            if event.client is not None:
                event.client.add_notification(
                    "Reset twin refused", exc.reason, color="red", auto_close_seconds=8.0
                )

    def _on_target(self, target: Target, source: str) -> None:
        del target
        if source == "reset-twin":  # from this panel or REST: the payload is the start one
            self.payload.value = round(self.device.start_payload * 1e3)
            self.update(self.device.snapshot())

    def _on_frame(self, frame: ControlFrame) -> None:
        del frame
        now = time.monotonic()
        if now - self._last_push < PUSH_PERIOD:
            return
        self._last_push = now
        self.update(self.device.snapshot())

    def update(
        self, snapshot: PhysicsSnapshot, *, frames: NDArray[np.float64] | None = None
    ) -> None:
        """Pose the links, colour the touching ones and refresh the readout."""
        if frames is None:
            frames, _ = link_segments(snapshot, self.robot.n_modules)
        starts, ends = frames[:-1], frames[1:]
        lengths = np.linalg.norm(ends[:, :3, 3] - starts[:, :3, 3], axis=1)
        radii = np.array([self.robot.modules[max(m, 0)].radius for m, _ in self._owners])
        touching = {(c.module, c.link) for c in snapshot.contacts}
        colours = np.array(
            [CONTACT_COLOUR if owner in touching else PHYSICS_COLOUR for owner in self._owners],
            dtype=np.uint8,
        )
        measured = self.device.read_state().measured_tendons
        model_tip = forward_kinematics(
            self.robot, np.clip(measured, self.robot.tendon_lower, self.robot.tendon_upper)
        )
        error = snapshot.T_base_tip[:3, 3] - model_tip[:3, 3]
        axis_angle = math.degrees(
            math.acos(float(np.clip(snapshot.T_base_tip[:3, 2] @ model_tip[:3, 2], -1.0, 1.0)))
        )
        hold = self.device.holding(snapshot)
        with self._lock, self.server.atomic():
            self.links.batched_positions = starts[:, :3, 3].astype(np.float32)
            self.links.batched_wxyzs = wxyz_from_matrices(starts[:, :3, :3]).astype(np.float32)
            self.links.batched_scales = np.stack([radii, radii, lengths], axis=1).astype(np.float32)
            self.links.batched_colors = colours
            self.readout.content = self._readout(snapshot, error, axis_angle, hold)

    @staticmethod
    def _readout(
        snapshot: PhysicsSnapshot, error: NDArray[np.float64], axis_angle: float, hold: Holding
    ) -> str:
        lines = [
            f"Tip vs constant curvature: **{np.linalg.norm(error) * 1e3:.1f} mm**, "
            f"axis {axis_angle:.2f}° (sag {hold.sag * 1e3:+.1f} mm along gravity)",
            f"Payload {snapshot.payload * 1e3:.0f} g · real time x{snapshot.real_time_factor:.2f}"
            f" · {snapshot.step_cost * 1e6:.0f} µs per 1 ms step",
        ]
        if snapshot.contacts:
            worst = max(snapshot.contacts, key=lambda c: c.force)
            total = sum(c.force for c in snapshot.contacts)
            lines.append(
                f"<span style='color:#e11'>Contact</span>: {len(snapshot.contacts)} points, "
                f"{total:.2f} N; largest {worst.force:.2f} N on {worst.obstacle} "
                f"(module {worst.module + 1}, link {worst.link + 1})"
            )
        else:
            lines.append("No contact.")
        if not hold.holds:
            lines.append(_beyond_line(snapshot, hold))
        return "  \n".join(lines)


BEYOND = "<span style='color:#e11'>**Beyond what the arm can hold**</span>"


def _beyond_line(snapshot: PhysicsSnapshot, hold: Holding) -> str:
    """What the readout says of a twin that does not hold its pose: folded onto the floor, or
    sagging more than the limit."""
    if hold.fold_clearance is None:
        sag = f"the twin sags {hold.sag * 1e3:.0f} mm below the model's arm along gravity"
        limit = f"more than a quarter of the arm's length ({hold.sag_limit * 1e3:.0f} mm)"
        if snapshot.payload == 0.0:
            return (
                f"{BEYOND}: {sag}, {limit}, with no payload: the arm cannot hold itself up in "
                "this pose. **Reset twin** restores the start state."
            )
        return f"{BEYOND}: {sag}, {limit}; a lighter payload or **Reset twin** helps."
    where = f"where the model's arm stays {hold.fold_clearance * 1e3:.0f} mm clear of it"
    if snapshot.payload == 0.0 and snapshot.at_rest:
        return (
            f"<span style='color:#e11'>**Folded**</span>: the twin rests on the floor {where}, "
            "with no payload: a second rest pose the arm cannot lift itself out of. "
            "**Reset twin** restores the start state."
        )
    return (
        f"{BEYOND}: the twin has folded onto the floor {where}. Lowering the payload may not "
        "lift it back (the floor can hold it in a second rest pose); **Reset twin** restores "
        "the start state."
    )


def add_physics_arm(context: StudioContext) -> PhysicsArmView | None:
    """Draw the physics twin if the studio's device is one (else nothing, None)."""
    device = context.controller.device
    if device.kind != "physics":
        return None
    from app.devices.physics import PhysicsDevice

    assert isinstance(device, PhysicsDevice)
    return PhysicsArmView(context, device)
