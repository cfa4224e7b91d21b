"""The viser studio: the live origami arm, teleop gizmo, GUI panels, chart and playback.

Everything shown is shared (``server.scene`` / ``server.gui``), so every tab sees the same
robot and a reload replays the current state; per-client extras are rebuilt on connect. GUI
callbacks only store inputs in the :class:`~app.live.controller.StudioController`; scene
updates come from the control loop thread (:meth:`Studio.push_frame`) inside
``server.atomic()``. The controller owns motion: while a playback drives the arm the gizmo
follows the tip, and a drag takes over from the playback (it pauses).
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import viser
import viser.transforms as vtf
from numpy.typing import NDArray

from app.devices.measurements import Homes
from app.devices.motion_refused import MotionRefused
from app.grow.service import scene_collider
from app.live.collision_guard import ArmContact, CollisionGuard
from app.live.control_loop import ControlFrame
from app.live.controller import StudioController
from app.live.kernel_preload import preload_methods
from app.scenes.collision import SceneCollider
from app.scenes.mounting import base_pose
from app.studio.arm_drawing import ArmDrawing, wxyz_from_matrices
from app.studio.colour_key import COLOUR_KEY_LABELS, ColourKey, key_description
from app.studio.colour_legend import COLOUR_LEGEND
from app.studio.context import StudioContext
from app.studio.lighting import configure_lighting
from app.studio.origami_mesh import base_parts, origami_arm_mesh
from app.studio.panels.centreline import add_centreline_panel
from app.studio.panels.feedback import add_feedback_panel
from app.studio.panels.grow import add_grow_panel
from app.studio.panels.paths import add_paths_panel
from app.studio.panels.session import add_session_panel
from app.studio.panels.trajectory import add_trajectory_panel
from app.studio.panels.workspace import add_workspace_panel
from app.studio.physics_arm import add_physics_arm
from app.studio.scene_obstacles import add_scene_obstacles
from app.studio.tendon_chart import TendonChart
from app.studio.work import StudioWorkKeeper
from app.studio.work_store import WorkStore
from core.ik import IKMethod
from core.kernel_cache import compiling, kernels_built
from core.targets import Target, TargetKind

METHOD_LABELS: dict[str, IKMethod] = {
    "DLS, variable damping": "dls",
    "DLS, fixed damping": "dls_fixed",
    "Cost 1: weighted pose error": "cost1",
    "Cost 2: least curvature": "cost2",
    "Cost 3: least tendon change": "cost3",
}
"""The IK methods of the "IK method" dropdown, by what it shows (the paper's names and what
each does; :mod:`core.ik`)."""
PRELOADED_METHODS: tuple[IKMethod, ...] = tuple(METHOD_LABELS.values())
"""Every IK method the studio can switch to, loaded in the background after start."""
KIND_LABELS: dict[str, TargetKind] = {
    "Position + axis": "position_axis",
    "Pose": "pose",
    "Position": "position",
}
OK_COLOUR = (40, 190, 90)
WARNING_COLOUR = (255, 110, 20)
BLOCKED_COLOUR = (220, 20, 30)
"""The target's colour while the collision guard holds the arm short of it."""
HELD_COLOUR = (120, 120, 130)
"""The target's colour while the e-stop holds the arm."""
IDLE_READOUT = "Holding where the arm is: drag the gizmo to move it."
"""Teleop's readout while nothing drives the arm and no solve is to report (e.g. after an
e-stop reset)."""
ACTUAL_COLOUR = (150, 178, 214)
GHOST_COLOUR = (255, 150, 60)
ACTUAL_OPACITY = 0.88
"""Nearly opaque: solid-looking folds, the tendons inside still visible."""
GHOST_OPACITY = 0.35
GHOST_MIN_DIFFERENCE = 1e-3
"""The ghost (plan) is drawn only where it differs from the measured arm: by more than this
much of any tendon (m). Drawn on top of the arm it matches, it would only blot it."""
READOUT_PERIOD = 0.2
"""Least time between two rewrites of the Teleop and Device readouts with the same state (s)."""


def method_label(method: IKMethod) -> str:
    """What the "IK method" dropdown shows for ``method``."""
    return next(label for label, value in METHOD_LABELS.items() if value == method)


