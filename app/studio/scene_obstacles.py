"""The chosen scene in the studio: obstacles, objects, LED canvas, base stage, robot mounting.

Shapes come from :mod:`app.scenes.scene` (world frame, SI units). Each kind of shape is one batched
mesh (a unit box, sphere or cylinder scaled per instance), so a wall of many boxes or a maze is
one scene node and highlighting a collision only re-sends the instance colours. Obstacles are
slightly translucent so the arm stays visible through a wall.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Collection, Sequence

import numpy as np
import trimesh
import viser
import viser.transforms as vtf
from numpy.typing import NDArray

from app.devices.measurements import FollowsScene
from app.grow.service import scene_collider
from app.live.collision_guard import ArmContact, body_contact
from app.scenes.mounting import scene_base_pose
from app.scenes.scene import Box, Cylinder, Scene, Shape, Sphere, load_scene
from app.studio.arm_drawing import wxyz_from_matrices
from app.studio.camera_framing import frame_points
from app.studio.context import StudioContext

_log = logging.getLogger(__name__)

ROOT = "/scene"
OBSTACLE_COLOUR = (196, 176, 140)
"""Cardboard colour of obstacles (the paper's mock walls)."""
COLLISION_COLOUR = (230, 30, 30)
OBJECT_COLOUR = (240, 150, 40)
OUTLINE_COLOUR = (95, 75, 45)
CANVAS_COLOUR = (250, 250, 245)
STAGE_COLOUR = (80, 84, 95)
MOUNT_COLOUR = (150, 150, 155)
OBSTACLE_OPACITY = 0.7
_UNIT_BOX = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
_UNIT_SPHERE = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
_UNIT_CYLINDER = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=32)
_AXIS_WXYZ = {
    "x": vtf.SO3.from_y_radians(np.pi / 2).wxyz,  # takes the mesh's z onto world x
    "y": vtf.SO3.from_x_radians(-np.pi / 2).wxyz,
    "z": np.array([1.0, 0.0, 0.0, 0.0]),
}


def _is_floor(shape: Shape) -> bool:
    """A thin slab whose top is the ground plane z = 0."""
    if not isinstance(shape, Box):
        return False
    top = shape.center[2] + shape.size[2] / 2
    return bool(shape.size[2] < 0.02 and abs(top) < 1e-6)


def _instances(
    shapes: Sequence[Shape],
) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], list[str]]]:
    """Per shape kind: positions (n, 3), wxyzs (n, 4), per-axis scales (n, 3), names."""
    groups: dict[str, tuple[list, list, list, list[str]]] = {}
    for shape in shapes:
        if _is_floor(shape):
            continue  # the studio's ground grid is the floor
        positions, wxyzs, scales, names = groups.setdefault(shape.kind, ([], [], [], []))
        positions.append(shape.center)
        names.append(shape.name)
        if isinstance(shape, Box):
            wxyzs.append(_AXIS_WXYZ["z"])
            scales.append(shape.size)
        elif isinstance(shape, Sphere):
            wxyzs.append(_AXIS_WXYZ["z"])
            scales.append(np.full(3, shape.radius))
        elif isinstance(shape, Cylinder):
            wxyzs.append(_AXIS_WXYZ[shape.axis])
            scales.append(np.array([shape.radius, shape.radius, shape.height]))
    return {
        kind: (np.array(p, float), np.array(q, float), np.array(s, float), n)
        for kind, (p, q, s, n) in groups.items()
    }


_MESHES = {"box": _UNIT_BOX, "sphere": _UNIT_SPHERE, "cylinder": _UNIT_CYLINDER}


def wall_outlines(scene: Scene) -> NDArray[np.float64]:
    """Edges (E, 2, 3) of every wall's outer rectangle and holes, on both faces (world, m).

    Walls are stored as the boxes around their holes; these edges make the holes readable.
    """
    axes = {"x": 0, "y": 1, "z": 2}
    edges: list[NDArray[np.float64]] = []
    for raw in scene.data.get("obstacles", []):
        if not isinstance(raw, dict) or raw.get("type") != "wall":
            continue
        n = axes[raw["axis"]]
        u, v = [i for i in range(3) if i != n]
        centre = np.asarray(raw["center"], dtype=float)
        half = 0.5 * float(raw["thickness"])
        rects = [((0.0, 0.0), (float(raw["width"]), float(raw["height"])))]
        rects += [(tuple(h["offset"]), tuple(h["size"])) for h in raw.get("holes", [])]
        for (ou, ov), (su, sv) in rects:
            corners = []
            for du, dv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                p = centre.copy()
                p[u] += ou + 0.5 * su * du
                p[v] += ov + 0.5 * sv * dv
                corners.append(p)
            ring = np.array(corners)
            for side in (-half, half):
                face = ring.copy()
                face[:, n] += side
                edges.extend(np.stack([face, np.roll(face, -1, axis=0)], axis=1))
    return np.array(edges).reshape(-1, 2, 3)


