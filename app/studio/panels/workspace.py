"""The "Workspace" panel: where the tip reaches, as a point cloud coloured by dexterity.

"Compute" samples the loaded robot's tendon space (:func:`core.workspace.sample_workspace`) in a
worker thread, for the chosen target kind: any tip axis, the end plate parallel to the ground
(tip axis along the base z axis, the paper's pick-and-place condition), or the tip along an
axis the user types (base frame); every point of an axis target is verified by IK. The
reachable tips are tallied into voxels; the studio draws the voxels of the outer shell below
the cut height plus the full cross-section at the cut, as one point cloud in the base frame
(``/robot/workspace``), coloured by each voxel's best dexterity with a key.
"Placements for the current drawing" answers "where can I put this drawing so the arm follows
all of it?": the translations of the LED drawing's points that keep every one of them in the
workspace where the LED points along the drawing plane's normal, as it draws
(:func:`core.workspace.path_placements`, on 2 cm voxels; the strokes sampled every 1 cm),
drawn as where the drawing's centre goes (``/robot/workspace_placements``). That workspace is
the one shown when it was computed for that reach target, else it is sampled for the
placements (:data:`DEFAULT_SAMPLES`).
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence

import numpy as np
import viser
from numpy.typing import ArrayLike, NDArray

from app.studio.context import StudioContext
from app.studio.count_field import CountField
from app.studio.vector_field import VectorField
from app.workspace.colours import scale_colours, scale_key_image
from core.errors import InvalidInput
from core.paths import DrawingPlane, default_drawing_plane, resample_strokes
from core.workspace import (
    DEFAULT_AXIS,
    DEXTERITY_UNITS,
    PathPlacements,
    VoxelGrid,
    Voxels,
    VoxelTally,
    WorkspaceSamples,
    WorkspaceTarget,
    path_placements,
    sample_workspace,
)

_log = logging.getLogger(__name__)

NODE = "/robot/workspace"
"""Scene node of the point cloud (a child of the arm's base frame)."""

CUSTOM_AXIS_LABEL = "Tip along the axis below"
LED_AXIS_LABEL = "LED along the drawing plane's normal"
AXIS_LIMIT = 100.0
"""Largest |component| of a typed tip axis (any length but zero is fine)."""
TARGET_LABELS: dict[str, WorkspaceTarget] = {
    "Position (any tip axis)": "position",
    "End plate level (axis +z)": "axis",
    LED_AXIS_LABEL: "axis",
    CUSTOM_AXIS_LABEL: "axis",
}
DEFAULT_SAMPLES = {"position": 100_000, "axis": 300_000}
"""Samples per target kind: level end plates are about 1.5% of the samples."""
MIN_SAMPLES, MAX_SAMPLES = 10_000, 1_000_000
"""The range of the Samples field."""
SAME_AXIS = 1e-9
"""Largest difference of two unit axes taken as the same (a workspace for the LED reused)."""
VOXEL_SIZE = 0.01
"""Voxel edge of the display (m)."""
PLACEMENT_NODE = "/robot/workspace_placements"
PLACEMENT_VOXEL_SIZE = 0.02
"""Voxel edge of the drawing's placements (m): coarser than the display, so that the samples
cover the inside of the workspace without holes."""
PLACEMENT_COLOUR = (230, 230, 240)

Drawing = Callable[[], Sequence[NDArray[np.float64]]]
"""Gives the current drawing's strokes, each (K_i, 3) (base frame, m)."""
Plane = Callable[[], DrawingPlane]
"""Gives the LED drawing plane in use (base frame; the LED points along its normal)."""


class WorkspacePanel:
    """The "Workspace" GUI folder and its point cloud.

    Args:
        context: The studio's shared state.
        voxel_size: Voxel edge of the display (m).
        drawing: The LED drawing's strokes (base frame, m), for its placements; None: none.
        plane: The LED drawing plane; None: the robot's default plane.
    """

    def __init__(
        self,
        context: StudioContext,
        *,
        voxel_size: float = VOXEL_SIZE,
        drawing: Drawing | None = None,
        plane: Plane | None = None,
    ) -> None:
        self.context = context
        self.server = context.server
        self.robot = context.robot
        self.grid = VoxelGrid.for_robot(self.robot, voxel_size=voxel_size)
        self.placement_grid = VoxelGrid.for_robot(self.robot, voxel_size=PLACEMENT_VOXEL_SIZE)
        self.drawing = drawing
        default_plane = default_drawing_plane(self.robot)
        self.plane: Plane = plane or (lambda: default_plane)
        self.voxels: Voxels | None = None
        """The last computed voxels (base frame), or None."""
        self.found: WorkspaceSamples | None = None
        """The reachable samples behind :attr:`voxels`, or None."""
        self.placements: PathPlacements | None = None
        """The drawing's placements (when asked for), or None."""
        self.led_found: WorkspaceSamples | None = None
        """The reachable samples with the LED along the drawing plane's normal behind
        :attr:`placements`, or None."""
        self._led_lock = threading.Lock()
        self._placement_node: viser.PointCloudHandle | None = None
        self.shown = 0
        """Points in the drawn cloud (0 when hidden or not computed)."""
        self._lock = threading.Lock()
        self._worker: threading.Thread | None = None
        self._node: viser.PointCloudHandle | None = None
        self._build()

    def _build(self) -> None:
        gui = self.server.gui
        reach = self.robot.max_reach
        with gui.add_folder("Workspace", expand_by_default=False):
            gui.add_markdown(
                "Where the tip reaches with in-bound tendons: random configurations, "
                "their tips in 1 cm voxels. Level end plates are verified by IK."
            )
            self.target = gui.add_dropdown(
                "Reach target", tuple(TARGET_LABELS), initial_value=next(iter(TARGET_LABELS))
            )
            self.axis = VectorField(
                gui,
                "Tip axis (base)",
                name="Tip axis (base)",
                unit="",
                initial_value=DEFAULT_AXIS,
                min=-AXIS_LIMIT,
                max=AXIS_LIMIT,
                hint="x, y, z of the tip axis in the base frame (any non-zero length)",
            )
            self.axis.disabled = True
            self.samples = CountField(
                gui,
                "Samples",
                name="Samples",
                initial_value=DEFAULT_SAMPLES["position"],
                min=MIN_SAMPLES,
                max=MAX_SAMPLES,
                hint="Random tendon configurations to draw; more fill the workspace better.",
            )
            self.compute_button = gui.add_button("Compute workspace", icon=viser.Icon.CUBE)
            self.visible = gui.add_checkbox("Show workspace", initial_value=True)
            self.cut = gui.add_slider(
                "Cut height z (m)",
                min=round(-reach, 2),
                max=round(reach, 2),
                step=0.01,
                initial_value=round(reach, 2),
                disabled=True,
            )
            self.key = gui.add_image(scale_key_image(), label="Dexterity", format="png")
            self.key_text = gui.add_markdown(self._key_text(None))
            self.readout = gui.add_markdown("Not computed yet.")
            self.show_placements = gui.add_checkbox(
                "Placements for the current drawing",
                initial_value=False,
                hint="Where the LED drawing can be moved (translated) so that the tip reaches "
                "every point of it with the LED along the drawing plane's normal: its centre "
                "at each light dot",
            )
            self.placement_readout = gui.add_markdown("")
        self.target.on_update(lambda _: self._on_target_change())
        self.show_placements.on_update(lambda _: self.update_placements())
        self.compute_button.on_click(lambda _: self._on_compute_click())
        self.visible.on_update(lambda _: self.draw())
        self.cut.on_update(lambda _: self.draw())

    @staticmethod
    def _key_text(voxels: Voxels | None) -> str:
        measure = (
            "smallest singular value of the position Jacobian: tip metres per tendon "
            f"metre in the least mobile direction ({DEXTERITY_UNITS})"
        )
        if voxels is None or len(voxels.dexterity) == 0:
            return f"Colour: {measure}."
        low, high = float(voxels.dexterity.min()), float(voxels.dexterity.max())
        return f"Left **{low:.2f}**, right **{high:.2f} {DEXTERITY_UNITS}**: {measure}."

    def _on_target_change(self) -> None:
        kind = TARGET_LABELS[self.target.value]
        self.samples.value = DEFAULT_SAMPLES[kind]
        self.axis.disabled = self.target.value != CUSTOM_AXIS_LABEL
        if self.target.value == LED_AXIS_LABEL:
            self.axis.value = self._led_axis()

    def _led_axis(self) -> tuple[float, float, float]:
        x, y, z = (float(v) for v in self.plane().normal)
        return (x, y, z)

    def chosen_axis(self) -> tuple[float, float, float] | None:
        """The tip axis of the chosen target (base frame, any length), or None for position.

        Raises:
            InvalidInput: the typed axis was refused (field "Tip axis (base)"; put back).
        """
        if TARGET_LABELS[self.target.value] == "position":
            return None
        if self.target.value == CUSTOM_AXIS_LABEL:
            return self.axis.checked()
        if self.target.value == LED_AXIS_LABEL:
            return self._led_axis()
        return DEFAULT_AXIS

    # Computing.
    def _on_compute_click(self) -> None:
        self.start_compute()

    def start_compute(self) -> threading.Thread | None:
        """Compute in a worker thread (one at a time); returns it, or None if one is running."""
        with self._lock:
            if self._worker is not None and self._worker.is_alive():
                return None
            kind = TARGET_LABELS[self.target.value]
            try:
                axis = self.chosen_axis()
                samples = self.samples.checked()
            except InvalidInput as exc:  # put back and noted at the field
                self.readout.content = f"**Cannot compute**: {exc}. Nothing was computed."
                return None
            if axis is None:
                what = "positions"
            elif self.target.value == CUSTOM_AXIS_LABEL:
                what = "positions with the tip along ({:.2f}, {:.2f}, {:.2f})".format(*axis)
            elif self.target.value == LED_AXIS_LABEL:
                what = "positions with the LED along the drawing plane's normal " + _axis(axis)
            else:
                what = "positions with the end plate level"
            worker = threading.Thread(
                target=self._compute,
                args=(kind, axis, samples, what),
                name="workspace",
                daemon=True,
            )
            self._worker = worker
        self.compute_button.disabled = True
        self.readout.content = f"Sampling {samples:,} configurations …"
        worker.start()
        return worker

    def _compute(
        self,
        kind: WorkspaceTarget,
        axis: tuple[float, float, float] | None,
        samples: int,
        what: str,
    ) -> None:
        started = time.perf_counter()
        try:
            found = sample_workspace(self.robot, target=kind, samples=samples, axis=axis)
            voxels = VoxelTally.of_points(self.grid, found.positions, found.dexterity).voxels()
        except InvalidInput as exc:  # e.g. a zero axis: name the control
            self.readout.content = f"**Tip axis (base):** {exc.message}"
            self.compute_button.disabled = False
            return
        except Exception as exc:  # shown, not raised: a GUI thread has no caller
            _log.exception("workspace computation failed")
            self.readout.content = f"**Failed:** {exc}"
            self.compute_button.disabled = False
            return
        self.voxels, self.found = voxels, found
        if len(voxels.count):
            z = voxels.centres[:, 2]
            half = 0.5 * self.grid.voxel_size
            self.cut.min = round(float(z.min()) - half, 2)
            self.cut.max = round(float(z.max()) + half, 2)
            self.cut.value = self.cut.max
            self.cut.disabled = False
        self.key_text.content = self._key_text(voxels)
        verified = "" if kind == "position" else f", {found.candidates:,} verified by IK"
        self.readout.content = (
            f"{len(found.positions):,} reachable {what} of {samples:,} samples{verified}: "
            f"**{len(voxels.count):,} voxels**, {voxels.volume * 1e3:.1f} litres "
            f"({time.perf_counter() - started:.1f} s)."
        )
        self.draw()
        self.update_placements()
        self.compute_button.disabled = False

    # The drawing's placements.
    def update_placements(self) -> None:
        """Compute and draw the drawing's placements with the LED along the drawing plane's
        normal, or hide them; that workspace is sampled first unless it is the one shown."""
        with self.server.atomic():
            if self._placement_node is not None:
                self._placement_node.remove()
                self._placement_node = None
        self.placements = None
        if not self.show_placements.value:
            self.placement_readout.content = ""
            return
        strokes = [s for s in (self.drawing() if self.drawing is not None else ()) if len(s)]
        if not strokes:
            self.placement_readout.content = (
                "Placements: no drawing; make one in **LED paths** (text, SVG or draw mode)."
            )
            return
        try:
            found = self._led_workspace(np.asarray(self.plane().normal, dtype=float))
        except Exception as exc:  # shown, not raised: a GUI thread has no caller
            _log.exception("the LED workspace could not be sampled")
            self.placement_readout.content = f"**Placements failed:** {exc}"
            return
        grid = self.placement_grid
        # Along the strokes, not only at their vertices: the tip follows the lines between.
        points = np.concatenate(resample_strokes(strokes, spacing=0.5 * grid.voxel_size))
        tally = VoxelTally.of_points(grid, found.positions, found.dexterity)
        try:
            placed = path_placements(grid, tally.flat, points)
        except InvalidInput as exc:
            self.placement_readout.content = f"Placements: the drawing {exc.message}."
            return
        self.placements = placed
        centre = points.mean(axis=0)
        size = (points.max(axis=0) - points.min(axis=0)) * 1e3
        extent = " x ".join(f"{v:.0f}" for v in size)
        what = f"The drawing ({extent} mm, {len(points):,} points along its strokes)"
        workspace = (
            f"with the LED along the drawing plane's normal {_axis(found.axis)} "
            f"({found.samples:,} samples, 2 cm voxels)"
        )
        if not len(placed.translations):
            self.placement_readout.content = f"{what} fits **nowhere** {workspace}."
            return
        here = bool(np.isin(grid.flat(grid.ijk(points)), tally.flat).all())
        with self.server.atomic():
            self._placement_node = self.server.scene.add_point_cloud(
                PLACEMENT_NODE,
                (placed.translations + centre).astype(np.float32),
                PLACEMENT_COLOUR,
                point_size=0.4 * grid.voxel_size,
                point_shape="circle",
                precision="float32",
            )
        self.placement_readout.content = (
            f"{what} fits at **{len(placed.translations):,} placements** (2 cm steps) "
            f"{workspace}: its centre at each light dot. Where it is now: "
            + ("**reachable**." if here else "**not** all reachable.")
            + " Tick again after changing the drawing."
        )

    def _led_workspace(self, normal: NDArray[np.float64]) -> WorkspaceSamples:
        """The reachable samples with the tip axis (the LED) along ``normal`` (base frame,
        unit): the workspace shown if it is that one, else the last sampled for it, else
        sampled now (:data:`DEFAULT_SAMPLES`)."""
        with self._led_lock:
            for found in (self.found, self.led_found):
                if found is not None and _along(found, normal):
                    self.led_found = found
                    return found
            samples = DEFAULT_SAMPLES["axis"]
            self.placement_readout.content = (
                f"Placements: sampling where the LED reaches along the drawing plane's normal "
                f"{_axis(normal)} ({samples:,} samples) …"
            )
            found = sample_workspace(self.robot, target="axis", axis=normal, samples=samples)
            self.led_found = found
            return found

    # Drawing.
    def draw(self) -> None:
        """Draw the shell below the cut height and the cross-section at it (or hide all)."""
        voxels = self.voxels
        if voxels is None:
            return
        z = voxels.centres[:, 2]
        cut = float(self.cut.value)
        below = z <= cut
        section = below & (z > cut - self.grid.voxel_size)
        chosen = (voxels.shell & below) | section
        with self.server.atomic():
            if self._node is not None:
                self._node.remove()
                self._node = None
            self.shown = 0
            if not self.visible.value or not chosen.any():
                return
            dexterity = voxels.dexterity
            colours = scale_colours(
                dexterity[chosen], low=float(dexterity.min()), high=float(dexterity.max())
            )
            self._node = self.server.scene.add_point_cloud(
                NODE,
                voxels.centres[chosen].astype(np.float32),
                colours,
                point_size=0.8 * self.grid.voxel_size,
                point_shape="square",
                precision="float32",
            )
            self.shown = int(chosen.sum())


def _along(found: WorkspaceSamples, axis: NDArray[np.float64]) -> bool:
    """Whether ``found`` is the workspace with the tip along the unit ``axis``."""
    return found.axis is not None and bool(np.allclose(found.axis, axis, atol=SAME_AXIS))


def _axis(axis: ArrayLike | None) -> str:
    """A tip axis as the readouts write it: "(1.00, 0.00, 0.00)"."""
    text = (f"{v:.2f}" for v in np.asarray(axis, dtype=float))
    return "(" + ", ".join("0.00" if t == "-0.00" else t for t in text) + ")"


def add_workspace_panel(
    context: StudioContext, *, drawing: Drawing | None = None, plane: Plane | None = None
) -> WorkspacePanel:
    """Add the "Workspace" folder to the studio's GUI; ``drawing`` gives the LED strokes and
    ``plane`` the drawing plane they are on."""
    return WorkspacePanel(context, drawing=drawing, plane=plane)
