"""The "Grow along a curve" panel: draw or import a 3D centreline, fit it with arcs, grow along it.

Waypoints are in the robot base frame (drawn under ``/centreline``, which sits on the arm's
base): with "Add waypoints" on, a click in the scene adds one where the click ray meets the
horizontal plane at the waypoint height (base z); each waypoint has a gizmo to drag it anywhere
in 3D. A CSV/JSON polyline or a scene file's path can be imported instead. The centreline starts
at the base along the arm's axis: "Fit arcs" fits a G1 chain of arcs from there
(:mod:`core.grow.centreline`), draws each arc in its own colour over the polyline and lists
S/K/Phi, the fit error and whether the modules can make each arc. "Grow along it" runs
grow-to-shape along the fitted arcs in a worker thread; "Play growth" plays it through the
controller (first moving the measured arm to the growth's compressed start at the tendon speed
limit), so the device and the drawn arm follow. Play resumes a paused growth and leaves a
playing one alone; after another playback or a dragged gizmo took over, it starts again from
the measured arm.
"""

from __future__ import annotations

import logging
import threading
import time

import numpy as np
import viser
from numpy.typing import ArrayLike, NDArray

from app.devices.motion_refused import MotionRefused
from app.grow.centreline import centreline_fit
from app.grow.exports import GrowthFormat, growth_export
from app.grow.plan import SAMPLE_DT, SPEED_MARGIN, GrowPlan, plan_from_result
from app.grow.polyline_file import parse_polyline, path_points
from app.grow.service import run_grow
from app.live.control_loop import ControlFrame
from app.live.playback_handle import PlaybackHandle
from app.scenes.scene import load_scene, scene_names
from app.schemas.grow import GrowRequest
from app.studio.arm_drawing import wxyz_from_matrices
from app.studio.context import StudioContext
from app.studio.downloads import send_export
from app.studio.scene_click_mode import SceneClickMode
from core.grow import GROW_METHODS, CentrelineFit, GrowMethod
from core.kinematics import forward_kinematics

_log = logging.getLogger(__name__)

ROOT = "/centreline"
GROWTH_STEPS = 30
POINTS_PER_MODULE = 10
BOUNDS = ("physical", "path_arcs", "free")
ARC_COLOURS = (
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (128, 128, 0),
)
POLYLINE_COLOUR = (90, 90, 90)
WAYPOINT_COLOUR = (255, 200, 0)
MAX_HANDLES = 24
"""Most waypoints given a drag gizmo (a long imported polyline is drawn without them)."""
DEFAULT_HEIGHT_MM = 250.0
"""The studio's teleop gizmo: hidden while clicks add waypoints (it would take them)."""
READOUT_PERIOD = 0.25
"""Least time between readout updates of the measured tip (s)."""
OWNER = "Grow along a curve"
"""This panel's name, as other panels' readouts name it when it takes over."""


def lead_in(
    start: NDArray[np.float64], end: NDArray[np.float64], *, max_tendon_speed: float, dt: float
) -> NDArray[np.float64]:
    """Tendon samples (T, N, 3) from ``start`` to ``end`` (m) at ``SPEED_MARGIN`` of the speed
    limit (m/s), ``dt`` s apart, ``end`` excluded."""
    change = float(np.abs(end - start).max())
    n = int(np.ceil(change / (SPEED_MARGIN * max_tendon_speed * dt)))
    w = (np.arange(n) / max(n, 1))[:, None, None]
    return (1.0 - w) * start + w * end


def _segments(points: NDArray[np.float64]) -> NDArray[np.float32]:
    return np.stack([points[:-1], points[1:]], axis=1).astype(np.float32)


