"""The "Grow to shape" panel: pick a scene and method, plan an insertion, watch it grow.

Planning (insertion planner + grow-to-shape, :mod:`app.grow.service`) runs in a worker thread;
the GUI callback only starts it. The growth plays through the
:class:`~app.live.controller.StudioController`, so the device and the actual arm follow and
the ghost shows the plan; a base linear stage (the maze) moves the drawn arm along its axis.
The growth is timed so that at speed 1 no tendon needs more than 90% of its speed limit, and
it starts once the measured arm has reached the growth's first (compressed) state (after a
dragged gizmo took over, Play first brings the arm back to where the growth paused); it does
not start while the measured arm is inside an obstacle.
A scene whose obstacles the measured arm would be inside is not shown: "Go to the scene's start
pose" first drives the arm to the start pose (the compressed arm) along a way the collision
guard lets through in the scene shown (:meth:`~app.live.controller.StudioController.go_to_pose`)
and then shows it. "Reset goal to the scene's" puts the Goal back.
Drawn under ``/grow`` (the stage base frame): the desired path and the traces of the module
tips P1..Pn over the growth (paper Fig. 7C/D). The control loop checks the actual arm against
the obstacles a few times a second (each frame's ``contact``); collisions turn the obstacle red
and mark the touching body segments.
"Show reach past each wall" draws, for every wall of the scene, the tips the arm can reach past
it once grown through its opening as planned (:mod:`app.grow.wall_reach`), as a see-through
cloud in one colour per wall, computed in a worker thread.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time

import numpy as np
import viser
from numpy.typing import NDArray

from app.devices.motion_refused import MotionRefused
from app.grow.exports import GrowthFormat, growth_export
from app.grow.plan import SAMPLE_DT, GrowPlan, plan_from_result
from app.grow.service import path_to_arcs, run_grow, run_plan
from app.grow.wall_reach import WallRegion, wall_regions
from app.live.collision_guard import ArmContact
from app.live.control_loop import ControlFrame
from app.live.playback import TrajectoryPlayback
from app.live.playback_handle import PlaybackHandle
from app.scenes.scene import Scene, load_scene, scene_names
from app.schemas.grow import GrowRequest, InsertionPlanRequest
from app.studio.arm_drawing import wxyz_from_matrices
from app.studio.context import StudioContext
from app.studio.downloads import send_export
from app.studio.scene_obstacles import SceneObstacles
from app.studio.translucent_points import add_translucent_points
from app.studio.vector_field import VectorField
from core.errors import InvalidInput
from core.grow import GROW_METHODS, GrowMethod, compiled_grow_step

_log = logging.getLogger(__name__)

ROOT = "/grow"
GROWTH_STEPS = 30
POINTS_PER_MODULE = 10
"""Backbone points per module of the growth (grow-to-shape's default: its kernel is warmed)."""
CHECK_PERIOD = 0.25
"""Least time between readout updates (s)."""
OWNER = "Grow to shape"
"""This panel's name, as other panels' readouts name it when it takes over."""
DEFAULT_GOAL_BASE = np.array([0.10, 0.0, 0.36])
"""Goal (base frame, m) offered in a scene without one."""
GOAL_LIMIT_MM = 2000.0
"""Largest |x|, |y|, |z| (mm, world) the Goal field takes."""
TRACE_COLOURS = ((214, 39, 40), (44, 160, 44), (31, 119, 180), (148, 103, 189), (255, 127, 14))
PATH_COLOUR = (25, 25, 30)
GOAL_COLOUR = (250, 190, 0)
"""Gold: apart from the teleop target's green."""
CONTACT_COLOUR = (255, 0, 0)
_COMPILE_LOCK = threading.Lock()
START_TOLERANCE = 0.002
"""Largest tendon distance (m) of the measured arm to the growth's first state to start it."""
WALL_REACH_COLOURS = (
    ((23, 190, 207), "cyan"),
    ((227, 119, 194), "pink"),
    ((188, 189, 34), "olive"),
    ((255, 127, 14), "orange"),
)
"""Colour (and its name) of the reach past the first, second, ... wall."""
WALL_REACH_OPACITY = 0.35
WALL_REACH_MARKER = 0.003
"""Radius of one drawn tip of the reach past a wall (m)."""
WALL_REACH_DRAWN = 6000
"""Most tips drawn per wall (every k-th of the region when it has more)."""


def _polyline(points: NDArray[np.float64]) -> NDArray[np.float32]:
    """Segments (P - 1, 2, 3) joining consecutive points (P, 3)."""
    return np.stack([points[:-1], points[1:]], axis=1).astype(np.float32)


def _mm(value: float) -> str:
    return f"{value * 1e3:.1f}"


def _clearance(label: str, value: float) -> str:
    """``label`` and a clearance (m) in mm, or what an infinite one means."""
    return f"{label} {_mm(value)} mm" if np.isfinite(value) else "no obstacle in range"


class GrowPanel:
    """The "Grow to shape" GUI folder and its drawings.

    Args:
        context: The studio's shared state.
        obstacles: The scene's obstacles (drawn and checked); default a new :class:`SceneObstacles`.
        warm_up: Compile the full/selective grow kernel in a background thread now.
    """

    def __init__(
        self,
        context: StudioContext,
        *,
        obstacles: SceneObstacles | None = None,
        warm_up: bool = True,
    ) -> None:
        self.context = context
        self.server: viser.ViserServer = context.server
        self.controller = context.controller
        self.robot = context.robot
        self.obstacles: SceneObstacles = (
            obstacles if obstacles is not None else SceneObstacles(context)
        )
        self.plan: GrowPlan | None = None
        self.playback: PlaybackHandle | None = None
        """The growth's playback (the latest played)."""
        self.stage = 0.0
        self.compiled = threading.Event()
        self._lock = threading.Lock()
        self._worker: threading.Thread | None = None
        self._last_check = -np.inf
        self._last_contact: ArmContact | None = None
        self.collision_checks = 0
        """Live checks that found the actual arm in collision during the current growth."""
        self._sample_steps = np.zeros(1)
        self.awaiting_start = False
        """Whether Play waits for the measured arm to reach the growth's first state."""
        self.pending_scene: Scene | None = None
        """A scene chosen while the measured arm was inside its obstacles: shown once the arm
        is at the start pose (:meth:`go_to_start_pose`)."""
        self.way: PlaybackHandle | None = None
        """The way to the start pose while the arm is on it."""
        self._play_refusal = ""
        """Why Play growth was refused while the arm is inside an obstacle (shown until it is
        out)."""
        self._drawings: list[viser.SceneNodeHandle] = []
        self.wall_regions: list[WallRegion] = []
        """The regions past each wall of the current plan (empty until computed)."""
        self.wall_nodes: dict[str, viser.MeshHandle] = {}
        """The drawn region per wall name."""
        self._wall_worker: threading.Thread | None = None
        self._build_gui()
        self._build_scene()
        names = scene_names()
        current = self.obstacles.scene
        self.select_scene(current.name if current is not None else names[0], redraw=current is None)
        self.controller.add_frame_listener(self._on_frame)
        if warm_up:
            threading.Thread(target=self._warm_up, name="grow-warm-up", daemon=True).start()
        else:
            self.compiled.set()
            self._kernel_state = "ready"
        self._show_status()

    # GUI.
    def _build_gui(self) -> None:
        gui = self.server.gui
        names = scene_names()
        current = self.obstacles.scene
        with gui.add_folder("Grow to shape", expand_by_default=False):
            self.scene_dropdown = gui.add_dropdown(
                "Scene",
                tuple(names),
                initial_value=current.name if current is not None else names[0],
            )
            self.start_pose_button = gui.add_button(
                "Go to the scene's start pose",
                icon=viser.Icon.HOME_MOVE,
                hint="Drive the arm to the start pose (straight, compressed: where a growth "
                "starts) along a way clear of the obstacles shown; a scene not shown because "
                "the arm was inside its obstacles is shown once the arm is there",
            )
            self.scene_readout = gui.add_markdown("")
            self.method_dropdown = gui.add_dropdown(
                "Growth method", GROW_METHODS, initial_value="heuristic"
            )
            self.goal = VectorField(
                gui,
                "Goal (mm, world)",
                name="Goal",
                unit="mm",
                initial_value=(0.0, 0.0, 0.0),
                min=-GOAL_LIMIT_MM,
                max=GOAL_LIMIT_MM,
                hint="x, y, z of the goal in the world frame (mm)",
            )
            self.reset_goal_button = gui.add_button(
                "Reset goal to the scene's",
                icon=viser.Icon.RESTORE,
                hint="Put the Goal back to the scene's goal (in a scene without one, the goal "
                "offered in front of the arm)",
            )
            self.plan_button = gui.add_button("Plan", icon=viser.Icon.ROUTE)
            self.progress = gui.add_progress_bar(0.0, animated=False)
            self.status = gui.add_markdown("")
            self.play_button = gui.add_button(
                "Play growth", icon=viser.Icon.PLAYER_PLAY, disabled=True
            )
            self.pause_button = gui.add_button(
                "Pause growth", icon=viser.Icon.PLAYER_PAUSE, disabled=True
            )
            self.step_slider = gui.add_slider(
                "Growth step", min=0, max=1, step=1, initial_value=0, disabled=True
            )
            self.speed = gui.add_slider(
                "Growth speed",
                min=0.25,
                max=8.0,
                step=0.25,
                initial_value=1.0,
                hint="1 = as fast as the tendon speed limit allows; faster, the arm lags the plan",
            )
            self.show_traces = gui.add_checkbox("Show path and tip traces", initial_value=True)
            self.show_wall_reach = gui.add_checkbox(
                "Show reach past each wall",
                initial_value=False,
                hint="Tips reachable past each wall with the modules before it as planned "
                "and the rest free within their tendon bounds, the body clear of every wall",
            )
            self.wall_readout = gui.add_markdown("")
            self.readout = gui.add_markdown("No growth planned.")
            with gui.add_folder("Export growth", expand_by_default=False):
                self.export_csv = gui.add_button("Growth CSV", icon=viser.Icon.FILE_SPREADSHEET)
                self.export_json = gui.add_button("Growth JSON", icon=viser.Icon.JSON)
        self._kernel_state = "compiling"
        self._plan_state = "No growth planned."

        @self.scene_dropdown.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            current = self.obstacles.scene
            if current is None or current.name != self.scene_dropdown.value:
                self.select_scene(self.scene_dropdown.value)

        @self.goal.on_update
        def _(goal: tuple[float, float, float]) -> None:
            self.goal_marker.position = np.asarray(goal, dtype=float) * 1e-3

        self.reset_goal_button.on_click(lambda _: self.reset_goal())

        @self.start_pose_button.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            self.go_to_start_pose()

        self.plan_button.on_click(lambda _: self._on_plan_click())
        self.export_csv.on_click(lambda event: self._download(event.client, "csv"))
        self.export_json.on_click(lambda event: self._download(event.client, "json"))

        @self.play_button.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            self.play()

        self.pause_button.on_click(lambda _: self.pause())

        @self.step_slider.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client is not None:  # a user, not our own echo
                try:
                    self.seek(float(self.step_slider.value))
                except MotionRefused as exc:
                    self.readout.content = f"**Refused:** {exc.reason}"

        @self.speed.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            playback = self._active_playback()
            if playback is not None:
                playback.set_speed(float(self.speed.value))

        @self.show_traces.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            for handle in self._drawings:
                handle.visible = self.show_traces.value

        @self.show_wall_reach.on_update
        def _(event: viser.GuiEvent) -> None:
            del event
            if self.show_wall_reach.value and not self.wall_nodes:
                self.start_wall_reach()
            for handle in self.wall_nodes.values():
                handle.visible = self.show_wall_reach.value

    def _build_scene(self) -> None:
        scene = self.server.scene
        self.frame = scene.add_frame(ROOT, show_axes=False)
        self.goal_marker = scene.add_icosphere(
            f"{ROOT}_goal",
            radius=0.008,
            color=GOAL_COLOUR,
            subdivisions=2,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.contact = scene.add_line_segments(
            f"{ROOT}/contact",
            np.zeros((1, 2, 3), dtype=np.float32),
            CONTACT_COLOUR,
            thickness=0.012,
            visible=False,
        )

    def _show_status(self) -> None:
        kernels = {
            "compiling": "Grow kernels: **compiling…** (full/selective wait for it; "
            "heuristic is ready)",
            "ready": "Grow kernels: ready",
        }.get(self._kernel_state, self._kernel_state)
        self.status.content = f"{self._plan_state}\n\n{kernels}"

    def _set_plan_state(self, text: str, *, progress: float | None = None) -> None:
        self._plan_state = text
        if progress is not None:
            self.progress.value = progress
            self.progress.animated = 0.0 < progress < 100.0
        self._show_status()

    def _warm_up(self) -> None:
        # Lowest CPU priority for this thread and the C compiler it starts (Linux: per thread).
        with contextlib.suppress(AttributeError, OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 19)
        try:
            with _COMPILE_LOCK:  # one compile per process, however many studios start
                compiled_grow_step(self.robot.n_modules, POINTS_PER_MODULE, "physical")
            self._kernel_state = "ready"
        except Exception as exc:  # a missing compiler falls back inside core; anything else
            _log.exception("grow kernel warm-up failed")
            self._kernel_state = f"Grow kernels: warm-up failed ({exc})"
        finally:
            self.compiled.set()
            self._show_status()

    # Scene.
    def select_scene(self, name: str, *, redraw: bool = True) -> Scene | None:
        """Show scene ``name``: obstacles redrawn, arm remounted, plan cleared, goal reset.

        Refused (None) while the measured arm, mounted as in ``name``, would be inside one of
        its obstacles: the scene shown stays, the readout under the Scene dropdown names the
        obstacle and the clearance, and **Go to the scene's start pose** takes the arm there
        and then shows ``name``.
        """
        if redraw:
            try:
                chosen = load_scene(name)
            except (KeyError, ValueError) as exc:
                self._set_plan_state(f"**Scene {name!r} not shown**: {exc}")
                return None
            if self._refused(chosen):
                return None
        self._stop_our_playback()
        try:
            scene = self.obstacles.show(name) if redraw else self.obstacles.scene
        except (KeyError, ValueError) as exc:
            self._set_plan_state(f"**Scene {name!r} not shown**: {exc}")
            return None
        assert scene is not None
        self.stage = 0.0
        self._clear_plan()
        if self.pending_scene is not None:
            self.pending_scene = None
            self.scene_readout.content = ""
        T = self.obstacles.T_world_stage_base
        with self.server.atomic():
            self.frame.wxyz = wxyz_from_matrices(T[:3, :3])
            self.frame.position = T[:3, 3]
            if self.scene_dropdown.value != scene.name:
                self.scene_dropdown.value = scene.name
            along_path = scene.goal is None and scene.path is not None
            self.goal.disabled = along_path
            self.reset_goal_button.disabled = along_path
            self.goal_marker.visible = not along_path  # the goal Plan plans to is always shown
        self.reset_goal()
        how = (
            "grows the arm along the scene's path"
            if along_path
            else "finds how the arm grows in to reach the goal"
        )
        self._set_plan_state(f"**{scene.name}**: {scene.description} **Plan** {how}.", progress=0.0)
        return scene

    def _refused(self, scene: Scene) -> bool:
        """Whether ``scene`` must not be shown now: the measured arm would be inside one of
        its obstacles (the readout and a notification say so, the dropdown goes back)."""
        contact = self.obstacles.arm_contact(self.controller.measured_tendons(), scene=scene)
        if contact is None or not contact.check.collides:
            return False
        shown = self.obstacles.scene
        if shown is not None and self.scene_dropdown.value != shown.name:
            self.scene_dropdown.value = shown.name
        inside = (
            f"the arm as it stands would be inside {', '.join(contact.obstacles)} "
            f"(clearance {_mm(contact.check.min_clearance)} mm)"
        )
        start = self.obstacles.arm_contact(self.robot.straight_tendons(), scene=scene)
        if start is not None and start.check.collides:
            self.pending_scene = None
            text = (
                f"**{scene.name} not shown**: {inside}, and its start pose too "
                f"(clearance {_mm(start.check.min_clearance)} mm)."
            )
        else:
            self.pending_scene = scene
            text = (
                f"**{scene.name} not shown**: {inside}. **Go to the scene's start pose** "
                f"takes the arm to {scene.name}'s start pose (straight, compressed) clear of "
                "the obstacles shown, then shows the scene."
            )
        self.scene_readout.content = text
        for client in self.server.get_clients().values():
            client.add_notification(
                f"{scene.name} not shown",
                f"The arm as it stands would be inside {', '.join(contact.obstacles)} "
                f"(clearance {_mm(contact.check.min_clearance)} mm).",
                color="yellow",
                auto_close_seconds=10.0,
            )
        return True

    def scene_goal(self, scene: Scene) -> NDArray[np.float64]:
        """The goal (world, m) of ``scene``, or the goal offered in front of the arm in a
        scene without one."""
        if scene.goal is not None:
            return np.asarray(scene.goal, dtype=float)
        T = self.obstacles.T_world_stage_base
        return (T @ np.append(DEFAULT_GOAL_BASE, 1.0))[:3]

    def reset_goal(self) -> None:
        """Put the Goal field and its marker back to the shown scene's goal."""
        scene = self.obstacles.scene
        if scene is None:
            return
        goal = self.scene_goal(scene)
        self.goal.value = self.goal.coerce(np.round(goal * 1e3, 1))
        self.goal_marker.position = goal

    def go_to_start_pose(self) -> bool:
        """Drive the arm to the start pose (straight, compressed: a growth's first state)
        along a way the collision guard lets through in the scene shown; a scene waiting for
        it (:attr:`pending_scene`) is shown once the arm is there.

        Refused (False, why under the Scene dropdown) while the e-stop is active or when the
        guard would refuse a step of every way.
        """
        target = self.pending_scene or self.obstacles.scene
        label = f"{target.name}'s start pose" if target is not None else "the start pose"
        self._stop_our_playback()
        try:
            way = self.controller.go_to_pose(
                self.robot.straight_tendons(), name=f"to {label}", owner=OWNER
            )
        except MotionRefused as exc:
            self.scene_readout.content = f"**Go to the scene's start pose refused**: {exc.reason}."
            return False
        with self._lock:
            self.way = way
        self.scene_readout.content = f"**Going** {way.name} …"
        return True

    def _clear_plan(self) -> None:
        with self._lock:
            self.plan = None
            self.playback = None
            self.awaiting_start = False
        for handle in self._drawings:
            handle.remove()
        self._drawings.clear()
        self._clear_wall_reach()
        self.contact.visible = False
        self.obstacles.highlight(())
        self.play_button.disabled = True
        self.pause_button.disabled = True
        self.step_slider.disabled = True
        self.readout.content = "No growth planned."

    # The reach past each wall.
    def _clear_wall_reach(self) -> None:
        for handle in self.wall_nodes.values():
            handle.remove()
        self.wall_nodes = {}
        self.wall_regions = []
        self.wall_readout.content = ""

    def start_wall_reach(self) -> threading.Thread | None:
        """Compute the reach past each wall of the current plan in a worker thread and draw
        it; returns the thread, or None without a plan or while one computes."""
        with self._lock:
            plan, scene = self.plan, self.obstacles.scene
            if plan is None or scene is None:
                self.wall_readout.content = "Reach past each wall: plan a growth first."
                return None
            if self._wall_worker is not None and self._wall_worker.is_alive():
                return None
            worker = threading.Thread(
                target=self._compute_wall_reach, args=(plan, scene), name="wall-reach", daemon=True
            )
            self._wall_worker = worker
        self.wall_readout.content = "Reach past each wall: sampling …"
        worker.start()
        return worker

    def _compute_wall_reach(self, plan: GrowPlan, scene: Scene) -> None:
        started = time.perf_counter()
        try:
            regions = wall_regions(self.robot, scene, plan)
        except Exception as exc:  # shown, not raised: a GUI thread has no caller
            _log.exception("reach past the walls failed")
            self.wall_readout.content = f"Reach past each wall **failed**: {exc}"
            return
        if self.plan is not plan:  # a new plan (or none) meanwhile: compute for it instead
            with self._lock:
                self._wall_worker = None
            if self.show_wall_reach.value and self.plan is not None and not self.wall_nodes:
                self.start_wall_reach()
            return
        self._draw_wall_reach(regions, seconds=time.perf_counter() - started)

    def _draw_wall_reach(self, regions: list[WallRegion], *, seconds: float) -> None:
        for handle in self.wall_nodes.values():
            handle.remove()
        nodes: dict[str, viser.MeshHandle] = {}
        lines = []
        visible = bool(self.show_wall_reach.value)
        with self.server.atomic():
            for i, region in enumerate(regions):
                colour, colour_name = WALL_REACH_COLOURS[i % len(WALL_REACH_COLOURS)]
                if not len(region.positions):
                    lines.append(f"**{region.wall}**: nothing reachable past it ({region.reason}).")
                    continue
                every = max(1, -(-len(region.positions) // WALL_REACH_DRAWN))
                nodes[region.wall] = add_translucent_points(
                    self.server.scene,
                    f"{ROOT}/wall_reach/{region.wall}",
                    region.positions[::every],
                    colour,
                    radius=WALL_REACH_MARKER,
                    opacity=WALL_REACH_OPACITY,
                    visible=visible,
                )
                free = ", ".join(
                    f"m{k + 1}" for k in range(region.fixed_modules, self.robot.n_modules)
                )
                lines.append(
                    f"**{region.wall}** ({colour_name}): {len(region.positions):,} tips, up to "
                    f"{_mm(float(region.depth.max()))} mm past it; {free} free, the rest as at "
                    f"step {region.step}."
                )
        self.wall_nodes = nodes
        self.wall_regions = regions
        if not regions:
            lines.append("This scene has no walls.")
        self.wall_readout.content = (
            "**Reach past each wall** (tips past its far face, body clear of every wall; "
            f"{seconds:.1f} s):\n\n" + "\n\n".join(lines)
        )

    # Planning.
    def _on_plan_click(self) -> None:
        self.start_plan()

    def start_plan(self) -> threading.Thread | None:
        """Plan in a worker thread (one at a time); returns it, or None if one is running."""
        with self._lock:
            if self._worker is not None and self._worker.is_alive():
                return None
            scene = self.obstacles.scene
            if scene is None:
                self._set_plan_state("**No scene to plan in.**")
                return None
            method: GrowMethod = self.method_dropdown.value  # pyright: ignore[reportAssignmentType]
            try:
                goal_world = np.asarray(self.goal.checked(), dtype=float) * 1e-3
            except InvalidInput as exc:  # put back and noted at the field
                self._set_plan_state(f"**Cannot plan**: {exc}. Nothing was planned.")
                return None
            worker = threading.Thread(
                target=self._plan, args=(scene, method, goal_world), name="grow-plan", daemon=True
            )
            self._worker = worker
        self.plan_button.disabled = True
        worker.start()
        return worker

    def _plan(self, scene: Scene, method: GrowMethod, goal_world: NDArray[np.float64]) -> None:
        started = time.perf_counter()
        try:
            if method != "heuristic" and not self.compiled.is_set():
                self._set_plan_state(
                    f"Waiting for the {method} grow kernel to compile (first use, ~15 s)…",
                    progress=10.0,
                )
                self.compiled.wait()
            self._set_plan_state(f"Planning in **{scene.name}** ({method})…", progress=30.0)
            plan = self._solve(scene, method, goal_world)
            if self.obstacles.scene is not scene:
                return  # the scene changed meanwhile: this plan is stale
            self._show_plan(plan)
            verdict = {
                "ok": "**collision-free**",
                "grown": "**grown** along the path",
                "collision": "**collides**",
                "unreachable": "**goal not reached**",
            }[plan.status]
            goal = "" if np.isnan(plan.goal_error) else f" · goal err {_mm(plan.goal_error)} mm"
            self._set_plan_state(
                f"{verdict} · {plan.method} · {plan.steps} steps · "
                f"{time.perf_counter() - started:.1f} s{goal} · "
                f"{_clearance('min clearance', plan.min_clearance)}",
                progress=100.0,
            )
        except (KeyError, ValueError) as exc:
            self._set_plan_state(f"**Could not plan**: {exc}", progress=0.0)
        except Exception as exc:  # keep serving: a failed plan must not break the studio
            _log.exception("grow plan failed")
            self._set_plan_state(f"**Planning failed**: {exc}", progress=0.0)
        finally:
            self.plan_button.disabled = False

    def _solve(self, scene: Scene, method: GrowMethod, goal_world: NDArray[np.float64]) -> GrowPlan:
        if scene.goal is None and scene.path is not None:
            request = GrowRequest.model_validate(
                {
                    "path": path_to_arcs(scene.path),
                    "method": method,
                    "steps": GROWTH_STEPS,
                    "base_stage": scene.stage,
                    "points_per_module": POINTS_PER_MODULE,
                    "backbones": True,
                }
            )
            result = run_grow(self.robot, request)
            return plan_from_result(result, scene=scene.name, method=method, status="grown")
        # The drawn stage base may differ from the scene file's (an upright arm at the origin
        # stands on its motor block): express the goal so the plan lands where it is drawn.
        T_draw, T_file = self.obstacles.T_world_stage_base, scene.T_world_base
        goal_base = T_draw[:3, :3].T @ (goal_world - T_draw[:3, 3])
        approach = None
        if scene.approach is not None:
            approach = (T_file[:3, :3] @ (T_draw[:3, :3].T @ scene.approach)).tolist()
        request = InsertionPlanRequest(
            scene=scene.name,
            method=method,
            goal=(T_file[:3, :3] @ goal_base + T_file[:3, 3]).tolist(),
            approach=approach,
            steps=GROWTH_STEPS,
        )
        result = run_plan(self.robot, request)
        return plan_from_result(result, scene=scene.name, method=method, status=result["status"])

    def export(self, kind: GrowthFormat) -> str | None:
        """The plan as ``POST /plan`` (or ``POST /grow``) answers it with ``format`` "csv" or
        "json" (None: no plan)."""
        plan = self.plan
        return None if plan is None else growth_export(plan.result, kind)

    def _download(self, client: viser.ClientHandle | None, kind: GrowthFormat) -> None:
        plan = self.plan
        name = "" if plan is None else f"growth_{plan.scene}_{plan.method}.{kind}"
        send_export(client, name, self.export(kind), missing="Plan a growth first.")

    def restore_plan(self, plan: GrowPlan) -> None:
        """Show a kept ``plan`` of the scene shown (checked against it already: a plan that
        collides now has status "collision" and cannot be played)."""
        self._show_plan(plan)
        verdict = "**collides** with the scene" if plan.status == "collision" else plan.status
        self._set_plan_state(
            f"Kept growth from the last session: {verdict} · {plan.method} · {plan.steps} "
            f"steps · min clearance {_mm(plan.min_clearance)} mm",
            progress=100.0,
        )

    def _show_plan(self, plan: GrowPlan) -> None:
        for handle in self._drawings:
            handle.remove()
        self._drawings.clear()
        self._clear_wall_reach()
        scene = self.server.scene
        s = np.linspace(0.0, plan.path.total_length, 200)
        visible = self.show_traces.value
        with self.server.atomic():
            self._drawings.append(
                scene.add_line_segments(
                    f"{ROOT}/path",
                    _polyline(plan.path.points_at(s)),
                    PATH_COLOUR,
                    thickness=0.003,
                    visible=visible,
                )
            )
            for i, tips in enumerate(plan.module_tips(self.robot.n_modules)):
                self._drawings.append(
                    scene.add_line_segments(
                        f"{ROOT}/traces/P{i + 1}",
                        _polyline(tips),
                        TRACE_COLOURS[i % len(TRACE_COLOURS)],
                        thickness=0.004,
                        visible=visible,
                    )
                )
                self._drawings.append(
                    scene.add_label(
                        f"{ROOT}/labels/P{i + 1}",
                        f"P{i + 1}",
                        position=tuple(tips[-1] + np.array([0.0, 0.0, 0.012])),
                        visible=visible,
                    )
                )
            self.step_slider.max = plan.steps - 1
            self.step_slider.value = 0
            self.step_slider.disabled = False
            self.play_button.disabled = plan.status == "collision"
            self.pause_button.disabled = plan.status == "collision"
        with self._lock:
            self.plan = plan
            self.playback = None
        self.readout.content = (
            f"This growth collides (min clearance {_mm(plan.min_clearance)} mm): it cannot "
            "be played. Move the goal or pick another method and plan again."
            if plan.status == "collision"
            else f"Planned {plan.steps} steps: press **Play growth**."
        )
        if self.show_wall_reach.value:
            self.start_wall_reach()

    # Playback.
    def _active_playback(self) -> PlaybackHandle | None:
        """Our growth's playback if it is the controller's current one."""
        playback = self.playback
        return playback if playback is not None and playback.current else None

    def _load(self) -> PlaybackHandle | None:
        """Our growth's playback, made the controller's current one (paused) if it is not."""
        plan = self.plan
        if plan is None:
            return None
        handle = self._active_playback()
        if handle is None:
            samples, self._sample_steps = plan.timeline(self.robot.actuation.max_tendon_speed)
            playback = TrajectoryPlayback(
                samples, dt=SAMPLE_DT, name=f"grow {plan.scene} ({plan.method})"
            )
            playback.pause()
            playback.set_speed(float(self.speed.value))
            handle = self.controller.play(playback, owner=OWNER)
            self.collision_checks = 0
            with self._lock:
                self.playback = handle
        return handle

    @property
    def _sample_index(self) -> NDArray[np.float64]:
        return np.arange(len(self._sample_steps), dtype=float)

    def plan_step(self, sample: float) -> float:
        """The (fractional) plan step at playback sample ``sample``."""
        return float(np.interp(sample, self._sample_index, self._sample_steps))

    def play(self) -> bool:
        """Play the growth: from the start (once the arm is there) if new or at the end.

        The growth's first state is the compressed arm; the device may be far from it, so the
        playback waits at step 0 until the measured arm arrives (pressing Play again while it
        waits starts at once). After a dragged gizmo took over, it waits the same way for the
        arm to get back to where the growth paused. While it plays, nothing (the readout says
        so). Refused (False, with the reason in the readout) for a plan that collides, while
        the measured arm is inside an obstacle and while the e-stop is active.
        """
        plan = self.plan
        if plan is not None and plan.status == "collision":
            self.readout.content = (
                f"Refused: this growth collides (min clearance {_mm(plan.min_clearance)} mm)."
            )
            return False
        contact = self.obstacles.arm_contact(self.controller.measured_tendons())
        if contact is not None and contact.check.collides:
            self.awaiting_start = False
            self._play_refusal = (
                f"**Play growth refused**: the arm is inside {', '.join(contact.obstacles)} "
                f"(clearance {_mm(contact.check.min_clearance)} mm) and a growth must not start "
                "from inside an obstacle. **Go to the scene's start pose** first."
            )
            self.readout.content = self._play_refusal
            return False
        self._play_refusal = ""
        try:
            self._play()
        except MotionRefused as exc:
            self.awaiting_start = False
            self.readout.content = f"**Refused:** {exc.reason}"
            return False
        return True

    def _play(self) -> None:
        handle = self._active_playback()
        if handle is not None and handle.phase == "playing":
            for client in self.server.get_clients().values():
                client.add_notification(
                    "Already playing", f"{handle.name} is already playing.", auto_close_seconds=6.0
                )
            return
        if handle is not None and self.awaiting_start:
            self.awaiting_start = False
            self.controller.resume_playback(handle)
            return
        handle = self._load()
        if handle is None:
            return
        status = handle.status()
        if status.finished or status.step == 0.0:
            self.controller.seek_playback(handle, 0.0)
            self.awaiting_start = True
        elif not handle.drives:  # a target took over: back on the growth before it goes on
            self.controller.seek_playback(handle, status.step)
            self.awaiting_start = True
        else:
            self.controller.resume_playback(handle)

    def pause(self) -> None:
        """Hold the growth."""
        self.awaiting_start = False
        handle = self._active_playback()
        if handle is not None:
            handle.pause()

    def seek(self, step: float) -> None:
        """Pause the growth at ``step`` (loading it if needed).

        Raises:
            MotionRefused: the e-stop is active.
        """
        handle = self._load()
        self.awaiting_start = False
        if handle is not None:
            sample = float(np.interp(step, self._sample_steps, self._sample_index))
            self.controller.seek_playback(handle, sample)

    def _stop_our_playback(self) -> None:
        handle = self._active_playback()
        if handle is not None:
            self.controller.stop_playback(handle)

    # Per frame (control loop thread).
    def _on_frame(self, frame: ControlFrame) -> None:
        way = self.way
        if way is not None:
            self._follow_way(way, frame)
        plan, playback = self.plan, self._active_playback()
        if plan is not None and playback is not None and self.awaiting_start:
            if frame.held or not playback.drives:
                self.awaiting_start = False  # the e-stop or a target: Play must be pressed again
            elif np.abs(frame.measured - playback.playback.sample()).max() < START_TOLERANCE:
                self.awaiting_start = False
                with contextlib.suppress(MotionRefused):
                    self.controller.resume_playback(playback)
        elif plan is not None and playback is not None and frame.playback is not None:
            stage = plan.stage_at(self.plan_step(frame.playback.step))
            if abs(stage - self.stage) > 1e-6:
                self.stage = stage
                self.obstacles.mount(stage=stage)
                self.controller.set_stage(stage)  # the physics twin's base rides along
        now = time.monotonic()
        if now - self._last_check < CHECK_PERIOD:
            return
        self._last_check = now
        try:
            self._check_and_report(frame, plan, playback)
        except Exception:  # never break the control loop over a readout
            _log.exception("grow readout failed")

    def _follow_way(self, way: PlaybackHandle, frame: ControlFrame) -> None:
        """On the way to the start pose: once there, show the scene waiting for it; say why
        if something else took over or the guard held the arm."""
        pending = self.pending_scene
        label = f"{pending.name}'s start pose" if pending is not None else "the start pose"
        phase = way.phase
        if phase == "done":
            if np.abs(frame.measured - way.playback.tendons[-1]).max() >= START_TOLERANCE:
                return  # the arm catches up with the way's end
            if not self._forget_way(way):
                return
            if pending is None:
                self.scene_readout.content = "The arm is at the start pose."
            else:  # drawing a scene takes a while: not on the control loop's thread
                threading.Thread(
                    target=self.select_scene, args=(pending.name,), name="grow-scene", daemon=True
                ).start()
        elif phase == "stopped" or (phase == "paused" and (way.note or frame.blocked)):
            if not self._forget_way(way):
                return  # a new way replaced it
            why = way.note or frame.rejected or "it was stopped"
            self.scene_readout.content = f"Going to {label} **stopped**: {why}." + (
                f" {pending.name} is not shown." if pending is not None else ""
            )

    def _forget_way(self, way: PlaybackHandle) -> bool:
        """Stop following ``way``; False if another way is followed by now."""
        with self._lock:
            if self.way is not way:
                return False
            self.way = None
            return True

    def _check_and_report(
        self, frame: ControlFrame, plan: GrowPlan | None, playback: PlaybackHandle | None
    ) -> None:
        lines: list[str] = []
        mine = self.playback
        if plan is not None and mine is not None and playback is None and mine.note:
            lines.append(f"Growth **stopped**: {mine.note}.")
        elif playback is not None and playback.phase == "paused" and playback.note:
            lines.append(f"Growth **paused**: {playback.note}.")
        if plan is not None:
            step = (
                self.plan_step(frame.playback.step)
                if (playback is not None and frame.playback)
                else None
            )
            if step is not None and self.awaiting_start:
                lines.append("Moving the arm to the growth's first state …")
            elif step is not None:
                k = min(round(step), plan.steps - 1)
                self.step_slider.value = k
                lines.append(
                    f"**Step** {k} / {plan.steps - 1} · **tip err** {_mm(plan.tip_errors[k])} mm · "
                    f"**path err** {_mm(plan.path_errors[k])} mm · "
                    f"{_clearance('**plan clearance**', plan.clearance[k])}"
                    + (" · **the plan collides here**" if plan.collides[k] else "")
                )
        scene, contact = self.obstacles.scene, frame.contact
        if scene is None or not scene.obstacles:
            contact = None
        if contact is None or not contact.check.collides:
            self._play_refusal = ""  # the arm is out: Play may start
        if contact is None:
            self.obstacles.highlight(())
            if self.contact.visible:
                self.contact.visible = False
        else:
            check, world = contact.check, contact.backbone
            hit = check.colliding_segments
            self.obstacles.highlight(contact.touching)
            with self.server.atomic():
                if hit.size:
                    T_stage = self.obstacles.T_world_stage_base
                    local = (world - T_stage[:3, 3]) @ T_stage[:3, :3]
                    self.contact.points = np.stack([local[hit], local[hit + 1]], axis=1).astype(
                        np.float32
                    )
                    self.contact.visible = True
                else:
                    self.contact.visible = False
            new_check = contact is not self._last_contact
            self._last_contact = contact
            collides = contact.penetrates
            if playback is not None and collides and not self.awaiting_start and new_check:
                self.collision_checks += 1
            touched = ", ".join(contact.obstacles)
            if check.collides and self._play_refusal:
                lines.append(self._play_refusal)
            if collides:
                lines.append(
                    f"**Actual arm in COLLISION** with {touched} · "
                    f"clearance {_mm(check.min_clearance)} mm"
                )
            elif check.collides:
                lines.append(
                    f"**Actual arm touching** {touched} (within {contact.tolerance * 1e3:g} mm, "
                    f"as the collision guard allows) · clearance {_mm(check.min_clearance)} mm"
                )
            else:
                lines.append(
                    f"**Actual arm** {_clearance('clearance', check.min_clearance)} · no collision"
                )
            if playback is not None and self.collision_checks:
                lines.append(f"Collisions seen in {self.collision_checks} checks of this growth.")
        if not lines:
            return
        self.readout.content = "\n\n".join(lines)


def add_grow_panel(context: StudioContext, *, obstacles: SceneObstacles | None = None) -> GrowPanel:
    """Add the "Grow to shape" folder to the studio's GUI (warms up the grow kernel)."""
    return GrowPanel(context, obstacles=obstacles)
