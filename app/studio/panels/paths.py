"""The "LED paths" folder: strokes from text, SVG, clicks or the /draw page; plan; play with the
LED; the long-exposure trail; exports.

Strokes live in the robot base frame on the drawing plane (m). Planning runs
:func:`core.paths.led_plan.plan_led_path` (whole-trajectory smooth IK); a plan with out-of-reach
parts is refused before anything is sent. Playing hands an :class:`app.paths.playback.LedPlayback`
to the controller (the control loop switches the device's LED in the command stream); the
panel keeps its handle, so Play resumes or leaves alone its own drawing, and the readout says
when another playback or the gizmo took over. The trail records the *measured* tip (FK of the
device's reported tendons) while the device reports the LED on.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import logging
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import viser
import viser.transforms as vtf
from numpy.typing import ArrayLike, NDArray

from app.devices.motion_refused import MotionRefused
from app.live.control_loop import ControlFrame
from app.live.playback_handle import PlaybackHandle
from app.paths.canvas_plane import canvas_plane
from app.paths.drawing_canvas import DrawingCanvas, metres, scene_canvas
from app.paths.exports import plan_to_csv, plan_to_json
from app.paths.plan_refused import PlanRefused
from app.paths.playback import LedPlayback
from app.paths.reach_map import ReachMapBin, reach_map_bins
from app.paths.regions import stored_reachable_region
from app.paths.svg_strokes import svg_strokes
from app.paths.text_strokes import DEFAULT_FONT, TEXT_FONTS, TEXT_PRESETS, text_strokes
from app.scenes.scene import Scene
from app.studio.context import StudioContext
from app.studio.counted import counted
from app.studio.downloads import send_download
from app.studio.led_trail import LedTrail
from app.studio.number_field import NumberField
from app.studio.scene_click_mode import SceneClickMode
from app.studio.scene_obstacles import SceneObstacles
from app.workspace.colours import scale_colours
from core.errors import InvalidInput
from core.kinematics import forward_kinematics
from core.paths import (
    DrawingPlane,
    LedPathPlan,
    ReachableRegion,
    default_drawing_plane,
    distances_to_strokes,
    plan_led_path,
)

_log = logging.getLogger(__name__)

PLANE_COLOUR = (120, 170, 230)
PLANE_OPACITY = 0.12
STROKE_COLOUR = (40, 50, 70)
STROKE_THICKNESS = 0.0012
OUT_OF_REACH_COLOUR = (230, 30, 30)
PLANE_HALF_SIZE = 0.45
"""Half-size of the drawn plane as a fraction of the arm's full length."""
CAMERA_FOV = np.radians(45.0)
"""Vertical field of view of the camera-side view and render (rad)."""
STROKE_EXPORT_FADE = 0.7
"""How far toward white the strokes are drawn behind an exported trail (0 = as shown)."""
TRAIL_EXPORT_HIDDEN = (
    "/robot/actual",
    "/robot/planned",
    "/robot/base",
    "/target",
    "/gravity",
    "/ground",
    "/scene",
    "/grow",
    "/robot/led/plane",
    "/robot/led/plane_label",
    "/robot/led/reachable_rectangle",
    "/robot/led/reach_map",
)
"""Nodes an exported trail hides if viser's node table cannot be read."""
PLANE_LABEL_NODE = "/robot/led/plane_label"
"""Scene node of the drawing plane's label: its name and size, above its top-left corner."""
PLANE_LABEL_LIFT = 0.01
"""How far above the plane's top edge its label sits (m)."""
REACH_MAP_NODE = "/robot/led/reach_map"
"""Scene node of the reach heat map on the drawing plane."""
REACH_MAP_DEPTH = 0.002
"""How far behind the plane (along -normal) the heat map lies (m): behind the strokes and the
trail as the camera facing the LED sees them; from the arm's side they show through it."""
REACH_MAP_OPACITY = 0.6
RENDER_SIZE = (720, 960)
"""Largest (height, width) of the exported trail PNG (px); at most the browser's view."""
OWNER = "LED paths"
"""This panel's name, as other panels' readouts name it when it takes over."""


