"""One drawn arm in the viser scene: skinned origami body, end plates, tendons."""

from __future__ import annotations

import numpy as np
import viser
import viser.transforms as vtf
from numpy.typing import NDArray

from app.studio.colour_key import ColourKey, tendon_colours
from app.studio.origami_mesh import (
    SkinnedArmMesh,
    bone_transforms,
    end_plate_mesh,
    module_base_frames,
    tendon_segments,
)
from core.robot import Robot


def wxyz_from_matrices(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions (..., 4) (w, x, y, z) of rotation matrices (..., 3, 3)."""
    return np.asarray(vtf.SO3.from_matrix(R).wxyz, dtype=np.float64)


def set_bone_poses(
    body: viser.MeshSkinnedHandle,
    indices: NDArray[np.intp],
    wxyzs: NDArray[np.float64],
    positions: NDArray[np.float64],
) -> None:
    """Set the poses of bones ``indices`` of ``body`` (rows of ``wxyzs`` (B, 4), ``positions``).

    The caller has already filtered out unchanged bones, so this skips the per-bone cast and
    ``np.allclose`` of viser's bone setters and queues viser's own bone messages directly
    (the same messages the setters queue; about 3x faster per bone). Falls back to the public
    setters if viser's internals differ from the pinned version's.
    """
    bones = body.bones
    try:
        from viser import _messages

        queue = body._impl.api._queue_scene_message
        name = body._impl.name
    except AttributeError:
        for i in indices:
            bones[i].wxyz = wxyzs[i]
            bones[i].position = positions[i]
        return
    for i in indices:
        state = bones[i]._impl
        state.wxyz[:] = wxyzs[i]
        state.position[:] = positions[i]
        w, x, y, z = (float(v) for v in wxyzs[i])
        px, py, pz = (float(v) for v in positions[i])
        queue(_messages.SetBoneOrientationMessage(name, int(i), (w, x, y, z)))
        queue(_messages.SetBonePositionMessage(name, int(i), (px, py, pz)))


class ArmDrawing:
    """An arm drawn under ``parent`` (the robot base frame) that moves by poses only.

    While hidden it sends nothing: the latest pose is kept and sent when it is shown again
    (a hidden ghost would otherwise cost every browser half of a playback's messages).

    Args:
        server: The viser server (shared scene).
        robot: The robot.
        mesh: The skinned body mesh (shared by every drawing of this robot).
        name: Scene node name, e.g. "/robot/actual".
        colour: Body colour (RGB).
        opacity: Body opacity (None = opaque).
        tendons: Whether to draw the tendons.
        tendons_initial: Tendon extensions (N, 3) (m) to start from.
        visible: Whether it is shown at first.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        robot: Robot,
        mesh: SkinnedArmMesh,
        *,
        name: str,
        colour: tuple[int, int, int],
        opacity: float | None,
        tendons: bool,
        tendons_initial: NDArray[np.float64],
        visible: bool = True,
    ) -> None:
        self.robot = robot
        self.mesh = mesh
        self._last: NDArray[np.float64] | None = None
        self._pending: NDArray[np.float64] | None = None  # the pose asked for while hidden
        bind = np.tile(np.array([1.0, 0.0, 0.0, 0.0]), (mesh.n_bones, 1))
        self._sent_wxyzs = bind.copy()
        self._sent_positions = mesh.bind_positions.copy()
        self.body = server.scene.add_mesh_skinned(
            f"{name}/body",
            mesh.vertices,
            mesh.faces,
            bone_wxyzs=bind,
            bone_positions=mesh.bind_positions,
            skin_weights=mesh.skin_weights,
            color=colour,
            opacity=opacity,
            flat_shading=True,
            # Front faces only: the inside of folded, compressed modules does not show through.
            side="front",
            cast_shadow=False,
            receive_shadow=False,
            visible=visible,
        )
        plate = end_plate_mesh(robot)
        n = robot.n_modules
        self.plates = server.scene.add_batched_meshes_simple(
            f"{name}/end_plates",
            np.asarray(plate.vertices),
            np.asarray(plate.faces),
            batched_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (n, 1)),
            batched_positions=np.zeros((n, 3)),
            batched_colors=(170, 215, 235),
            opacity=0.55 if opacity is None else opacity,
            lod="off",
            # Their shadows mark on the floor where the arm stands and bends; nothing casts
            # a shadow onto these thin see-through rings that would show.
            receive_shadow=False,
            visible=visible,
        )
        self.tendons: viser.LineSegmentsHandle | None = None
        if tendons:
            segments = tendon_segments(
                robot, tendons_initial, points_per_module=self._points_per_module
            )
            self.tendons = server.scene.add_line_segments(
                f"{name}/tendons",
                segments,
                self._tendon_colours(len(segments), "tendon"),
                thickness=0.0025,
                visible=visible,
            )
        self.update(tendons_initial, force=True)

    _points_per_module = 8

    def _tendon_colours(self, n_segments: int, key: ColourKey) -> NDArray[np.uint8]:
        # tendon_segments lists module i's tendon j as (i + 1) * points_per_module segments.
        per_tendon = tendon_colours(self.robot.n_modules, key)
        counts = [(k // 3 + 1) * self._points_per_module for k in range(len(per_tendon))]
        colours = np.repeat(per_tendon, counts, axis=0)
        assert len(colours) == n_segments
        return np.repeat(colours[:, None, :], 2, axis=1)

    def set_colour_key(self, key: ColourKey) -> None:
        """Recolour the tendons by tendon index or by module (as the tendon chart)."""
        if self.tendons is not None:
            self.tendons.colors = self._tendon_colours(len(self.tendons.points), key)

    def update(self, tendons: NDArray[np.float64], *, force: bool = False) -> bool:
        """Pose the arm for ``tendons`` (N, 3) (m); returns whether anything was sent.

        Sends bone poses, end-plate poses and tendon polylines; never the body mesh. A hidden
        drawing only keeps the pose (unless ``force``): :meth:`set_visible` sends it.
        """
        q = np.asarray(tendons, dtype=float)
        if not force and not self.visible:
            self._pending = q.copy()
            return False
        self._pending = None
        return self._pose(q, force=force)

    def _pose(self, q: NDArray[np.float64], *, force: bool) -> bool:
        if not force and self._last is not None and np.abs(q - self._last).max() < 1e-7:
            return False
        self._last = q.copy()
        self.update_body(q, force=force)
        frames = module_base_frames(self.robot, q)[1:]
        self.plates.batched_positions = frames[:, :3, 3].astype(np.float32)
        self.plates.batched_wxyzs = wxyz_from_matrices(frames[:, :3, :3]).astype(np.float32)
        if self.tendons is not None:
            self.tendons.points = tendon_segments(
                self.robot, q, points_per_module=self._points_per_module
            ).astype(np.float32)
        return True

    def update_body(self, tendons: NDArray[np.float64], *, force: bool = False) -> None:
        """Bend the body for ``tendons`` (N, 3) (m) by sending the bones that moved."""
        q = tendons
        T = bone_transforms(self.robot, q, self.mesh)
        wxyzs = wxyz_from_matrices(T[:, :3, :3])
        wxyzs *= np.where(wxyzs[:, :1] < 0, -1.0, 1.0)  # one sign per rotation
        positions = T[:, :3, 3]
        # Send only bones that moved (the base bone never does): each is a message.
        moved = force | (np.abs(wxyzs - self._sent_wxyzs).max(axis=1) > 1e-7)
        moved |= np.abs(positions - self._sent_positions).max(axis=1) > 1e-8
        set_bone_poses(self.body, np.flatnonzero(moved), wxyzs, positions)
        self._sent_wxyzs[moved] = wxyzs[moved]
        self._sent_positions[moved] = positions[moved]

    @property
    def visible(self) -> bool:
        """Whether the drawing is shown."""
        return bool(self.body.visible)

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole drawing (posed first for what it was asked while hidden)."""
        if visible == self.visible:
            return
        if visible and self._pending is not None:
            pending, self._pending = self._pending, None
            self._pose(pending, force=False)
        self.body.visible = visible
        self.plates.visible = visible
        if self.tendons is not None:
            self.tendons.visible = visible
