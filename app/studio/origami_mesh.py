"""Geometry of the drawn arm: Yoshimura origami tubes, base block, end plates, tendons.

The arm body is one skinned mesh built once in a straight bind pose: each module is a closed,
folded Yoshimura-pattern tube (triangular facets between alternating mountain and valley
rings). Every mountain ring follows one bone; valley rings blend the two bones either side.
Per frame only the bone poses change (:func:`bone_transforms`), computed in closed form from
the constant-curvature arcs, so the tube bends along each arc and its rings spread or bunch
as the module extends or compresses.

Frames: everything is in the robot base frame (z along the unbent arm), metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from core.kinematics import arc_parameters
from core.robot import TENDONS_PER_MODULE, Robot

TENDON_ANGLES = 2.0 * np.pi * np.arange(TENDONS_PER_MODULE) / TENDONS_PER_MODULE
"""sigma_j of the three tendons of a module (rad), paper A1.3."""


@dataclass(frozen=True, eq=False)
class SkinnedArmMesh:
    """The arm body as a skinned mesh in its straight bind pose.

    Attributes:
        vertices: Bind-pose vertices (V, 3) (m).
        faces: Triangles (F, 3), outward-facing.
        skin_weights: Bone weights per vertex (V, B), rows sum to 1.
        bind_positions: Bone positions in the bind pose (B, 3) (m); bind rotations are identity.
        bone_module: Module index each bone rides on (B,).
        bone_fraction: Arc-length fraction in [0, 1] of each bone along its module (B,).
    """

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    skin_weights: NDArray[np.float64]
    bind_positions: NDArray[np.float64]
    bone_module: NDArray[np.int64]
    bone_fraction: NDArray[np.float64]

    @property
    def n_bones(self) -> int:
        """Number of bones B."""
        return len(self.bind_positions)


def yoshimura_tube(
    *, radius: float, length: float, sides: int = 6, folds: int = 6, valley_ratio: float = 0.8
) -> trimesh.Trimesh:
    """A closed Yoshimura-pattern tube from z = 0 to z = ``length`` (m).

    Args:
        radius: Circumradius of the mountain rings (m).
        length: Tube length (m).
        sides: Polygon sides of each ring (>= 3).
        folds: Number of fold layers (mountain-to-mountain) along the tube (>= 1).
        valley_ratio: Valley-ring radius as a fraction of ``radius``, in (0, 1].

    Returns:
        A watertight mesh with outward normals; vertices are ring by ring, base first, then the
        two cap centres (base, tip). Ring ``k`` (0..2*folds) has ``sides`` vertices; even rings
        are mountains, odd rings valleys turned by half a side.
    """
    if sides < 3 or folds < 1:
        raise ValueError(f"yoshimura_tube: need sides >= 3 and folds >= 1, got {sides}, {folds}")
    if not (radius > 0 and length > 0 and 0 < valley_ratio <= 1):
        raise ValueError("yoshimura_tube: radius and length must be > 0, valley_ratio in (0, 1]")
    n_rings = 2 * folds + 1
    k = np.arange(n_rings)
    angles = 2 * np.pi * np.arange(sides)[None, :] / sides + (k[:, None] % 2) * np.pi / sides
    radii = np.where(k % 2 == 0, radius, radius * valley_ratio)[:, None]
    ring_z = np.broadcast_to((length * k / (n_rings - 1))[:, None], angles.shape)
    rings = np.stack([radii * np.cos(angles), radii * np.sin(angles), ring_z], axis=-1)
    vertices = np.vstack([rings.reshape(-1, 3), [[0, 0, 0], [0, 0, length]]])
    i = np.arange(sides)
    nxt = (i + 1) % sides
    faces = []
    for ring in range(n_rings - 1):
        lo, hi = ring * sides, (ring + 1) * sides
        if ring % 2 == 0:  # mountain below, valley (turned +half side) above
            faces.append(np.stack([lo + i, lo + nxt, hi + i], axis=1))
            faces.append(np.stack([lo + nxt, hi + nxt, hi + i], axis=1))
        else:  # valley below, mountain above
            faces.append(np.stack([lo + i, lo + nxt, hi + nxt], axis=1))
            faces.append(np.stack([lo + i, hi + nxt, hi + i], axis=1))
    base_c, tip_c = n_rings * sides, n_rings * sides + 1
    top = (n_rings - 1) * sides
    faces.append(np.stack([np.full(sides, base_c), nxt, i], axis=1))
    faces.append(np.stack([np.full(sides, tip_c), top + i, top + nxt], axis=1))
    return trimesh.Trimesh(vertices=vertices, faces=np.vstack(faces), process=False)


def origami_arm_mesh(robot: Robot, *, sides: int = 6, folds: int = 5) -> SkinnedArmMesh:
    """The whole arm body as one skinned mesh, bind pose straight at mid extension.

    Bones sit on the mountain rings, ``N * folds + 1`` in all: bone 0 at the base, then
    ``folds`` per module at fractions 1/folds, ..., 1; a module's tip bone is also the base
    bone of the next module, so bone ``i * folds + k`` is at fraction ``k / folds`` of module i.
    """
    vertices, faces, weights_blocks = [], [], []
    n_bones = robot.n_modules * folds + 1
    bind = [[0.0, 0.0, 0.0]]
    bone_module, bone_fraction = [0], [0.0]
    z0 = 0.0
    offset = 0
    for m, module in enumerate(robot.modules):
        length = module.min_length + 0.5 * module.max_extension
        tube = yoshimura_tube(radius=module.radius, length=length, sides=sides, folds=folds)
        v = np.asarray(tube.vertices) + np.array([0.0, 0.0, z0])
        n_rings = 2 * folds + 1
        first_bone = m * folds
        w = np.zeros((len(v), n_bones))
        for ring in range(n_rings):
            rows = slice(ring * sides, (ring + 1) * sides)
            if ring % 2 == 0:
                w[rows, first_bone + ring // 2] = 1.0
            else:  # valley rings ride halfway between the mountain bones either side
                w[rows, first_bone + ring // 2] = 0.5
                w[rows, first_bone + ring // 2 + 1] = 0.5
        w[n_rings * sides, first_bone] = 1.0
        w[n_rings * sides + 1, first_bone + folds] = 1.0
        for k in range(1, folds + 1):
            bind.append([0.0, 0.0, z0 + length * k / folds])
            bone_module.append(m)
            bone_fraction.append(k / folds)
        vertices.append(v)
        faces.append(np.asarray(tube.faces) + offset)
        weights_blocks.append(w)
        offset += len(v)
        z0 += length
    return SkinnedArmMesh(
        vertices=np.vstack(vertices),
        faces=np.vstack(faces).astype(np.int64),
        skin_weights=np.vstack(weights_blocks),
        bind_positions=np.asarray(bind),
        bone_module=np.asarray(bone_module, dtype=np.int64),
        bone_fraction=np.asarray(bone_fraction),
    )


def _arc_transforms(arcs: NDArray[np.float64], fractions: NDArray[np.float64]) -> NDArray:
    """T_start_point (..., 4, 4) at arc-length ``fractions`` of arcs (..., 3) [S, theta, phi].

    A constant-curvature arc turns by u*theta about (-sin phi, cos phi, 0); written with
    sinc-type functions so it is exact and smooth through theta = 0.
    """
    S, theta, phi = arcs[..., 0] * fractions, arcs[..., 1] * fractions, arcs[..., 2]
    c, s = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    half = 0.5 * theta
    sinc = np.sinc(theta / np.pi)  # sin(theta) / theta
    versinc = np.sin(half) * np.sinc(half / np.pi)  # (1 - cos theta) / theta
    T = np.zeros((*S.shape, 4, 4))
    T[..., 0, 0] = c * c * ct + s * s
    T[..., 0, 1] = s * c * (ct - 1)
    T[..., 0, 2] = c * st
    T[..., 1, 0] = s * c * (ct - 1)
    T[..., 1, 1] = s * s * ct + c * c
    T[..., 1, 2] = s * st
    T[..., 2, 0] = -c * st
    T[..., 2, 1] = -s * st
    T[..., 2, 2] = ct
    T[..., 0, 3] = S * versinc * c
    T[..., 1, 3] = S * versinc * s
    T[..., 2, 3] = S * sinc
    T[..., 3, 3] = 1.0
    return T


def module_base_frames(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """T_base_module_i for i = 0..N (N + 1, 4, 4), like :func:`core.module_frames` (numpy)."""
    arcs = arc_parameters(robot, tendons)
    ends = _arc_transforms(arcs, np.ones(robot.n_modules))
    frames = np.empty((robot.n_modules + 1, 4, 4))
    frames[0] = np.eye(4)
    for i in range(robot.n_modules):
        frames[i + 1] = frames[i] @ ends[i]
    return frames


def ring_frames(robot: Robot, tendons: ArrayLike, *, fractions: ArrayLike) -> NDArray[np.float64]:
    """T_base_ring (N, M, 4, 4) at arc-length ``fractions`` (M,) along every module."""
    u = np.asarray(fractions, dtype=float)
    arcs = arc_parameters(robot, tendons)
    bases = module_base_frames(robot, tendons)[:-1]
    local = _arc_transforms(np.repeat(arcs[:, None, :], len(u), axis=1), u[None, :])
    return bases[:, None] @ local


def bone_transforms(robot: Robot, tendons: ArrayLike, mesh: SkinnedArmMesh) -> NDArray[np.float64]:
    """T_base_bone (B, 4, 4) of every bone of ``mesh`` for ``tendons`` (N, 3) (m)."""
    folds = (mesh.n_bones - 1) // robot.n_modules
    frames = ring_frames(robot, tendons, fractions=np.linspace(0.0, 1.0, folds + 1))
    return np.concatenate([frames[0, :1], frames[:, 1:].reshape(-1, 4, 4)])


def skin_vertices(mesh: SkinnedArmMesh, T_base_bone: NDArray[np.float64]) -> NDArray[np.float64]:
    """Linear-blend-skinned vertices (V, 3) (m) — what the browser draws for these bone poses."""
    local = mesh.vertices[None, :, :] - mesh.bind_positions[:, None, :]  # (B, V, 3)
    moved = np.einsum("bij,bvj->bvi", T_base_bone[:, :3, :3], local)
    moved += T_base_bone[:, None, :3, 3]
    return np.einsum("vb,bvi->vi", mesh.skin_weights, moved)


def tendon_segments(
    robot: Robot, tendons: ArrayLike, *, points_per_module: int = 8
) -> NDArray[np.float64]:
    """Line segments (S, 2, 3) (m) of every tendon from the base to its module's end plate.

    Tendon j of module i runs at radius r_i, angle sigma_j, through modules 0..i.
    """
    u = np.linspace(0.0, 1.0, points_per_module + 1)
    frames = ring_frames(robot, tendons, fractions=u)
    segments = []
    for i, module in enumerate(robot.modules):
        for sigma in TENDON_ANGLES:
            r = module.radius
            offset = np.array([r * np.cos(sigma), r * np.sin(sigma), 0.0, 1.0])  # homogeneous
            path = np.concatenate([frames[k, :-1] if k < i else frames[k] for k in range(i + 1)])
            points = (path @ offset)[:, :3]
            segments.append(np.stack([points[:-1], points[1:]], axis=1))
    return np.concatenate(segments)


def end_plate_mesh(robot: Robot, *, thickness: float = 0.003) -> trimesh.Trimesh:
    """An acrylic end plate: a thin disc centred on its module tip (m)."""
    radius = 1.12 * float(robot.radii.max())
    return trimesh.creation.cylinder(radius=radius, height=thickness, sections=32)


def base_parts(robot: Robot) -> dict[str, trimesh.Trimesh]:
    """The static base below z = 0: ``"pcb"`` board and ``"motors"`` (one per tendon) (m)."""
    r = float(robot.radii[0])
    side = 3.2 * r
    pcb = trimesh.creation.box(extents=(side, side, 0.006))
    pcb.apply_translation((0.0, 0.0, -0.004))
    motors = []
    n = robot.n_tendons
    for k in range(n):
        angle = 2 * np.pi * k / n
        motor = trimesh.creation.cylinder(radius=0.011, height=0.035, sections=20)
        motor.apply_translation((1.1 * r * np.cos(angle), 1.1 * r * np.sin(angle), -0.0245))
        motors.append(motor)
    block = trimesh.util.concatenate(motors)
    assert isinstance(block, trimesh.Trimesh)
    return {"pcb": pcb, "motors": block}