def contact_status(contact: ArmContact | None) -> str:
    """What Teleop and Device say about the measured arm touching the scene ("" if not):
    a collision, or touching within the collision guard's tolerance."""
    if contact is None or not contact.check.collides:
        return ""
    obstacles = ", ".join(contact.obstacles)
    clearance = f"clearance {contact.check.min_clearance * 1e3:.1f} mm"
    if contact.within_tolerance:
        return (
            f"**Touching** {obstacles} (within {contact.tolerance * 1e3:g} mm, as the "
            f"collision guard allows) · {clearance}"
        )
    return f"**COLLISION**: the arm touches {obstacles} · {clearance}"


def rotation_with_z(axis: NDArray[np.float64]) -> NDArray[np.float64]:
    """The smallest rotation taking +z onto the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, axis)
    s, c = float(np.linalg.norm(v)), float(np.dot(z, axis))
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return np.asarray(vtf.SO3.exp(v / s * np.arctan2(s, c)).as_matrix(), dtype=np.float64)


class Studio:
    """The viser side of the live studio.

    Args:
        controller: The live robot (device, safety layer, control loop).
        host: Bind address of the viser server (keep it 127.0.0.1 unless protected).
        port: Preferred port; viser takes the next free one if busy (see :attr:`port`).
        scene_name: Name of the scene file under ``scenes/`` to show (none yet: nothing extra).
        work_file: Where the user's work is kept across restarts (restored from it now, saved
            to it as it changes); None keeps nothing.
    """

    def __init__(
        self,
        controller: StudioController,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        scene_name: str = "default",
        work_file: Path | None = None,
    ) -> None:
        self.controller = controller
        self.robot = controller.robot
        self.scene_name = scene_name
        self.server = viser.ViserServer(host=host, port=port, label="Origami Studio", verbose=False)
        self.context = StudioContext(
            server=self.server,
            controller=controller,
            robot=self.robot,
            scene_name=scene_name,
            T_world_base=base_pose(self.robot.mounting, self.robot.max_reach),
            _gizmo_mover=self._move_gizmo,
        )
        self._gizmo_lock = threading.Lock()
        self._ghost_lock = threading.Lock()
        self._last_readout = -np.inf
        self._readout_shown: tuple[object, ...] = ()
        self._marker_colour: tuple[int, int, int] | None = None
        self._notice = ""
        """A one-off refusal shown in Teleop's readout until the next frame that moves."""
        self._kernel_progress: tuple[int, int, IKMethod | None] = (0, 0, None)
        self._kernels_built_mark = 0
        self._planned = self._measured = np.zeros((self.robot.n_modules, 3))
        self._build_scene()
        self._build_gui()
        self.collision_guard = CollisionGuard(
            self.robot,
            collider=self._scene_collider,
            T_world_base=lambda: self.context.T_world_base,
        )
        controller.set_collision_guard(self.collision_guard)
        controller.set_contact_check(self.collision_guard.contact)
        self.work = StudioWorkKeeper(
            robot=self.robot,
            obstacles=self.scene_obstacles,
            grow=self.grow_panel,
            paths=self.paths_panel,
            curve=self.centreline_panel,
            guard=self.collision_guard,
            store=None if work_file is None else WorkStore(work_file),
        )
        self.work.restore()  # the user's work as it was before a restart; the arm stays put
        self.session_panel = add_session_panel(self.context, self.work)
        self.work.start()
        self.server.on_client_connect(self._on_client_connect)
        controller.add_frame_listener(self.push_frame)
        controller.add_target_listener(self._on_target_moved)
        loop = controller.loop
        current = loop.method
        self.kernel_preload = preload_methods(
            robot=self.robot,
            methods=(*(m for m in PRELOADED_METHODS if m != current), current),
            target=loop.effective_target(loop.target, loop.target_kind),
            options=loop.options,
            progress=self._on_kernel_progress,
        )

    def _on_kernel_progress(self, done: int, total: int, method: IKMethod | None) -> None:
        self._kernels_built_mark = kernels_built()
        self._kernel_progress = (done, total, method)

    @property
    def kernels_ready(self) -> bool:
        """Whether every IK method's kernels are loaded (a switch is then immediate)."""
        done, total, method = self._kernel_progress
        return method is None and total > 0 and done == total

    def kernel_progress_line(self) -> str:
        """Teleop's line about the kernels being prepared: the IK methods' first loads, then
        the kernels compiled in the background ("" once all are)."""
        done, total, method = self._kernel_progress
        if method is not None:
            verb = "Compiling" if kernels_built() > self._kernels_built_mark else "Loading"
            return (
                f"**{verb} IK kernels** ({done + 1}/{total}: {method_label(method)}) … "
                "switching the method meanwhile waits for its kernels."
            )
        building = compiling()
        if not building:
            return ""
        names = ", ".join(dict.fromkeys(building))
        return (
            f"**Compiling {len(building)} kernel{'s' if len(building) > 1 else ''}** of this "
            f"robot in the background ({names}): until then they run on casadi's virtual "
            "machine, a few times slower."
        )

    def _scene_collider(self) -> SceneCollider | None:
        scene = self.scene_obstacles.scene
        return scene_collider(scene.name) if scene is not None and scene.obstacles else None

    @property
    def T_world_base(self) -> NDArray[np.float64]:
        """Where the arm's base is mounted in the viser world (4, 4) (m)."""
        return self.context.T_world_base

    @property
    def port(self) -> int:
        """The port viser actually listens on."""
        return self.server.get_port()

    @property
    def url(self) -> str:
        """Where to open the studio."""
        host = self.server.get_host()
        return f"http://{host}:{self.port}/"

    def stop(self) -> None:
        """Keep the work (an unsaved change) and stop the viser server."""
        self.work.close()
        self.server.stop()

    # Scene.
    def _build_scene(self) -> None:
        scene = self.server.scene
        scene.set_up_direction("+z")
        self.fill_light = configure_lighting(self.server)
        scene.add_grid(
            "/ground",
            width=1.6,
            height=1.6,
            cell_size=0.05,
            section_size=0.25,
            plane_opacity=0.06,
            plane_color=(200, 205, 215),
        )
        reach = self.robot.max_reach
        top = np.array([-0.22, -0.22, 0.12 + 0.25 * reach])
        scene.add_arrows(
            "/gravity",
            np.array([[top, top - [0.0, 0.0, 0.12]]]),
            colors=(90, 90, 100),
            shaft_radius=0.004,
            head_radius=0.01,
            head_length=0.025,
        )
        scene.add_label("/gravity/label", "g", position=tuple(top + np.array([0.02, 0.0, -0.04])))
        T = self.T_world_base
        scene.add_frame(
            "/robot",
            show_axes=False,
            wxyz=wxyz_from_matrices(T[:3, :3]),
            position=T[:3, 3],
        )
        parts = base_parts(self.robot)
        colours = {"pcb": (30, 120, 60), "motors": (70, 72, 80)}
        for name, part in parts.items():
            scene.add_mesh_simple(
                f"/robot/base/{name}",
                np.asarray(part.vertices),
                np.asarray(part.faces),
                color=colours[name],
            )
        if self.robot.mounting == "hanging":
            r = float(self.robot.radii[0])
            scene.add_box(
                "/robot/base/mount",
                color=(150, 150, 155),
                dimensions=(6 * r, 6 * r, 0.01),
                position=(0.0, 0.0, -0.047),
            )
        mesh = origami_arm_mesh(self.robot)
        state = self.controller.state()
        measured = np.asarray(state["measured_tendons"])
        planned = np.asarray(state["planned_tendons"])
        self.ghost = ArmDrawing(
            self.server,
            self.robot,
            mesh,
            name="/robot/planned",
            colour=GHOST_COLOUR,
            opacity=GHOST_OPACITY,
            tendons=False,
            tendons_initial=planned,
            visible=False,
        )
        self.actual = ArmDrawing(
            self.server,
            self.robot,
            mesh,
            name="/robot/actual",
            colour=ACTUAL_COLOUR,
            opacity=ACTUAL_OPACITY,
            tendons=True,
            tendons_initial=measured,
        )
        self.gizmo = scene.add_transform_controls(
            "/target", scale=0.12, line_width=3.0, depth_test=False
        )
        self.marker = scene.add_icosphere(
            "/target/marker",
            radius=0.009,
            color=OK_COLOUR,
            subdivisions=2,
            cast_shadow=False,  # a speck on the floor far from the target
            receive_shadow=False,
        )
        self.held_label = scene.add_label(
            "/target/held", "held (e-stop)", position=(0.0, 0.0, 0.03), visible=False
        )
        self._move_gizmo(self.controller.target)
        self.gizmo.on_update(self._on_gizmo_update)
        centre = T @ np.array([0.0, 0.0, 0.5 * reach, 1.0])
        self.server.initial_camera.look_at = centre[:3]
        self.server.initial_camera.position = centre[:3] + np.array([0.42, -0.56, 0.16])
        self.scene_obstacles = add_scene_obstacles(
            self.context
        )  # the scene's shapes; remounts the arm

    def _target_world(self, target: Target) -> NDArray[np.float64]:
        T_base_target = np.eye(4)
        T_base_target[:3, 3] = target.position
        if target.rotation is not None:
            T_base_target[:3, :3] = target.rotation
        elif target.axis is not None:
            T_base_target[:3, :3] = rotation_with_z(target.axis)
        else:
            R_world = vtf.SO3(np.asarray(self.gizmo.wxyz)).as_matrix()
            T_base_target[:3, :3] = self.T_world_base[:3, :3].T @ R_world
        return self.T_world_base @ T_base_target

    def _move_gizmo(self, target: Target) -> None:
        T = self._target_world(target)
        with self._gizmo_lock, self.server.atomic():
            self.gizmo.wxyz = wxyz_from_matrices(T[:3, :3])
            self.gizmo.position = T[:3, 3]

    def _on_target_moved(self, target: Target, source: str) -> None:
        if source != "gizmo":
            self._move_gizmo(target)
        label = next(k for k, v in KIND_LABELS.items() if v == self.controller.target_kind)
        if self.kind.value != label:  # e.g. a REST target of another kind
            self.kind.value = label

    def _on_gizmo_update(self, event: viser.TransformControlsEvent) -> None:
        # Only store the latest target: the control loop solves it. Grabbing the gizmo
        # ("start", before it moves) already takes over from a playback: it sits on the tip.
        T_world_target = np.eye(4)
        T_world_target[:3, :3] = vtf.SO3(np.asarray(self.gizmo.wxyz)).as_matrix()
        T_world_target[:3, 3] = self.gizmo.position
        T_base_target = np.linalg.inv(self.T_world_base) @ T_world_target
        current = self.controller.current_playback
        playing = current is not None and current.phase == "playing"
        try:
            self.controller.set_target(Target.from_transform(T_base_target), source="gizmo")
        except MotionRefused as exc:  # the e-stop: the gizmo goes back to the held tip
            self.refuse(exc)
            self._move_gizmo(self.controller.measured_tip_target())
            return
        if playing and current is not None and event.client is not None:
            event.client.add_notification(
                "Playback paused",
                f"You took over with the gizmo: {current.name} is paused; "
                f"Play in {current.owner} resumes it.",
                auto_close_seconds=8.0,
            )

    def refuse(self, exc: MotionRefused) -> None:
        """Show why a motion was refused in Teleop's readout."""
        self._notice = f"**Refused:** {exc.reason}"
        self.readout.content = self._notice

    # GUI.
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.configure_theme(control_width="large", dark_mode=False)
        with gui.add_folder("Teleop"):
            self.method = gui.add_dropdown(
                "IK method",
                tuple(METHOD_LABELS),
                initial_value=method_label(self.controller.loop.method),
                hint="How IK turns the target into tendon extensions. DLS: damped least "
                "squares (variable damping is Chiaverini's; fixed is deliberately untuned); "
                "Costs 1-3 optimise: the pose error, the curvature, or the change of the "
                "tendons from the last solve (the paper's choice).",
            )
            self.kind = gui.add_dropdown(
                "Target type", tuple(KIND_LABELS), initial_value="Position + axis"
            )
            self.snap = gui.add_button("Snap target to tip", icon=viser.Icon.TARGET)
            self.reset = gui.add_button("Reset to straight", icon=viser.Icon.ARROW_BAR_TO_UP)
            self.show_ghost = gui.add_checkbox("Show planned (ghost)", initial_value=True)
            self.readout = gui.add_markdown("Solving …")
        with gui.add_folder("Device"):
            self.estop = gui.add_button("E-STOP", color="red", icon=viser.Icon.HAND_STOP)
            self.reset_estop = gui.add_button("Reset e-stop", icon=viser.Icon.PLAYER_PLAY)
            # Only a device with encoders (the serial bridge) is homed.
            self.confirm_home = (
                gui.add_button("Confirm home pose", icon=viser.Icon.HOME_CHECK)
                if isinstance(self.controller.device, Homes)
                else None
            )
            self.device_readout = gui.add_markdown("Device: …")
        with gui.add_folder("Tendons"):
            self.colour_by = gui.add_dropdown(
                "Colour by", tuple(COLOUR_KEY_LABELS), initial_value="Tendon"
            )
            self.colour_key = gui.add_markdown(key_description(self.robot.n_modules, "tendon"))
            self.chart = TendonChart(self.server, self.robot, key="tendon")
        with gui.add_folder("Colour key", expand_by_default=False):
            self.colour_legend = gui.add_markdown(COLOUR_LEGEND)
        self.trajectory_panel = add_trajectory_panel(self.context)
        self.paths_panel = add_paths_panel(self.context, obstacles=self.scene_obstacles)
        self.feedback_panel = add_feedback_panel(self.context)
        self.physics_arm = add_physics_arm(self.context)  # only with --device physics
        self.grow_panel = add_grow_panel(self.context, obstacles=self.scene_obstacles)
        self.centreline_panel = add_centreline_panel(self.context)
        paths_panel = self.paths_panel
        self.workspace_panel = add_workspace_panel(
            self.context, drawing=lambda: paths_panel.strokes, plane=lambda: paths_panel.plane
        )

        @self.colour_by.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            self.set_colour_key(COLOUR_KEY_LABELS[self.colour_by.value])

        @self.method.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            self.controller.set_method(METHOD_LABELS[self.method.value])

        @self.kind.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            self.controller.set_target_kind(KIND_LABELS[self.kind.value])

        @self.snap.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            try:
                self.controller.snap_target_to_tip()
            except MotionRefused as exc:
                self.refuse(exc)

        @self.reset.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            try:
                self.controller.reset_to_straight()
            except MotionRefused as exc:
                self.refuse(exc)

        self.estop.on_click(lambda _: self.controller.stop())

        @self.reset_estop.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            try:
                self.controller.reset_estop()
            except MotionRefused as exc:
                self.refuse(exc)
            else:
                self._notice = ""

        if self.confirm_home is not None:

            @self.confirm_home.on_click
            def _(event: viser.GuiEvent) -> None:
                del event
                try:
                    self.controller.home_device()
                except MotionRefused as exc:
                    self.refuse(exc)
                else:
                    self._notice = ""

        @self.show_ghost.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            self._draw_ghost(self._planned, self._measured)

    def set_colour_key(self, key: ColourKey) -> None:
        """Colour the chart's lines and the 3D tendons by tendon index or by module."""
        self.chart.set_key(key)
        self.actual.set_colour_key(key)
        self.colour_key.content = key_description(self.robot.n_modules, key)
        label = next(k for k, v in COLOUR_KEY_LABELS.items() if v == key)
        if self.colour_by.value != label:
            self.colour_by.value = label

    def _draw_ghost(self, planned: NDArray[np.float64], measured: NDArray[np.float64]) -> None:
        # One at a time: a frame that read the checkbox ticked would otherwise show (and pose)
        # the ghost after the box was unticked from another thread.
        with self._ghost_lock:
            self.ghost.update(planned)
            apart = float(np.abs(planned - measured).max()) > GHOST_MIN_DIFFERENCE
            self.ghost.set_visible(self.show_ghost.value and apart)

    def _on_client_connect(self, client: viser.ClientHandle) -> None:
        # Per-client state is lost on reconnect; rebuild it here.
        button = client.gui.add_button("Reset my view", icon=viser.Icon.CAMERA, order=-1)

        @button.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            # Position first: viser drags the look-at point along when the position changes.
            client.camera.position = self.server.initial_camera.position
            client.camera.look_at = self.server.initial_camera.look_at

    # Per frame (control loop thread).
    def push_frame(self, frame: ControlFrame) -> None:
        """Show one control-loop frame: arms, target colour, readouts, chart."""
        solution = frame.solution
        reachable = frame.source == "playback" or solution is None or solution.status == "converged"
        colour = (
            HELD_COLOUR
            if frame.held
            else BLOCKED_COLOUR
            if frame.blocked
            else OK_COLOUR
            if reachable
            else WARNING_COLOUR
        )
        now = time.monotonic()
        self._planned, self._measured = frame.planned, frame.measured
        self.context.collision_status = contact_status(frame.contact)
        with self.server.atomic():
            self.actual.update(frame.measured)
            self._draw_ghost(frame.planned, frame.measured)
            if colour != self._marker_colour:
                self._marker_colour = colour
                self.marker.color = colour
                self.held_label.visible = frame.held
            # Readouts at most every READOUT_PERIOD, but at once when what they say changes
            # (not only their figures): a drag solves every frame, and every browser would
            # re-parse and lay out Teleop's markdown 30 times a second.
            state = self._readout_state(frame, reachable)
            if now - self._last_readout > READOUT_PERIOD or (
                frame.solved and state != self._readout_shown
            ):
                self._last_readout, self._readout_shown = now, state
                self._update_readouts(frame, reachable)
        self.chart.add(frame.time, frame.commanded, frame.measured)

    def _readout_state(self, frame: ControlFrame, reachable: bool) -> tuple[object, ...]:
        """What Teleop's readout says apart from its figures (solve time, errors)."""
        return (
            reachable,
            frame.held,
            frame.blocked,
            frame.first_use,
            frame.source,
            self._notice,
            frame.rejected,
            self.context.collision_status,
            self._kernel_progress,
            len(compiling()),
        )

    def _update_readouts(self, frame: ControlFrame, reachable: bool) -> None:
        solution = frame.solution
        lines: list[str] = []
        preparing = self.kernel_progress_line()
        if preparing:
            lines.append(preparing)
        if self.context.collision_status:
            lines.append(self.context.collision_status)
        if frame.held:
            lines.append(f"**{frame.rejected}**")
            if self._notice:  # a reset or homing refused while held: why, until one succeeds
                lines.append(self._notice)
        elif frame.blocked:
            lines.append(f"**Collision ahead**: the arm {frame.rejected}.")
        elif self._notice and not frame.solved:
            lines.append(self._notice)
        if not frame.held:
            self._notice = ""
        current = self.controller.current_playback
        if frame.source == "playback" and current is not None and not frame.held:
            lines.append(
                f"**{current.name}** ({current.owner}) drives the arm; the gizmo follows its "
                "tip: drag it to take over."
            )
        elif not frame.held and current is not None and current.note:
            lines.append(
                f"**Playback paused**: {current.note} ({current.name}, step "
                f"{current.status().step:.0f}; **Play** in {current.owner} resumes it)."
            )
        if solution is not None and not frame.held and frame.source == "teleop":
            solve = (
                f"**First solve** (on casadi's virtual machine while its kernel compiles) "
                f"{solution.solve_time * 1e3:.0f} ms"
                if frame.first_use == "compiling"
                else f"**First solve** (kernels loaded) {solution.solve_time * 1e3:.0f} ms"
                if frame.first_use == "loading"
                else f"**Solve** {solution.solve_time * 1e3:.2f} ms"
            )
            lines.append(
                f"{solve} · "
                f"**pos err** {solution.position_error * 1e3:.2f} mm · "
                f"**orient err** {np.degrees(solution.orientation_error):.2f} deg"
                + (" (of the target; the arm is held short of it)" if frame.blocked else "")
            )
            if not reachable:
                lines.append("**Target out of reach**: the arm shows its best effort.")
        # Always from this frame: a line whose cause is gone (the e-stop, a refusal) goes too.
        self.readout.content = "\n\n".join(lines) if lines else IDLE_READOUT
        device = frame.device
        new_faults = self.new_faults(device.faults)
        faults = f" · last event: {new_faults[-1]}" if new_faults else ""  # faults and notes
        why = "".join(f"\n\n{reason.text} (`{reason.code}`)" for reason in device.why)
        self.device_readout.content = (
            f"**{self.controller.device.kind}** · "
            f"{'connected' if device.connected else 'disconnected'} · "
            f"e-stop **{'ACTIVE' if device.estopped else 'off'}** · "
            + ("**needs homing** · " if device.needs_homing else "")
            + f"LED {'on' if device.led else 'off'}{faults}{why}"
            + (f"\n\n{self.context.collision_status}" if self.context.collision_status else "")
        )

    def new_faults(self, faults: tuple[str, ...]) -> tuple[str, ...]:
        """The device's ``faults`` since the last e-stop reset (older ones are not shown)."""
        seen = self.controller.faults_at_reset
        if faults == seen:
            return ()
        if faults[: len(seen)] == seen:
            return faults[len(seen) :]
        # The device keeps only its latest faults: drop the ones seen before the reset.
        return tuple(f for f in faults if f not in seen) or faults[-1:]