class CentrelinePanel:
    """The "Grow along a curve" GUI folder and its scene nodes.

    Args:
        context: The studio's shared state.
    """

    def __init__(self, context: StudioContext) -> None:
        self.context = context
        self.server: viser.ViserServer = context.server
        self.controller = context.controller
        self.robot = context.robot
        self.waypoints: list[NDArray[np.float64]] = []
        """The centreline's points (base frame, m), base end first (the base is implied)."""
        self.fit_result: CentrelineFit | None = None
        self.plan: GrowPlan | None = None
        self.playback: PlaybackHandle | None = None
        """The growth's playback (the latest played)."""
        self.base_stage: float | None = None
        """Base-stage insertion (m) of an imported scene path; None otherwise."""
        self._lock = threading.RLock()
        self._worker: threading.Thread | None = None
        self._handles: list[viser.TransformControlsHandle] = []
        self._arc_nodes: list[viser.SceneNodeHandle] = []
        self._lead_in_samples = 0
        self._last_readout = -np.inf
        self._build_gui()
        self._build_scene()
        self.controller.add_frame_listener(self._on_frame)

    # GUI.
    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Grow along a curve", expand_by_default=False):
            gui.add_markdown(
                "Click waypoints (or import a polyline), **Fit arcs**, then **Grow along it** "
                "and **Play**. The curve starts at the arm's base along its axis."
            )
            self.draw_mode = gui.add_checkbox("Add waypoints (click)", initial_value=False)
            reach_mm = round(self.robot.max_reach * 1e3)
            self.height = gui.add_slider(
                "Waypoint height (mm)",
                min=0.0,
                max=reach_mm,
                step=5.0,
                initial_value=5.0 * round(min(DEFAULT_HEIGHT_MM, reach_mm / 2) / 5.0),  # short arms
                hint="Height above the base (base z) of the plane a click lands on; drag a "
                "waypoint's gizmo to move it off that plane.",
            )
            self.remove_last = gui.add_button("Remove last waypoint", icon=viser.Icon.BACKSPACE)
            self.clear_button = gui.add_button("Clear waypoints", icon=viser.Icon.ERASER)
            self.upload = gui.add_upload_button(
                "Import CSV/JSON polyline",
                icon=viser.Icon.UPLOAD,
                mime_type=".csv,.json,.txt,text/csv,application/json",
                hint="Rows x, y, z or [[x, y, z], ...] in metres, base frame; or a scene file.",
            )
            with_path = tuple(n for n in scene_names() if load_scene(n).path is not None)
            self.scene_dropdown = gui.add_dropdown(
                "Scene path", with_path or ("(none)",), disabled=not with_path
            )
            self.use_scene = gui.add_button(
                "Use scene path", icon=viser.Icon.ROUTE, disabled=not with_path
            )
            self.fit_button = gui.add_button("Fit arcs", icon=viser.Icon.VECTOR_BEZIER)
            self.fit_table = gui.add_markdown("No waypoints yet.")
            self.method_dropdown = gui.add_dropdown(
                "Curve growth method", GROW_METHODS, initial_value="heuristic"
            )
            self.bounds_dropdown = gui.add_dropdown(
                "Curve bounds",
                BOUNDS,
                initial_value="physical",
                hint="physical: tendon bounds; path_arcs: the K/Phi ranges of the path's arcs; "
                "free: curvature unbounded (simulation only, the arm plays the clipped tendons)",
            )
            self.grow_button = gui.add_button("Grow along it", icon=viser.Icon.PLANT, disabled=True)
            self.play_button = gui.add_button(
                "Play curve growth", icon=viser.Icon.PLAYER_PLAY, disabled=True
            )
            self.pause_button = gui.add_button(
                "Pause curve growth", icon=viser.Icon.PLAYER_PAUSE, disabled=True
            )
            self.readout = gui.add_markdown("")
            with gui.add_folder("Export curve growth", expand_by_default=False):
                self.export_csv = gui.add_button(
                    "Curve growth CSV", icon=viser.Icon.FILE_SPREADSHEET
                )
                self.export_json = gui.add_button("Curve growth JSON", icon=viser.Icon.JSON)
        self.export_csv.on_click(lambda event: self._download(event.client, "csv"))
        self.export_json.on_click(lambda event: self._download(event.client, "json"))
        self.click_mode = SceneClickMode(
            self.server,
            on_click=self._on_scene_click,
            hidden_handles=lambda: tuple(self._handles),  # a click must not land on them
            checkbox=self.draw_mode,
        )
        self.remove_last.on_click(lambda _: self._remove_last())
        self.clear_button.on_click(lambda _: self.set_waypoints([]))
        self.upload.on_upload(lambda event: self._on_upload(event.client))
        self.use_scene.on_click(lambda event: self.use_scene_path(self.scene_dropdown.value))
        self.pause_button.on_click(lambda _: self.pause())

        @self.fit_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.fit(client=event.client)

        @self.grow_button.on_click
        def _(event: viser.GuiEvent) -> None:
            del event
            self.start_grow()

        @self.play_button.on_click
        def _(event: viser.GuiEvent) -> None:
            try:
                self.play()
            except MotionRefused as exc:
                self._notify(event.client, "Refused", exc.reason, error=True)

    def _build_scene(self) -> None:
        scene = self.server.scene
        self.frame = scene.add_frame(ROOT, show_axes=False)
        self.polyline = scene.add_line_segments(
            f"{ROOT}/polyline",
            np.zeros((1, 2, 3), dtype=np.float32),
            POLYLINE_COLOUR,
            thickness=0.002,
            visible=False,
        )
        self.markers = scene.add_point_cloud(
            f"{ROOT}/waypoints",
            np.zeros((1, 3), dtype=np.float32),
            colors=WAYPOINT_COLOUR,
            point_size=0.008,
            point_shape="circle",
            visible=False,
        )
        self._place_frame()

    def _place_frame(self) -> None:
        T = self.context.T_world_base
        self.frame.wxyz = wxyz_from_matrices(T[:3, :3])
        self.frame.position = T[:3, 3]

    def _notify(
        self, client: viser.ClientHandle | None, title: str, body: str, *, error: bool = False
    ) -> None:
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            c.add_notification(title, body, color="red" if error else None, auto_close_seconds=8.0)

    # Waypoints.
    def set_draw_mode(self, on: bool) -> None:
        """While on, clicks in the scene add waypoints (orbiting and the drag gizmos are off
        meanwhile)."""
        self.click_mode.set(on)

    def click_point(self, ray_origin: ArrayLike, ray_direction: ArrayLike) -> NDArray | None:
        """Where a click ray (world frame) meets the plane at the waypoint height (base frame,
        m); None if it runs parallel to it or away from it."""
        T = self.context.T_world_base
        R, t = T[:3, :3], T[:3, 3]
        origin = R.T @ (np.asarray(ray_origin, dtype=float) - t)
        direction = R.T @ np.asarray(ray_direction, dtype=float)
        h = float(self.height.value) * 1e-3
        if abs(direction[2]) < 1e-9:
            return None
        s = (h - origin[2]) / direction[2]
        return None if s <= 0.0 else origin + s * direction

    def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        point = self.click_point(event.ray_origin, event.ray_direction)
        if point is None:
            self._notify(event.client, "Missed the plane", "Click below the horizon.")
            return
        self.add_waypoint(point)

    def add_waypoint(self, point: ArrayLike) -> None:
        """Append a waypoint (3,) (base frame, m)."""
        p = np.asarray(point, dtype=float).reshape(3)
        with self._lock:
            self.base_stage = None
            self.set_waypoints([*self.waypoints, p], keep_stage=True)

    def _remove_last(self) -> None:
        with self._lock:
            self.set_waypoints(self.waypoints[:-1], keep_stage=True)

    def set_waypoints(self, points: ArrayLike, *, keep_stage: bool = False) -> None:
        """Replace the centreline (k, 3) (base frame, m); the fit and growth are cleared."""
        P = np.asarray(points, dtype=float).reshape(-1, 3)
        with self._lock:
            self.waypoints = [p.copy() for p in P]
            if not keep_stage:
                self.base_stage = None
            self._clear_fit()
            self._draw_waypoints(rebuild_handles=True)
        self.fit_table.content = (
            f"{len(P)} waypoints: press **Fit arcs**." if len(P) else "No waypoints yet."
        )

    def move_waypoint(self, index: int, point: ArrayLike) -> None:
        """Move waypoint ``index`` to ``point`` (base frame, m), as dragging its gizmo does."""
        with self._lock:
            self.waypoints[index] = np.asarray(point, dtype=float).reshape(3)
            self._clear_fit()
            self._draw_waypoints(rebuild_handles=False)
        self.fit_table.content = "Waypoint moved: press **Fit arcs**."

    def _draw_waypoints(self, *, rebuild_handles: bool) -> None:
        self._place_frame()
        P = np.array(self.waypoints).reshape(-1, 3)
        with self.server.atomic():
            line = np.vstack([np.zeros((1, 3)), P])
            self.polyline.visible = len(P) > 0
            if len(P):
                self.polyline.points = _segments(line)
                self.markers.points = P.astype(np.float32)
            self.markers.visible = len(P) > 0
            if rebuild_handles:
                for handle in self._handles:
                    handle.remove()
                self._handles = []
                if len(P) <= MAX_HANDLES:
                    for i, p in enumerate(P):
                        self._handles.append(self._add_handle(i, p))
            else:
                for handle, p in zip(self._handles, P, strict=False):
                    if not np.allclose(handle.position, p):
                        handle.position = p

    def _add_handle(self, index: int, p: NDArray[np.float64]) -> viser.TransformControlsHandle:
        handle = self.server.scene.add_transform_controls(
            f"{ROOT}/handles/w{index}",
            scale=0.03,
            disable_rotations=True,
            position=tuple(p),
            visible=not self.click_mode.on,
        )

        @handle.on_update
        def _(event: viser.TransformControlsEvent) -> None:
            del event
            if index < len(self.waypoints):
                self.move_waypoint(index, np.asarray(handle.position, dtype=float))

        return handle

    def _on_upload(self, client: viser.ClientHandle | None) -> None:
        file = self.upload.value
        try:
            points = parse_polyline(file.name, file.content)
        except ValueError as exc:
            self._notify(client, "Cannot import this file", str(exc), error=True)
            return
        self.set_waypoints(points)
        self._notify(client, "Centreline imported", f"{len(points)} points from {file.name}.")

    def use_scene_path(self, name: str) -> None:
        """The path of scene file ``name`` as the centreline (sampled every 5 mm)."""
        scene = load_scene(name)
        if scene.path is None:
            return
        arcs = [
            {"length": S, "curvature": K, "direction": P} for S, K, P in scene.path.rows().tolist()
        ]
        self.set_waypoints(path_points(arcs))
        self.base_stage = scene.stage

    # Fit.
    def _clear_fit(self) -> None:
        self._stop_our_playback()
        self.fit_result = None
        self.plan = None
        self.playback = None
        for node in self._arc_nodes:
            node.remove()
        self._arc_nodes = []
        self.grow_button.disabled = True
        self.play_button.disabled = True
        self.pause_button.disabled = True

    def fit(self, *, client: viser.ClientHandle | None = None) -> CentrelineFit | None:
        """Fit the waypoints with arcs from the base; draw and tabulate them. None (and a
        notice) when the centreline cannot be fitted."""
        with self._lock:
            points = np.array(self.waypoints).reshape(-1, 3)
            stage = self.base_stage
        if not len(points):
            self._notify(client, "Nothing to fit", "Add waypoints first.", error=True)
            return None
        started = time.perf_counter()
        try:
            fit = centreline_fit(self.robot, points, base_stage=stage)
        except ValueError as exc:
            self.fit_table.content = f"**Cannot fit**: {exc}"
            self._notify(client, "Cannot fit", str(exc), error=True)
            return None
        elapsed = time.perf_counter() - started
        with self._lock:
            self._clear_fit()
            self.fit_result = fit
            self._draw_arcs(fit)
        self.fit_table.content = self._table(fit, elapsed)
        self.grow_button.disabled = not fit.within_limits
        return fit

    def _draw_arcs(self, fit: CentrelineFit) -> None:
        path = fit.path
        with self.server.atomic():
            for i in range(path.n_segments):
                a, b = path.boundaries[i], path.boundaries[i + 1]
                points = path.points_at(np.linspace(a, b, 40))
                self._arc_nodes.append(
                    self.server.scene.add_line_segments(
                        f"{ROOT}/arcs/a{i}",
                        _segments(points),
                        ARC_COLOURS[i % len(ARC_COLOURS)],
                        thickness=0.006,
                    )
                )

    @staticmethod
    def _table(fit: CentrelineFit, elapsed: float) -> str:
        rows = [
            "| Arc | S (mm) | K (1/m) | Φ (°) | module max K | ok |",
            "|---|---|---|---|---|---|",
        ]
        path = fit.path
        for i, (S, K, P) in enumerate(path.rows().tolist()):
            check = fit.checks[i]
            rows.append(
                f"| {i + 1} | {S * 1e3:.1f} | {K:.2f} | {np.degrees(P):.1f} | "
                f"{check.curvature_limit:.2f} | {'yes' if check.within_limits else '**no**'} |"
            )
        verdict = (
            "**within limits**"
            if fit.within_limits
            else "**not within limits**: " + "; ".join(fit.reasons)
        )
        return (
            "\n".join(rows) + f"\n\n**max error** {fit.fit.max_error * 1e3:.2f} mm · **RMS** "
            f"{fit.fit.rms_error * 1e3:.2f} mm · length {path.total_length * 1e3:.0f} mm · "
            f"{elapsed * 1e3:.0f} ms\n\n{verdict}"
        )

    # Growth.
    def start_grow(self) -> threading.Thread | None:
        """Grow along the fitted arcs in a worker thread; None if one runs or nothing is fitted."""
        with self._lock:
            if self._worker is not None and self._worker.is_alive():
                return None
            if self.fit_result is None:
                return None
            method: GrowMethod = self.method_dropdown.value  # pyright: ignore[reportAssignmentType]
            request = GrowRequest(
                points=np.array(self.waypoints).tolist(),
                base_stage=self.base_stage,
                method=method,
                bounds=self.bounds_dropdown.value,  # pyright: ignore[reportArgumentType]
                steps=GROWTH_STEPS,
                points_per_module=POINTS_PER_MODULE,
                backbones=True,
            )
            worker = threading.Thread(
                target=self._grow, args=(request,), name="centreline-grow", daemon=True
            )
            self._worker = worker
        self.grow_button.disabled = True
        self.readout.content = f"Growing along the curve ({method}) …"
        worker.start()
        return worker

    def _grow(self, request: GrowRequest) -> None:
        started = time.perf_counter()
        try:
            result = run_grow(self.robot, request)
            plan = plan_from_result(
                result, scene="centreline", method=request.method, status="grown"
            )
            with self._lock:
                if self.fit_result is None:
                    return  # the waypoints changed meanwhile
                self.plan = plan
                self.playback = None
            self.play_button.disabled = False
            self.pause_button.disabled = False
            self.readout.content = (
                f"**Grown** · {request.method} · {request.bounds} bounds · "
                f"{plan.steps} steps · {time.perf_counter() - started:.1f} s · "
                f"max tip err {plan.tip_errors.max() * 1e3:.2f} mm · final tip err "
                f"{plan.tip_errors[-1] * 1e3:.2f} mm: press **Play curve growth**."
            )
        except ValueError as exc:
            self.readout.content = f"**Cannot grow**: {exc}"
        except Exception as exc:  # keep serving: a failed growth must not break the studio
            _log.exception("centreline growth failed")
            self.readout.content = f"**Growth failed**: {exc}"
        finally:
            self.grow_button.disabled = self.fit_result is None

    def restore_plan(self, plan: GrowPlan, *, refusal: str = "") -> None:
        """Show a kept growth along the fitted curve; Play stays off with ``refusal`` (why,
        e.g. it collides with the scene) shown if not ""."""
        with self._lock:
            if self.fit_result is None:
                return
            self.plan, self.playback = plan, None
        self.play_button.disabled = self.pause_button.disabled = bool(refusal)
        self.readout.content = (
            f"**Kept growth not playable**: {refusal}. Grow again."
            if refusal
            else f"**Kept growth** from the last session · {plan.method} · {plan.steps} steps · "
            f"final tip err {plan.tip_errors[-1] * 1e3:.2f} mm: press **Play curve growth**."
        )

    def export(self, kind: GrowthFormat) -> str | None:
        """The growth as ``POST /grow`` answers it with ``format`` "csv" or "json" (None: no
        growth)."""
        plan = self.plan
        return None if plan is None else growth_export(plan.result, kind)

    def _download(self, client: viser.ClientHandle | None, kind: GrowthFormat) -> None:
        plan = self.plan
        name = "" if plan is None else f"curve_growth_{plan.method}.{kind}"
        send_export(client, name, self.export(kind), missing="Grow along the curve first.")

    # Playback.
    def _active_playback(self) -> PlaybackHandle | None:
        playback = self.playback
        return playback if playback is not None and playback.current else None

    def play(self) -> PlaybackHandle | None:
        """Play the growth from the measured arm (lead-in to the compressed start first);
        resume it if paused; while it plays, nothing (the readout says so).

        Raises:
            MotionRefused: the e-stop is active; nothing starts.
        """
        plan = self.plan
        if plan is None:
            return None
        handle = self._active_playback()
        if handle is not None and handle.phase == "playing":
            self._notify(None, "Already playing", f"{handle.name} is already playing.")
            return handle
        if handle is not None and handle.phase == "paused" and handle.drives:
            self.controller.resume_playback(handle)
            return handle
        max_speed = self.robot.actuation.max_tendon_speed
        samples, _ = plan.timeline(max_speed)
        measured = self.controller.measured_tendons()
        start = lead_in(measured, samples[0], max_tendon_speed=max_speed, dt=SAMPLE_DT)
        self._lead_in_samples = len(start)
        handle = self.controller.play(
            np.concatenate([start, samples]),
            dt=SAMPLE_DT,
            name=f"curve ({plan.method})",
            owner=OWNER,
        )
        with self._lock:
            self.playback = handle
        return handle

    def pause(self) -> None:
        """Hold the growth."""
        handle = self._active_playback()
        if handle is not None:
            handle.pause()

    def _stop_our_playback(self) -> None:
        handle = self._active_playback()
        if handle is not None:
            self.controller.stop_playback(handle)

    def measured_tip(self) -> NDArray[np.float64]:
        """The measured arm's tip (base frame, m)."""
        return forward_kinematics(self.robot, self.controller.measured_tendons())[:3, 3]

    def _on_frame(self, frame: ControlFrame) -> None:
        plan, playback = self.plan, self.playback
        if plan is None or playback is None or not self.waypoints:
            return
        now = time.monotonic()
        if now - self._last_readout < READOUT_PERIOD:
            return
        self._last_readout = now
        try:
            measured = np.clip(frame.measured, self.robot.tendon_lower, self.robot.tendon_upper)
            tip = forward_kinematics(self.robot, measured)[:3, 3]
            distance = float(np.linalg.norm(tip - self.waypoints[-1]))
            status, state = playback.status(), playback.phase
            phase = (
                f"{state}: {playback.note}"
                if state in ("stopped", "paused") and playback.note
                else "moving to the start"
                if status.step < self._lead_in_samples
                else ("done" if status.finished else "growing")
            )
            fit = self.fit_result
            error = "" if fit is None else f" (fit max err {fit.fit.max_error * 1e3:.2f} mm)"
            self.readout.content = (
                f"**{phase}** · measured tip to the last waypoint **{distance * 1e3:.1f} mm**"
                f"{error} · growth final tip err {plan.tip_errors[-1] * 1e3:.2f} mm"
            )
        except Exception:  # never break the control loop over a readout
            _log.exception("centreline readout failed")


def add_centreline_panel(context: StudioContext) -> CentrelinePanel:
    """Add the "Grow along a curve" folder and its scene nodes to the studio."""
    return CentrelinePanel(context)