def look_at_wxyz(
    position: NDArray[np.float64], target: NDArray[np.float64], up: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Camera orientation (w, x, y, z) in the OpenCV convention (x right, y down, z forward)."""
    z = target - position
    z /= np.linalg.norm(z)
    y = -(up - (up @ z) * z)
    y /= np.linalg.norm(y)
    R = np.column_stack([np.cross(y, z), y, z])
    return np.asarray(vtf.SO3.from_matrix(R).wxyz, dtype=np.float64)


class PathsPanel:
    """The LED-paths GUI folder and its scene nodes.

    Args:
        context: The studio's shared state (server, controller, base pose).
        plane: The drawing plane; default :func:`core.paths.drawing_plane.default_drawing_plane`.
    """

    def __init__(self, context: StudioContext, *, plane: DrawingPlane | None = None) -> None:
        self.context = context
        self.server = context.server
        self.controller = context.controller
        self.robot = context.robot
        self.plane = plane or default_drawing_plane(self.robot)
        h = PLANE_HALF_SIZE * self.robot.max_reach
        self.half_size: tuple[float, float] = (h, h)
        """Half-extents (u, v) (m) of the drawn plane around its origin (a canvas: its size)."""
        self.canvas_scene: str | None = None
        """The scene whose canvas the plane is; None for the plane in front of the arm."""
        self._lock = threading.RLock()
        self._region_lock = threading.Lock()
        self._strokes: tuple[NDArray[np.float64], ...] = ()
        self._source = ""
        self._text_revision = 0
        self._waypoints: list[list[NDArray[np.float64]]] = []
        self._plan: LedPathPlan | None = None
        self._plan_strokes: tuple[NDArray[np.float64], ...] = ()
        self._plan_refusal = ""  # why a kept plan may not be played ("" if it may)
        self.handle: PlaybackHandle | None = None
        """The drawing's playback (the latest played)."""
        self._stopped: PlaybackHandle | None = None  # the playback Stop LED path ended
        self._handle_plan: LedPathPlan | None = None  # the plan it plays
        self._recorder: Any = None  # viser's StateSerializer while a run is recorded
        self._record_time: float | None = None
        self._recording: bytes | None = None
        self._last_readout = -np.inf
        self._build_gui()
        self._build_scene()
        self._publish_settings()
        self.controller.add_frame_listener(self._on_frame)

    # Scene.
    def _build_scene(self) -> None:
        self._draw_plane()
        self.trail = LedTrail(self.server, "/robot/led/trail", toward_camera=self.plane.normal)
        self._strokes_node: viser.LineSegmentsHandle | None = None
        self._waypoint_node: viser.PointCloudHandle | None = None
        self._out_of_reach_node: viser.PointCloudHandle | None = None
        self._rectangle_node: viser.LineSegmentsHandle | None = None
        self._reach_map_node: viser.FrameHandle | None = None
        self._reach_map_thread: threading.Thread | None = None
        self.reach_map_bins: tuple[ReachMapBin, ...] = ()
        """The heat map's squares as drawn, by margin bin (see :attr:`reach_map`)."""

    def _draw_plane(self) -> None:
        hu, hv = self.half_size
        corners = self.plane.from_plane(np.array([[-hu, -hv], [hu, -hv], [hu, hv], [-hu, hv]]))
        shown = self.work_open
        self.plane_node = self.server.scene.add_mesh_simple(
            "/robot/led/plane",
            corners,
            np.array([[0, 1, 2], [0, 2, 3]]),
            color=PLANE_COLOUR,
            opacity=PLANE_OPACITY,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
            visible=shown,
        )
        # Above the top-left corner (seen from the arm), the text ending there: running the
        # other way, over the plane, it would reach under the GUI panel in the studio's views.
        corner = corners[3] + PLANE_LABEL_LIFT * self.plane.up
        self.plane_label = self.server.scene.add_label(
            PLANE_LABEL_NODE,
            self.plane_label_text,
            position=tuple(corner),
            anchor="bottom-right",
            visible=shown,
        )

    @property
    def plane_label_text(self) -> str:
        """The drawing plane's label in the 3D view, e.g. "LED canvas 0.30 × 0.30 m"."""
        canvas = self.canvas
        if canvas is not None:
            return canvas.label
        hu, hv = self.half_size
        return f"LED drawing plane {metres(2 * hu, 2 * hv)}"

    @property
    def canvas(self) -> DrawingCanvas | None:
        """The scene's canvas the panel draws on, or None on the plane in front of the arm."""
        if self.canvas_scene is None:
            return None
        return scene_canvas(self.plane, self.half_size, scene=self.canvas_scene)

    @property
    def work_open(self) -> bool:
        """Whether LED work is under way: strokes shown, draw mode on, or a drawing playing
        or paused. The plane, its label and its reach heat map show only meanwhile."""
        handle = self.handle
        playing = handle is not None and handle.phase in ("playing", "paused")
        return bool(self._strokes) or bool(self.draw_mode.value) or playing

    def _show_work(self) -> None:
        """Show the plane, its label and the reach overlays while LED work is open."""
        shown = self.work_open
        with self.server.atomic():
            for node in (self.plane_node, self.plane_label, self._rectangle_node):
                if node is not None and node.visible != shown:
                    node.visible = shown
            if self._reach_map_node is not None:
                self._reach_map_node.visible = shown and bool(self.show_reach.value)

    def set_plane(
        self,
        plane: DrawingPlane,
        *,
        half_size: tuple[float, float],
        canvas_scene: str | None = None,
    ) -> None:
        """Draw on ``plane`` (base frame) from now on, within ``half_size`` (u, v) (m) of its
        origin (the canvas of scene ``canvas_scene``, if given): strokes, plan and trail of the
        old plane are dropped."""
        with self._lock:
            self.plane = plane
            self.half_size = (float(half_size[0]), float(half_size[1]))
            self.canvas_scene = canvas_scene
            with self.server.atomic():
                self._draw_plane()  # replaces the node of the same name
                if self._rectangle_node is not None:
                    self._rectangle_node.remove()
                    self._rectangle_node = None
                shown = self._reach_map_node is not None
                if self._reach_map_node is not None:
                    self._reach_map_node.remove()
                    self._reach_map_node = None
            self.trail.set_toward_camera(plane.normal)
            self._waypoints = []
            self.set_strokes((), source="a new drawing plane")
        self._publish_settings()
        if shown:  # the new plane's heat map, as the old one was shown
            self._on_show_reach()

    def use_scene(self, scene: Scene | None, T_world_base: NDArray[np.float64]) -> None:
        """Draw on ``scene``'s canvas (its drawing plane) if it has one, else on the default
        plane in front of the arm; ``T_world_base`` (4, 4) is where the scene mounts the arm."""
        canvas = scene.canvas if scene is not None else None
        if scene is None or canvas is None:
            plane = default_drawing_plane(self.robot)
            h = PLANE_HALF_SIZE * self.robot.max_reach
            half, name = (h, h), None
        else:
            plane = canvas_plane(canvas, T_world_base)
            half = (0.5 * float(canvas["size"][0]), 0.5 * float(canvas["size"][1]))
            name = scene.name
        if plane.key() != self.plane.key() or half != self.half_size:
            self.set_plane(plane, half_size=half, canvas_scene=name)
        elif name != self.canvas_scene:  # another scene with the same canvas: its name
            self.canvas_scene = name
            self.plane_label.text = self.plane_label_text
            self._publish_settings()

    def _publish_settings(self) -> None:
        """Tell the controller what Plan uses now and which canvas the panel draws on (the
        REST state and ``GET /drawings/canvas`` show them to /draw)."""
        canvas = self.canvas
        self.controller.led_drawing = {
            "tip_speed": self.tip_speed.value * 1e-3,
            "plane": {
                "origin": self.plane.origin.tolist(),
                "normal": self.plane.normal.tolist(),
                "up": self.plane.up.tolist(),
            },
            "canvas": None if canvas is None else canvas.to_dict(),
        }

    def _draw_strokes(self) -> None:
        scene = self.server.scene
        behind = -0.001 * self.plane.normal  # behind the trail as seen from the camera side
        segments = [np.stack([s[:-1], s[1:]], axis=1) for s in self._strokes if len(s) > 1]
        dots = [s for s in self._strokes if len(s) == 1]
        with self.server.atomic():
            if self._strokes_node is not None:
                self._strokes_node.remove()
                self._strokes_node = None
            if self._waypoint_node is not None:
                self._waypoint_node.remove()
                self._waypoint_node = None
            if segments:
                self._strokes_node = scene.add_line_segments(
                    "/robot/led/strokes",
                    np.concatenate(segments) + behind,
                    STROKE_COLOUR,
                    thickness=STROKE_THICKNESS,
                )
            if dots or self._source == "clicks":
                points = np.concatenate(list(self._strokes)) if self._strokes else np.zeros((0, 3))
                self._waypoint_node = scene.add_point_cloud(
                    "/robot/led/waypoints",
                    points + behind,
                    STROKE_COLOUR,
                    point_size=0.004,
                    point_shape="circle",
                )

    def _draw_out_of_reach(self, positions: NDArray[np.float64]) -> None:
        with self.server.atomic():
            if self._out_of_reach_node is not None:
                self._out_of_reach_node.remove()
                self._out_of_reach_node = None
            if len(positions):
                self._out_of_reach_node = self.server.scene.add_point_cloud(
                    "/robot/led/out_of_reach",
                    positions,
                    OUT_OF_REACH_COLOUR,
                    point_size=0.005,
                    point_shape="circle",
                )

    def _draw_region(self, region: ReachableRegion) -> None:
        if self._reach_map_node is None:
            self._draw_reach_map(region)
        if self._rectangle_node is not None:
            return
        u0, u1, v0, v1 = region.rectangle
        c = region.plane.from_plane(np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]]))
        self._rectangle_node = self.server.scene.add_line_segments(
            "/robot/led/reachable_rectangle",
            np.stack([c, np.roll(c, -1, axis=0)], axis=1),
            PLANE_COLOUR,
            thickness=0.001,
            visible=self.work_open,
        )

    def _draw_reach_map(self, region: ReachableRegion) -> None:
        """The reachable grid points as translucent squares behind the strokes, coloured by
        how far each is from the edge of reach (dark: at the edge; bright: deep inside)."""
        bins = reach_map_bins(region, depth=REACH_MAP_DEPTH)
        if not bins:
            self.reach_readout.content = "Reach heat map: nothing on this plane is reachable."
            return
        scene = self.server.scene
        with self.server.atomic():
            frame = scene.add_frame(
                REACH_MAP_NODE,
                show_axes=False,
                visible=bool(self.show_reach.value) and self.work_open,
            )
            for k, part in enumerate(bins):
                (r, g, b), *_ = scale_colours([part.level], low=0.0, high=1.0).tolist()
                scene.add_mesh_simple(
                    f"{REACH_MAP_NODE}/bin_{k}",
                    part.vertices,
                    part.faces,
                    color=(r, g, b),
                    opacity=REACH_MAP_OPACITY,
                    side="double",
                    cast_shadow=False,
                    receive_shadow=False,
                )
        self._reach_map_node = frame
        self.reach_map_bins = bins
        spacing, deepest = region.spacing * 1e3, bins[-1].margin[1] * 1e3
        self.reach_readout.content = (
            f"Reach heat map: {counted(int(region.reachable.sum()), 'reachable point')} of the "
            "plane "
            f"({spacing:.0f} mm grid, LED along the normal); colour = distance to the edge of "
            f"reach, dark {spacing:.0f} mm to bright {deepest:.0f} mm."
        )

    @property
    def reach_map(self) -> viser.FrameHandle | None:
        """The drawn reach heat map's node (its bins' meshes are its children), or None
        before the region is known."""
        return self._reach_map_node

    def show_reach_map(self) -> threading.Thread | None:
        """Compute the plane's reachable region on a worker thread (if not yet shown) and draw
        its heat map; returns the thread, or None when there is nothing to do."""
        with self._region_lock:
            if self._reach_map_node is not None or (
                self._reach_map_thread is not None and self._reach_map_thread.is_alive()
            ):
                return None

            def compute() -> None:
                try:
                    plane = None
                    while plane is not self.plane:  # again if the plane changed meanwhile
                        plane = self.plane
                        self.region()
                except Exception:  # shown, not raised: a GUI thread has no caller
                    _log.exception("the drawing plane's reachable region failed")
                    self.reach_readout.content = "Reach heat map: the region failed."

            worker = threading.Thread(target=compute, name="led-reach-map", daemon=True)
            self._reach_map_thread = worker
        worker.start()
        return worker

    def _on_draw_mode(self) -> None:
        self._show_work()
        if self.draw_mode.value:
            self._on_show_reach()

    def _on_show_reach(self) -> None:
        if self._reach_map_node is not None:
            self._reach_map_node.visible = bool(self.show_reach.value) and self.work_open
        elif self.show_reach.value:
            self.show_reach_map()

    # GUI.
    def _build_gui(self) -> None:
        gui = self.server.gui
        with gui.add_folder("LED paths", expand_by_default=False):
            gui.add_markdown(
                "Type text, upload an SVG, click waypoints on the plane or draw on **/draw**; "
                "then **Plan** and **Play**."
            )
            self.text = gui.add_text(
                "Text to draw",
                initial_value="",
                hint="Typed text becomes single-stroke letters on the drawing plane.",
            )
            self.font = gui.add_dropdown("Font", TEXT_FONTS, initial_value=DEFAULT_FONT)
            self.height = NumberField(
                gui,
                "Text height (mm)",
                name="Text height",
                unit="mm",
                initial_value=0.0,
                min=0.0,
                max=300.0,
                hint="Cap height; 0 fits the text into the reachable region.",
            )
            self.preset = gui.add_button("WPI preset", icon=viser.Icon.LETTER_CASE)
            self.svg = gui.add_upload_button(
                "Upload SVG", icon=viser.Icon.UPLOAD, mime_type="image/svg+xml,.svg"
            )
            self.draw_mode = gui.add_checkbox("Draw mode (click the plane)", initial_value=False)
            self.show_reach = gui.add_checkbox(
                "Reach heat map",
                initial_value=True,
                hint="Where on the plane the LED reaches, by distance to the edge of reach.",
            )
            self.reach_readout = gui.add_markdown("")
            self.new_stroke = gui.add_button("New stroke", icon=viser.Icon.PLUS)
            self.clear_strokes = gui.add_button("Clear strokes", icon=viser.Icon.ERASER)
            self.tip_speed = NumberField(
                gui,
                "Tip speed (mm/s)",
                name="Tip speed",
                unit="mm/s",
                initial_value=20.0,
                min=1.0,
                max=100.0,
            )
            self.plan_button = gui.add_button("Plan LED path", icon=viser.Icon.ROUTE)
            self.plan_readout = gui.add_markdown("No strokes yet.")
            self.play_button = gui.add_button(
                "Play LED path", icon=viser.Icon.PLAYER_PLAY, disabled=True
            )
            self.pause_button = gui.add_button("Pause LED path", icon=viser.Icon.PLAYER_PAUSE)
            self.stop_button = gui.add_button("Stop LED path", icon=viser.Icon.PLAYER_STOP)
            self.speed = gui.add_slider(
                "Drawing speed",
                min=0.25,
                max=8.0,
                step=0.25,
                initial_value=1.0,
                hint="Applied when a drawing starts; the tendon speed limit always holds.",
            )
            self.run_readout = gui.add_markdown("")
            self.show_trail = gui.add_checkbox("Show trail", initial_value=True)
            self.clear_trail_button = gui.add_button("Clear trail", icon=viser.Icon.TRASH)
            self.camera_view = gui.add_button("Camera-side view", icon=viser.Icon.CAMERA)
            with gui.add_folder("Export", expand_by_default=False):
                self.export_png = gui.add_button("Trail PNG", icon=viser.Icon.PHOTO)
                self.export_csv = gui.add_button("Commands CSV", icon=viser.Icon.FILE_SPREADSHEET)
                self.export_json = gui.add_button("Commands JSON", icon=viser.Icon.JSON)
                self.export_viser = gui.add_button("Recording (.viser)", icon=viser.Icon.MOVIE)

        self.text.on_update(lambda event: self._on_text_changed(event.client))
        self.font.on_update(lambda event: self._on_text_option_changed(event.client))
        self.height.on_update(lambda _: self._on_text_option_changed(None))
        self.preset.on_click(lambda event: self._on_preset(event.client))
        self.svg.on_upload(lambda event: self._on_svg(event.client))
        # The teleop gizmo is drawn over everything: hidden, it cannot catch the clicks meant
        # for the plane (it sits on the plane once a drawing has ended).
        self.tip_speed.on_update(lambda _: self._publish_settings())
        self.click_mode = SceneClickMode(
            self.server, on_click=self._on_scene_click, checkbox=self.draw_mode
        )
        self.new_stroke.on_click(lambda _: self.start_new_stroke())
        # The heat map appears with the first LED-path work (text, SVG, plan: they sample the
        # region; draw mode: here), not over the teleop view of a user who never draws.
        self.show_reach.on_update(lambda _: self._on_show_reach())
        self.draw_mode.on_update(lambda _: self._on_draw_mode())
        self.clear_strokes.on_click(lambda _: self.set_strokes((), source=""))

        @self.plan_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.plan(client=event.client)

        @self.play_button.on_click
        def _(event: viser.GuiEvent) -> None:
            self.play(client=event.client)

        self.pause_button.on_click(lambda _: self.pause())
        self.stop_button.on_click(lambda _: self.stop())
        self.show_trail.on_update(lambda _: self.trail.set_visible(self.show_trail.value))
        self.clear_trail_button.on_click(lambda _: self.trail.clear())
        self.camera_view.on_click(lambda event: self._camera_side_view(event.client))
        self.export_png.on_click(lambda event: self._download_png(event.client))
        self.export_csv.on_click(lambda event: self._download_plan(event.client, "csv"))
        self.export_json.on_click(lambda event: self._download_plan(event.client, "json"))
        self.export_viser.on_click(lambda event: self._download_recording(event.client))

    def _notify(
        self, client: viser.ClientHandle | None, title: str, body: str, *, error: bool = False
    ) -> None:
        clients = [client] if client is not None else list(self.server.get_clients().values())
        for c in clients:
            c.add_notification(title, body, color="red" if error else None, auto_close_seconds=8.0)

    # Strokes.
    @property
    def strokes(self) -> tuple[NDArray[np.float64], ...]:
        """The current strokes (K_i, 3) (base frame, m)."""
        return self._strokes

    @property
    def source(self) -> str:
        """Where the strokes came from ("clicks", 'text "WPI"', "SVG", ...; "" for none)."""
        return self._source

    def restore_drawing(
        self,
        strokes: Sequence[ArrayLike],
        *,
        source: str,
        plan: LedPathPlan | None = None,
        refusal: str = "",
    ) -> None:
        """Show kept ``strokes`` (K_i, 3) (base frame, m) and their ``plan``; Play stays off
        with ``refusal`` (why, e.g. the plan collides with the scene) shown if not "".
        Clicked strokes (``source`` "clicks") take further waypoints."""
        with self._lock:
            self.set_strokes(strokes, source=source)
            if source == "clicks":
                self._waypoints = [list(np.asarray(s, dtype=float)) for s in self._strokes]
            if plan is None:
                return
            self._plan, self._plan_strokes, self._plan_refusal = plan, self._strokes, refusal
            self.play_button.disabled = bool(refusal) or not plan.reachable
            self._draw_out_of_reach(plan.out_of_reach_positions)
            summary = self._plan_summary(plan)
            self.plan_readout.content = (
                f"{summary}\n\n**Kept plan not playable**: {refusal}. Plan again."
                if refusal
                else f"{summary}\n\n(kept from the last session)"
            )

    def region(self) -> ReachableRegion:
        """The drawing plane's reachable region (sampled once per machine), its rectangle
        kept inside the drawn plane (a scene's canvas)."""
        with self._region_lock:
            plane, (hu, hv) = self.plane, self.half_size
            region = stored_reachable_region(self.robot, plane)
        on_plane = (np.abs(region.u) <= hu)[None, :] & (np.abs(region.v) <= hv)[:, None]
        if not on_plane.all():  # a canvas smaller than the sampled grid: only its part counts
            region = dataclasses.replace(region, reachable=region.reachable & on_plane)
            region = dataclasses.replace(region, rectangle=region.best_rectangle())
        if plane is self.plane:
            self._draw_region(region)
        return region

    def set_strokes(self, strokes: Sequence[ArrayLike], *, source: str) -> None:
        """Show ``strokes`` (K_i, 3) (base frame, m) as the drawing to plan; drops any plan."""
        checked = tuple(np.asarray(s, dtype=float).reshape(-1, 3) for s in strokes)
        with self._lock:
            self._strokes, self._source = checked, source
            if source != "clicks":
                self._waypoints = []
            self._plan, self._plan_refusal = None, ""
            self.play_button.disabled = True
            self._draw_strokes()
            self._draw_out_of_reach(np.zeros((0, 3)))
            self._show_work()
            points = sum(len(s) for s in checked)
            self.plan_readout.content = (
                f"**{counted(len(checked), 'stroke')}** ({counted(points, 'point')}) from "
                f"{source} — press **Plan**."
                if checked
                else "No strokes yet."
            )

    def show_drawing(self, strokes: Sequence[ArrayLike]) -> None:
        """Show strokes from the /draw page at once (the API's drawing desk)."""
        self.set_strokes(strokes, source="the drawing page")
        self._notify(
            None, "New drawing", f"{counted(len(strokes), 'stroke')} from the drawing page."
        )

    def set_text(self, text: str, *, client: viser.ClientHandle | None = None) -> bool:
        """Strokes of ``text`` in the chosen font and height; False (and a notice) if bad."""
        with self._lock:
            self._text_revision += 1
            revision = self._text_revision
        if not text.strip():
            with self._lock:
                if revision == self._text_revision and self._source.startswith("text"):
                    self.set_strokes((), source="")  # the text is gone: so is its drawing
            return False
        height = self.height.value * 1e-3 or None
        try:
            strokes = text_strokes(text, self.region(), height=height, font=self.font.value)
        except ValueError as exc:
            with self._lock:
                if revision != self._text_revision:  # a newer edit won
                    return False
                if self._source.startswith("text") or not self._strokes:
                    # The previous text's strokes and plan would pass for this text's: gone.
                    self.set_strokes((), source="")
                    kept = "No strokes."
                else:  # an SVG or clicked drawing is kept, and said to be
                    kept = f"The strokes shown are still from {self._source}."
                self.plan_readout.content = f"**Cannot draw this text**: {exc}. {kept}"
            self._notify(client, "Cannot draw this text", str(exc), error=True)
            return False
        with self._lock:
            if revision != self._text_revision:  # a newer edit won
                return False
            self.set_strokes(strokes, source=f'text "{text}"')
        return True

    def _on_text_changed(self, client: viser.ClientHandle | None) -> None:
        self.set_text(self.text.value, client=client)

    def _on_text_option_changed(self, client: viser.ClientHandle | None) -> None:
        if self._source.startswith("text") or not self._strokes:  # keep SVG or clicked strokes
            self.set_text(self.text.value, client=client)

    def _on_preset(self, client: viser.ClientHandle | None) -> None:
        text = TEXT_PRESETS["WPI"]
        if self.text.value != text:
            self.text.value = text  # fires the text update
        else:
            self.set_text(text, client=client)

    def load_svg(self, data: bytes, *, client: viser.ClientHandle | None = None) -> bool:
        """Strokes of an SVG document fitted into the reachable region; False if malformed."""
        try:
            strokes = svg_strokes(data, self.region())
        except ValueError as exc:
            self._notify(client, "Cannot use this SVG", str(exc), error=True)
            return False
        self.set_strokes(strokes, source="SVG")
        return True

    def _on_svg(self, client: viser.ClientHandle | None) -> None:
        self.load_svg(self.svg.value.content, client=client)

    # Draw mode.
    def set_draw_mode(self, on: bool) -> None:
        """Clicks on the plane add waypoints while on (orbiting is off meanwhile)."""
        self.click_mode.set(on)

    def _on_scene_click(self, event: viser.SceneClickEvent) -> None:
        T = self.context.T_world_base
        R, t = T[:3, :3], T[:3, 3]
        origin = R.T @ (np.asarray(event.ray_origin) - t)
        direction = R.T @ np.asarray(event.ray_direction)
        point = self.plane.intersect_ray(origin, direction)
        if point is None or np.any(
            np.abs(self.plane.to_plane(point[None])[0]) > np.array(self.half_size)
        ):
            self._notify(event.client, "Missed the plane", "Click on the blue drawing plane.")
            return
        self.add_waypoint(point)

    def add_waypoint(self, point: ArrayLike) -> None:
        """Append a waypoint (3,) (base frame, m; projected onto the plane) to the last stroke."""
        p = np.asarray(point, dtype=float).reshape(3)
        p = p - float(self.plane.distance(p)[0]) * self.plane.normal
        with self._lock:
            if self._source != "clicks" or not self._waypoints:
                self._waypoints = [[]]
            self._waypoints[-1].append(p)
            strokes = [np.array(s) for s in self._waypoints if s]
            waypoints = self._waypoints
            self.set_strokes(strokes, source="clicks")
            self._waypoints = waypoints

    def start_new_stroke(self) -> None:
        """The next waypoint starts a new stroke."""
        with self._lock:
            if self._source == "clicks" and self._waypoints and self._waypoints[-1]:
                self._waypoints.append([])

    # Plan and play.
    @property
    def plan_result(self) -> LedPathPlan | None:
        """The latest plan, if any."""
        return self._plan

    def plan(self, *, client: viser.ClientHandle | None = None) -> LedPathPlan | None:
        """Plan the current strokes from the measured arm; None (and a notice) on bad input."""
        try:
            return self.plan_drawing(client=client)
        except PlanRefused:
            return None

    def plan_drawing(self, *, client: viser.ClientHandle | None = None) -> LedPathPlan:
        """Plan the current strokes from the measured arm, as **Plan** does (what the /draw
        page's Plan asks for): the plan becomes the panel's, and Play plays it if reachable.

        Raises:
            PlanRefused: nothing was planned (no strokes, a refused field, a plan that failed,
                or strokes changed meanwhile); the readout and a notice say why.
        """
        refused: list[str] = []
        for field in (self.height, self.tip_speed):  # each refused entry is put back and noted
            try:
                field.checked()
            except InvalidInput as exc:
                refused.append(str(exc))
        if refused:
            self.plan_readout.content = (
                f"**Cannot plan**: {'; '.join(refused)}. Nothing was planned."
            )
            self._notify(client, "Cannot plan", "; ".join(refused), error=True)
            raise PlanRefused("; ".join(refused))
        tip_speed = self.tip_speed.value * 1e-3
        strokes = self._strokes
        if not strokes:
            self._notify(client, "Nothing to plan", "Add strokes first.", error=True)
            raise PlanRefused("no strokes to plan: add strokes first")
        self.plan_button.disabled = True
        self.plan_readout.content = "Planning (whole-trajectory smooth IK) …"
        initial = self.controller.measured_tendons()
        try:
            plan = plan_led_path(
                self.robot,
                strokes,
                tip_speed=tip_speed,
                plane=self.plane,
                initial=initial,
            )
        except ValueError as exc:
            self.plan_readout.content = f"Cannot plan: {exc}"
            self._notify(client, "Cannot plan", str(exc), error=True)
            raise PlanRefused(str(exc)) from exc
        finally:
            self.plan_button.disabled = False
        with self._lock:
            if strokes is not self._strokes:
                raise PlanRefused("the strokes changed while they were planned: plan again")
            self._plan, self._plan_strokes, self._plan_refusal = plan, strokes, ""
            self.play_button.disabled = not plan.reachable
            self._draw_out_of_reach(plan.out_of_reach_positions)
            self.plan_readout.content = self._plan_summary(plan)
        if not plan.reachable:
            self._notify(
                client,
                "Out of reach",
                f"{counted(len(plan.out_of_reach), 'sample')} of the path out of reach (red): "
                "playing is refused. Make the drawing smaller or move it.",
                error=True,
            )
        return plan

    @staticmethod
    def _plan_summary(plan: LedPathPlan) -> str:
        ratio = (
            f" ({plan.smoothness_ratio:.2f}× stepwise Cost 3)"
            if plan.smoothness_ratio is not None
            else ""
        )
        reach = (
            "all within reach"
            if plan.reachable
            else f"**{counted(len(plan.out_of_reach), 'sample')} out of reach** (red) — "
            "playing refused"
        )
        return (
            f"**Duration** {plan.duration:.1f} s · **path** {plan.path_length * 1e3:.0f} mm "
            f"(+{plan.travel_length * 1e3:.0f} mm travel) · {counted(len(plan.times), 'sample')}"
            "\n\n"
            f"**Smoothness** {plan.smoothness * 1e3:.1f} mm{ratio} · "
            f"**max deviation** {plan.max_deviation * 1e3:.3f} mm "
            f"(RMS {plan.rms_deviation * 1e3:.3f}) · IK {plan.ik_mode}, "
            f"{plan.solve_time:.2f} s\n\n{reach}"
        )

    def play(self, *, client: viser.ClientHandle | None = None) -> bool:
        """Play the plan on the device, or resume it if paused; while it plays, nothing
        (a notice says so). After a target took over the arm it starts again (from where the
        arm is), so the LED never traces the way back to the path. Refused (False) if out of
        reach or while the e-stop is active."""
        with self._lock:
            plan, handle = self._plan, self.handle
            if plan is None:
                self._notify(client, "Nothing to play", "Plan a path first.", error=True)
                return False
            if self._plan_refusal:
                self._notify(client, "Refused", f"{self._plan_refusal}: plan again.", error=True)
                return False
            if not plan.reachable:
                self._notify(
                    client,
                    "Refused: out of reach",
                    f"{counted(len(plan.out_of_reach), 'sample')} out of reach; nothing was sent.",
                    error=True,
                )
                return False
            ours = handle is not None and self._handle_plan is plan
            if ours and handle is not None and handle.phase == "playing":
                self._notify(client, "Already playing", "This drawing is already playing.")
                return True
            try:
                if ours and handle is not None and handle.phase == "paused" and handle.drives:
                    self.controller.resume_playback(handle)
                    self.trail.break_line()
                    return True
                self.controller.check_motion()
                playback = LedPlayback.from_plan(
                    plan,
                    max_tendon_speed=self.controller.max_tendon_speed,
                    speed=float(self.speed.value),
                    start=self.controller.measured_tendons(),
                    name="LED drawing",
                )
                handle = self.controller.play(playback, owner=OWNER)
            except MotionRefused as exc:
                self._notify(client, "Refused", exc.reason, error=True)
                return False
            except ValueError as exc:
                self._notify(client, "Cannot play", str(exc), error=True)
                return False
            self.handle, self._handle_plan = handle, plan
            self.run_readout.content = "playing: 0.0 s · LED off"
            self._start_recording()
            self._show_work()
        return True

    def pause(self) -> None:
        """Hold the drawing where it is (the LED goes off)."""
        handle = self.handle
        if handle is not None and handle.current:
            handle.pause()
            self.trail.break_line()

    def stop(self) -> None:
        """End the drawing: the arm holds where it is, the LED goes off (in the control loop's
        next frame); the readout says "Stopped" (the trail is kept)."""
        with self._lock:
            self._stopped = self.handle
        if self.handle is not None:
            self.controller.stop_playback(self.handle)
        self._finish_run()

    # Per frame (control loop thread).
    def _on_frame(self, frame: ControlFrame) -> None:
        if frame.device.led:
            self.trail.add(forward_kinematics(self.robot, frame.measured)[:3, 3], led=True)
        else:
            self.trail.add(np.zeros(3), led=False)
        with self._lock:
            recorder, handle = self._recorder, self.handle
            if recorder is not None and self._record_time is not None:
                recorder.insert_sleep(max(frame.time - self._record_time, 0.0))
            self._record_time = frame.time
        if handle is None or recorder is None:  # no run in progress
            return
        phase = handle.phase
        if phase in ("done", "stopped"):
            self._finish_run()
            return
        now = time.monotonic()
        if now - self._last_readout > 0.25:
            self._last_readout = now
            status = handle.status()
            why = f" ({handle.note})" if phase == "paused" and handle.note else ""
            self.run_readout.content = (
                f"{phase}{why}: {status.step * status.dt:.1f} / "
                f"{(status.steps - 1) * status.dt:.1f} s · "
                f"LED {'on' if frame.device.led else 'off'}"
            )

    def _start_recording(self) -> None:
        if self._recorder is not None:
            self._recorder.serialize()  # drop an unfinished one
        self._recorder = self.server.get_scene_serializer()
        self._record_time = None

    def _finish_run(self) -> None:
        with self._lock:
            recorder, self._recorder = self._recorder, None
            if recorder is not None:
                self._recording = recorder.serialize()
            strokes, handle = self._plan_strokes, self.handle
            stopped = handle is not None and handle is self._stopped  # by Stop LED path
        self.trail.push(force=True)
        self._show_work()
        points = self.trail.points
        done = handle is not None and handle.phase == "done" and not stopped
        note = handle.note if handle is not None and not stopped else ""
        head = "Done." if done else f"**Stopped**: {note}." if note else "Stopped."
        if len(points) and strokes:
            d = distances_to_strokes(points, strokes)
            kept = " (kept)" if stopped else ""
            self.run_readout.content = (
                f"{head} **Trail**{kept} {counted(len(points), 'point')} · deviation from the "
                "strokes "
                f"RMS {np.sqrt(np.mean(d**2)) * 1e3:.2f} mm, max {d.max() * 1e3:.2f} mm"
            )
        else:
            self.run_readout.content = head

    def trail_deviation(self) -> NDArray[np.float64]:
        """Distance (M,) (m) of every trail point from the planned strokes."""
        return distances_to_strokes(self.trail.points, self._plan_strokes)

    # Views and exports.
    def camera_side_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray]:
        """(position, look_at, up) (world, m) of a camera facing the drawing from the LED side."""
        pts = np.concatenate(self._strokes) if self._strokes else self.plane.origin[None]
        uv = self.plane.to_plane(pts)
        lo, hi = uv.min(axis=0), uv.max(axis=0)
        centre = self.plane.from_plane(((lo + hi) / 2)[None])[0]
        half = max(0.5 * float(np.max(hi - lo)), 0.02) * 1.25
        distance = half / np.tan(0.5 * CAMERA_FOV)
        T = self.context.T_world_base
        position = (T @ np.append(centre + distance * self.plane.normal, 1.0))[:3]
        look_at = (T @ np.append(centre, 1.0))[:3]
        return position, look_at, T[:3, :3] @ self.plane.up

    def _camera_side_view(self, client: viser.ClientHandle | None) -> None:
        if client is None:
            return
        position, look_at, up = self.camera_side_pose()
        with client.atomic():
            client.camera.up_direction = up
            client.camera.position = position
            client.camera.look_at = look_at

    @contextlib.contextmanager
    def trail_only(self) -> Iterator[None]:
        """Meanwhile the scene shows the LED trail alone, the strokes faint behind it: the
        arm, the gizmo, the plane, the scene's shapes and the gravity arrow are hidden (for
        every browser, for the moment of a render)."""
        scene = self.server.scene
        nodes = getattr(scene, "_handle_from_node_name", None)  # viser's node table
        names = list(nodes) if isinstance(nodes, dict) else list(TRAIL_EXPORT_HIDDEN)
        kept = ("/robot/led/trail", "/robot/led/strokes", "/robot/led/waypoints")
        hidden: list[viser.SceneNodeHandle] = []
        strokes = self._strokes_node
        colours = None if strokes is None else np.array(strokes.colors)
        with self.server.atomic():
            for name in names:
                if name in ("", "/") or any(
                    k.startswith(name + "/") or name.startswith(k) for k in kept
                ):
                    continue  # the trail, the strokes, or a frame above them
                handle = scene.get_handle_by_name(name)
                if handle is not None and handle.visible:
                    handle.visible = False
                    hidden.append(handle)
            if strokes is not None and colours is not None:
                faint = colours + (255 - colours.astype(float)) * STROKE_EXPORT_FADE
                strokes.colors = faint.astype(np.uint8)
        try:
            yield
        finally:
            with self.server.atomic():
                for handle in hidden:
                    handle.visible = True
                if strokes is not None and colours is not None:
                    strokes.colors = colours

    def render_png(
        self,
        client: viser.ClientHandle,
        *,
        size: tuple[int, int] = RENDER_SIZE,
        timeout: float = 60.0,
    ) -> bytes:
        """A PNG (bytes) of the scene seen from the camera side, rendered by ``client``.

        Args:
            client: The browser that renders.
            size: Largest (height, width) (px); at most the browser's view is used.
            timeout: Longest wait for the browser (s); then TimeoutError.
        """
        import matplotlib.image

        position, look_at, up = self.camera_side_pose()
        camera = client.camera
        height = min(size[0], int(camera.image_height) or size[0])
        width = min(size[1], int(camera.image_width) or size[1])
        with self.trail_only():
            image = client.get_render(
                height,
                width,
                wxyz=look_at_wxyz(position, look_at, up),
                position=position,
                fov=float(CAMERA_FOV),
                transport_format="png",
                timeout=timeout,
            )
        buffer = io.BytesIO()
        matplotlib.image.imsave(buffer, image, format="png")
        return buffer.getvalue()

    def _download_png(self, client: viser.ClientHandle | None) -> None:
        if client is None:
            return
        try:
            data = self.render_png(client)
        except (TimeoutError, RuntimeError) as exc:
            self._notify(client, "Render failed", str(exc), error=True)
            return
        send_download(client, "led_trail.png", data)

    def export_commands(self, kind: str) -> str | None:
        """The plan's timed tendon + LED commands as "csv" or "json" text (None: no plan)."""
        plan = self._plan
        if plan is None:
            return None
        return plan_to_csv(plan) if kind == "csv" else plan_to_json(plan)

    def _download_plan(self, client: viser.ClientHandle | None, kind: str) -> None:
        text = self.export_commands(kind)
        if client is None:
            return
        if text is None:
            self._notify(client, "Nothing to export", "Plan a path first.", error=True)
            return
        send_download(client, f"led_commands.{kind}", text.encode())

    @property
    def recording(self) -> bytes | None:
        """The ``.viser`` recording of the last finished run."""
        return self._recording

    def _download_recording(self, client: viser.ClientHandle | None) -> None:
        if client is None:
            return
        if self._recorder is not None:
            self._notify(client, "Still recording", "Wait for the run to end (or stop it).")
            return
        if self._recording is None:
            self._notify(client, "No recording", "Play a drawing first.", error=True)
            return
        send_download(client, "led_run.viser", self._recording)


def add_paths_panel(
    context: StudioContext, *, obstacles: SceneObstacles | None = None
) -> PathsPanel:
    """Add the "LED paths" folder and its scene nodes to the studio; with the studio's
    ``obstacles``, it draws on the shown scene's canvas (when it has one)."""
    panel = PathsPanel(context)
    if obstacles is not None:
        obstacles.add_listener(lambda scene: panel.use_scene(scene, obstacles.T_world_stage_base))
        panel.use_scene(obstacles.scene, obstacles.T_world_stage_base)
    return panel
