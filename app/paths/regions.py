"""The reachable region of a drawing plane, sampled once per machine.

:func:`core.paths.reachable_region` solves position + axis IK at a few hundred grid points
(about 0.4 s for the default robot on a quiet 2-core machine); its result depends only on the
robot, the plane, the grid and the numerics. :func:`stored_reachable_region` keeps it beside the
compiled kernels (``ORIGAMI_KERNEL_CACHE``, ``off`` disables it), keyed like a kernel (the
robot, the plane, the grid, the package, core's sources, casadi, the compiler), so every later
process loads it in milliseconds. A file that does not match its key is sampled again and
replaced.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

# The LED plan's whole-trajectory solve needs scipy's sparse solver (~0.5 s to import): import
# it with the LED-path code, not on the first plan.
import scipy.sparse.linalg  # noqa: F401

from core.kernel_cache import cache_directory, kernel_key
from core.paths import DrawingPlane, ReachableRegion, reachable_region
from core.robot import Robot, robot_to_dict

log = logging.getLogger(__name__)

_PREFIX = "reachable_region-"
_loaded: dict[str, ReachableRegion] = {}
"""Regions this process has sampled or loaded, by file."""


def _key(robot: Robot, plane: DrawingPlane, spacing: float, extent: float | None) -> str:
    spec = {
        "robot": robot_to_dict(robot),
        "plane": [*plane.origin.tolist(), *plane.normal.tolist(), *plane.up.tolist()],
        "spacing": float(spacing),
        "extent": None if extent is None else float(extent),
    }
    return json.dumps(kernel_key("reachable_region", spec), sort_keys=True)


def _load(path: Path, key: str, plane: DrawingPlane) -> ReachableRegion | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key:
                raise ValueError("key mismatch")
            u, v = data["u"].astype(np.float64), data["v"].astype(np.float64)
            reachable = data["reachable"].astype(bool)
            rectangle = tuple(float(x) for x in data["rectangle"])
            spacing = float(data["spacing"])
        if reachable.shape != (v.size, u.size) or len(rectangle) != 4:
            raise ValueError("inconsistent shapes")
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError) as exc:
        log.warning("reachable region %s is unreadable (%s): sampling it again", path.name, exc)
        return None
    reachable.setflags(write=False)
    return ReachableRegion(
        plane=plane,
        u=u,
        v=v,
        reachable=reachable,
        rectangle=rectangle,  # type: ignore[arg-type]
        spacing=spacing,
    )


def _store(path: Path, key: str, region: ReachableRegion) -> None:
    arrays: dict[str, Any] = {
        "key": np.array(key),
        "u": region.u,
        "v": region.v,
        "reachable": region.reachable,
        "rectangle": np.array(region.rectangle, dtype=np.float64),
        "spacing": np.array(region.spacing),
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".build-", suffix=".npz", dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)  # atomic: a concurrent reader sees the old file or the new one
    except OSError as exc:
        log.warning("cannot store the reachable region in %s: %s", path.parent, exc)


def stored_reachable_region(
    robot: Robot,
    plane: DrawingPlane,
    *,
    spacing: float = 0.02,
    extent: float | None = None,
) -> ReachableRegion:
    """:func:`core.paths.reachable_region`, loaded from the cache directory when it was sampled
    before (on this machine, with the same numerics); same arguments, same result.

    Raises:
        InvalidInput: ``spacing`` or ``extent`` out of range (from the sampler).
    """
    directory = cache_directory()
    if directory is None:
        return reachable_region(robot, plane, spacing=spacing, extent=extent)
    key = _key(robot, plane, spacing, extent)
    path = directory / f"{_PREFIX}{hashlib.sha256(key.encode()).hexdigest()[:24]}.npz"
    region = _loaded.get(str(path))
    if region is not None:
        return region
    region = _load(path, key, plane)
    if region is None:
        region = reachable_region(robot, plane, spacing=spacing, extent=extent)
        _store(path, key, region)
    if len(_loaded) >= 16:
        _loaded.pop(next(iter(_loaded)))
    _loaded[str(path)] = region
    return region