def canvas_corners(canvas: dict[str, NDArray[np.float64]]) -> NDArray[np.float64]:
    """The four corners (4, 3) of a scene's drawing plane (world, m), counter-clockwise."""
    n = canvas["normal"]
    up = np.array([0.0, 0.0, 1.0])
    u = np.cross(up, n)
    if np.linalg.norm(u) < 1e-9:  # a horizontal canvas
        u = np.array([1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    hu, hv = 0.5 * canvas["size"][0] * u, 0.5 * canvas["size"][1] * v
    c = canvas["center"]
    return np.array([c - hu - hv, c + hu - hv, c + hu + hv, c - hu + hv])


class SceneObstacles:
    """Draws one scene at a time under ``/scene`` and mounts the studio's arm for it.

    Args:
        context: The studio's shared state; its arm (scene node ``/robot``) and gizmo follow the
            mounting.
    """

    def __init__(self, context: StudioContext) -> None:
        self.context = context
        self.server: viser.ViserServer = context.server
        self.default_T_world_base = np.array(context.T_world_base, dtype=np.float64)
        self.scene: Scene | None = None
        self.T_world_stage_base = self.default_T_world_base.copy()
        """Where the arm's base is at zero stage insertion (world, 4x4)."""
        self.obstacle_names: dict[str, list[str]] = {}
        """Obstacle names per batched node kind, in instance order."""
        self.obstacle_batches: dict[str, viser.BatchedMeshHandle] = {}
        self._handles: list[viser.SceneNodeHandle] = []
        self._highlighted: frozenset[str] = frozenset()
        self._listeners: list[Callable[[Scene], None]] = []

    def add_listener(self, listener: Callable[[Scene], None]) -> None:
        """Call ``listener(scene)`` after every scene shown from now on."""
        self._listeners.append(listener)

    @property
    def n_obstacles(self) -> int:
        """Obstacle shapes drawn (a wall counts as the boxes around its holes)."""
        return sum(len(names) for names in self.obstacle_names.values())

    def show(self, name: str) -> Scene:
        """Load scene ``name``, replace what is drawn and remount the arm.

        Raises:
            KeyError: no such scene.
            ValueError: the scene file is invalid (nothing drawn changes).
        """
        scene = load_scene(name)
        with self.server.atomic():
            self._clear()
            self.scene = scene
            self._draw_shapes(scene.obstacles, obstacles=True)
            self._draw_shapes(scene.objects, obstacles=False)
            outlines = wall_outlines(scene)
            if len(outlines):
                self._handles.append(
                    self.server.scene.add_line_segments(
                        f"{ROOT}/obstacles/outlines", outlines, OUTLINE_COLOUR, thickness=0.002
                    )
                )
            if scene.canvas is not None:
                self._draw_canvas(scene.canvas)
            self.T_world_stage_base = scene_base_pose(scene, self.default_T_world_base)
            if scene.stage is not None:
                self._draw_stage(scene.stage)
            self.mount(stage=0.0, camera=True)
        device = self.context.controller.device
        if isinstance(device, FollowsScene):  # the physics twin collides with the new scene
            device.set_scene(scene)
        for listener in self._listeners:
            listener(scene)
        return scene

    def mount(self, *, stage: float, camera: bool = False) -> None:
        """Put the arm's base ``stage`` (m) along the stage axis from the stage base.

        Moves the ``/robot`` node, the studio's ``T_world_base`` (which the gizmo uses) and the
        gizmo; with ``camera`` also the initial camera and every connected client's view.
        """
        T = self.T_world_stage_base.copy()
        T[:3, 3] += stage * T[:3, 2]
        if np.allclose(T, self.context.T_world_base, atol=1e-9) and not camera:
            return
        self.context.mount(T)
        if camera:
            self._aim_camera()

    def _aim_camera(self) -> None:
        T = self.T_world_stage_base
        reach = self.context.robot.max_reach
        centre = (T @ np.array([0.0, 0.0, 0.5 * reach, 1.0]))[:3]
        if np.allclose(T, self.default_T_world_base) or self.scene is None:
            position = centre + np.array([0.42, -0.56, 0.16])  # the studio's own view
        else:
            position, centre = self.camera_pose()
        # Position first: a client camera's position setter drags its look-at point along.
        self.server.initial_camera.position = position
        self.server.initial_camera.look_at = centre
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = position
                client.camera.look_at = centre

    def camera_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Camera (position, look_at) (world, m) framing the arm's workspace in this scene
        (its stage travel and goal included) from where no obstacle hides it, if possible."""
        scene = self.scene
        assert scene is not None
        T = self.T_world_stage_base
        reach = self.context.robot.max_reach
        travel = scene.stage if scene.stage is not None else 0.0
        z = np.linspace(0.0, reach + travel, 6)
        points = [(T @ np.array([0.0, 0.0, zi, 1.0]))[:3] for zi in z]
        if scene.goal is not None:
            points.append(np.asarray(scene.goal, dtype=float))
        clearance = scene_collider(scene.name).point_clearance if scene.obstacles else None
        return frame_points(np.array(points), clearance=clearance)

    def arm_contact(
        self, tendons: NDArray[np.float64], *, scene: Scene | None = None
    ) -> ArmContact | None:
        """The arm's body at ``tendons`` (N, 3) (m) against the obstacles of ``scene`` (None:
        the one shown, with the arm where it is mounted now; another: with the arm mounted
        as :meth:`show` would mount it, at stage 0). None without obstacles."""
        shown = scene is None or scene is self.scene
        scene = self.scene if scene is None else scene
        if scene is None or not scene.obstacles:
            return None
        T = (
            self.context.T_world_base
            if shown
            else scene_base_pose(scene, self.default_T_world_base)
        )
        return body_contact(
            self.context.robot, tendons, collider=scene_collider(scene.name), T_world_base=T
        )

    def highlight(self, names: Collection[str]) -> None:
        """Colour the named obstacles red (collisions), the others back to normal."""
        wanted = frozenset(names)
        if wanted == self._highlighted:
            return
        self._highlighted = wanted
        with self.server.atomic():
            for kind, handle in self.obstacle_batches.items():
                colours = np.tile(
                    np.array(OBSTACLE_COLOUR, np.uint8), (len(handle.batched_positions), 1)
                )
                hit = [n in wanted for n in self.obstacle_names[kind]]
                colours[np.asarray(hit, dtype=bool)] = COLLISION_COLOUR
                handle.batched_colors = colours

    @property
    def highlighted(self) -> frozenset[str]:
        """Names of the obstacles drawn red."""
        return self._highlighted

    def _clear(self) -> None:
        for handle in self._handles:
            handle.remove()
        self._handles.clear()
        self.obstacle_names.clear()
        self.obstacle_batches.clear()
        self._highlighted = frozenset()

    def _draw_shapes(self, shapes: Sequence[Shape], *, obstacles: bool) -> None:
        group = "obstacles" if obstacles else "objects"
        for kind, (positions, wxyzs, scales, names) in _instances(shapes).items():
            mesh = _MESHES[kind]
            if obstacles:
                colours = np.tile(np.array(OBSTACLE_COLOUR, np.uint8), (len(names), 1))
                opacity = OBSTACLE_OPACITY
            else:
                # A mount grey, the rest (things to pick) in a bright colour.
                colours = np.array(
                    [MOUNT_COLOUR if "mount" in n else OBJECT_COLOUR for n in names],
                    dtype=np.uint8,
                )
                opacity = 1.0
            handle = self.server.scene.add_batched_meshes_simple(
                f"{ROOT}/{group}/{kind}",
                np.asarray(mesh.vertices),
                np.asarray(mesh.faces),
                batched_wxyzs=wxyzs,
                batched_positions=positions,
                batched_scales=scales,
                batched_colors=colours,
                opacity=opacity,
                flat_shading=True,
                lod="off",
                cast_shadow=not obstacles,
                receive_shadow=True,
            )
            self._handles.append(handle)
            if obstacles:
                self.obstacle_names[kind] = list(names)
                self.obstacle_batches[kind] = handle

    def _draw_canvas(self, canvas: dict[str, NDArray[np.float64]]) -> None:
        corners = canvas_corners(canvas)
        scene = self.server.scene
        self._handles.append(
            scene.add_mesh_simple(
                f"{ROOT}/canvas/plane",
                corners,
                np.array([[0, 1, 2], [0, 2, 3]]),
                color=CANVAS_COLOUR,
                opacity=0.3,
                side="double",
            )
        )
        edges = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1)
        self._handles.append(
            scene.add_line_segments(
                f"{ROOT}/canvas/outline", edges, colors=(60, 60, 70), thickness=0.002
            )
        )

    def _draw_stage(self, max_insertion: float) -> None:
        """The base linear stage: a rail beside the arm's base along the insertion axis."""
        T = self.T_world_stage_base
        axis = T[:3, 2]
        down = np.array([0.0, 0.0, -1.0]) - axis[2] * axis  # world down, across the rail
        if np.linalg.norm(down) < 1e-6:
            down = T[:3, 1].copy()
        down /= np.linalg.norm(down)
        r = float(self.context.robot.radii.max())
        start, end = -0.06, max_insertion + 0.02
        centre = T[:3, 3] + 0.5 * (start + end) * axis + (1.6 * r) * down
        R = np.column_stack([np.cross(down, axis), down, axis])
        self._handles.append(
            self.server.scene.add_box(
                f"{ROOT}/stage/rail",
                color=STAGE_COLOUR,
                dimensions=(0.05, 0.015, end - start),
                wxyz=wxyz_from_matrices(R),
                position=centre,
            )
        )


def add_scene_obstacles(context: StudioContext) -> SceneObstacles:
    """Draw the studio's scene (``context.scene_name``) and mount its arm for it."""
    obstacles = SceneObstacles(context)
    try:
        obstacles.show(context.scene_name)
    except (KeyError, ValueError) as exc:  # keep serving the studio without the scene
        _log.error("scene %r not shown: %s", context.scene_name, exc)
    return obstacles
