"""A ``workspace`` job's result as files: NPZ arrays, a PLY point cloud and a PNG projection."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from app.workspace.colours import scale_colours
from core.workspace import DEXTERITY_UNITS


def _arrays(result: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    points = np.asarray(result["points"], dtype=float).reshape(-1, 3)
    return points, np.asarray(result["dexterity"], dtype=float).reshape(-1)


def workspace_npz(result: dict[str, Any]) -> bytes:
    """NPZ: ``points`` (K, 3) voxel centres (m), ``dexterity`` (K,) (m/m), ``count`` (K,),
    ``shell`` (K,) bool, and the scalars ``voxel_size`` (m), ``samples``, ``target``, ``axis``."""
    points, dexterity = _arrays(result)
    out = io.BytesIO()
    np.savez_compressed(
        out,
        points=points,
        dexterity=dexterity,
        count=np.asarray(result["count"], dtype=np.int64),
        shell=np.asarray(result["shell"], dtype=bool),
        voxel_size=np.float64(result["voxel_size"]),
        samples=np.int64(result["samples"]),
        reachable=np.int64(result["reachable"]),
        target=np.array(result["target"]),
        axis=np.asarray(result["axis"] if result["axis"] is not None else [np.nan] * 3),
    )
    return out.getvalue()


def workspace_ply(result: dict[str, Any]) -> bytes:
    """Binary PLY of the voxel centres (m, base frame), coloured by dexterity, with the
    dexterity (m/m) and sample count as extra vertex properties."""
    points, dexterity = _arrays(result)
    count = np.asarray(result["count"], dtype=np.int32)
    low, high = (float(dexterity.min()), float(dexterity.max())) if len(dexterity) else (0, 1)
    rgb = scale_colours(dexterity, low=low, high=high)
    vertex = np.dtype(
        [
            ("x", "<f4"),
            ("y", "<f4"),
            ("z", "<f4"),
            ("red", "u1"),
            ("green", "u1"),
            ("blue", "u1"),
            ("dexterity", "<f4"),
            ("count", "<i4"),
        ]
    )
    table = np.empty(len(points), dtype=vertex)
    table["x"], table["y"], table["z"] = points.T
    table["red"], table["green"], table["blue"] = rgb.T
    table["dexterity"], table["count"] = dexterity, count
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"comment origami studio workspace, target {result['target']}, base frame, metres\n"
        f"comment dexterity: smallest singular value of the position Jacobian ({DEXTERITY_UNITS})\n"
        f"element vertex {len(points)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        "property uchar red\nproperty uchar green\nproperty uchar blue\n"
        "property float dexterity\nproperty int count\nend_header\n"
    )
    return header.encode("ascii") + table.tobytes()


def workspace_png(result: dict[str, Any]) -> bytes:
    """Top (x-y) and side (x-z) projections, each pixel the best dexterity along the view."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    points, dexterity = _arrays(result)
    size = float(result["voxel_size"])
    fig = Figure(figsize=(10.0, 4.8), layout="constrained")
    axes = fig.subplots(1, 2)
    low, high = (float(dexterity.min()), float(dexterity.max())) if len(dexterity) else (0, 1)
    image = None
    for ax, (a, b), title in zip(
        axes, ((0, 1), (0, 2)), ("top view (x-y)", "side view (x-z)"), strict=True
    ):
        ax.set_title(title)
        ax.set_xlabel("xyz"[a] + " (m)")
        ax.set_ylabel("xyz"[b] + " (m)")
        ax.set_aspect("equal")
        if len(points) == 0:
            continue
        ia = np.floor(points[:, a] / size).astype(int)
        ib = np.floor(points[:, b] / size).astype(int)
        ia0, ib0 = ia.min(), ib.min()
        grid = np.full((ib.max() - ib0 + 1, ia.max() - ia0 + 1), -np.inf)
        np.maximum.at(grid, (ib - ib0, ia - ia0), dexterity)
        grid[~np.isfinite(grid)] = np.nan
        extent = (ia0 * size, (ia.max() + 1) * size, ib0 * size, (ib.max() + 1) * size)
        image = ax.imshow(grid, origin="lower", extent=extent, cmap="viridis", vmin=low, vmax=high)
    if image is not None:
        fig.colorbar(image, ax=list(axes), label=f"best dexterity ({DEXTERITY_UNITS})")
    fig.suptitle(
        f"Reachable workspace, target {result['target']}: {result['reachable']} of "
        f"{result['samples']} samples, {result['volume'] * 1e3:.2f} litres"
    )
    out = io.BytesIO()
    fig.savefig(out, format="png", dpi=90)
    return out.getvalue()
