"""The long-exposure trail: a glowing line where the measured tip was while the LED was on.

Drawn as line segments in chunks (only the newest chunk is re-sent as the trail grows): a wide
saturated halo and a thin near-white core just in front of it (towards the camera side), the
look of an LED streak on a long exposure.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Sequence

import numpy as np
import viser
from numpy.typing import ArrayLike, NDArray

HALO_COLOUR = (255, 0, 190)
CORE_COLOUR = (255, 215, 250)
HALO_THICKNESS = 0.006
"""Halo width (m, world units)."""
CORE_THICKNESS = 0.0018
"""Core width (m)."""
HALO_LIFT = 0.010
"""How far the trail is drawn in front of the measured tip, towards the camera side (m): the
tip's end plate (radius 4 cm) lies in the drawing plane and would hide the trail near the tip.
Seen from the camera side (the long-exposure view) the offset is invisible."""
CORE_LIFT = 0.0115
"""The core sits just in front of the halo (m)."""


class LedTrail:
    """A growing polyline of LED-on tip positions (robot base frame, m).

    Args:
        server: The viser server.
        name: Scene node prefix (under the robot's base frame, e.g. ``/robot/led/trail``).
        toward_camera: Unit vector (3,) towards the camera side (the LED direction).
        chunk: Segments per scene node.
        push_period: Least time between re-sends of the newest chunk (s).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        name: str,
        *,
        toward_camera: ArrayLike,
        chunk: int = 256,
        push_period: float = 0.1,
    ) -> None:
        self.server = server
        self.name = name
        self.chunk = int(chunk)
        self.push_period = float(push_period)
        toward = np.asarray(toward_camera, dtype=float)
        self._halo_lift, self._core_lift = HALO_LIFT * toward, CORE_LIFT * toward
        self._lock = threading.Lock()
        self._points: list[NDArray[np.float64]] = []  # every LED-on point
        self._starts: list[int] = []  # index in _points of each line's first point
        self._segments: list[NDArray[np.float64]] = []  # (2, 3) each
        self._previous: NDArray[np.float64] | None = None  # last point if the LED was on
        self._nodes: list[tuple[viser.LineSegmentsHandle, viser.LineSegmentsHandle]] = []
        self._sent = 0  # segments already drawn in closed chunks
        self._last_push = -np.inf
        self._dirty = False
        self._visible = True

    def set_toward_camera(self, toward_camera: ArrayLike) -> None:
        """Clear the trail and lift the next one along ``toward_camera`` (3,) (a new plane)."""
        self.clear()
        toward = np.asarray(toward_camera, dtype=float)
        self._halo_lift, self._core_lift = HALO_LIFT * toward, CORE_LIFT * toward

    @property
    def points(self) -> NDArray[np.float64]:
        """LED-on tip positions (M, 3) (m), in order."""
        with self._lock:
            return np.array(self._points, dtype=float).reshape(-1, 3)

    def lines(self) -> list[NDArray[np.float64]]:
        """The trail as its lines (M_i, 3) (m): a line ends where the LED went off."""
        with self._lock:
            points = np.array(self._points, dtype=float).reshape(-1, 3)
            starts = list(self._starts)
        return [part for part in np.split(points, starts[1:]) if len(part)]

    def set_lines(self, lines: Sequence[ArrayLike]) -> None:
        """Replace the trail with ``lines`` (M_i, 3) (m) (e.g. a kept session's)."""
        self.clear()
        for line in lines:
            for point in np.asarray(line, dtype=float).reshape(-1, 3):
                self.add(point, led=True)
            self.break_line()
        self.push(force=True)

    @property
    def segment_count(self) -> int:
        """Number of drawn segments."""
        with self._lock:
            return len(self._segments)

    @property
    def visible(self) -> bool:
        """Whether the trail is shown."""
        return self._visible

    def add(self, position: ArrayLike, *, led: bool) -> None:
        """Record the tip at ``position`` (3,) (m); only LED-on samples leave a trace."""
        p = np.asarray(position, dtype=float).reshape(3)
        with self._lock:
            if not led:
                self._previous = None
                return
            if self._previous is None:
                self._starts.append(len(self._points))
            self._points.append(p)
            if self._previous is not None:
                self._segments.append(np.stack([self._previous, p]))
                self._dirty = True
            self._previous = p
        self.push()

    def break_line(self) -> None:
        """Start a new line at the next LED-on sample (e.g. after a pause)."""
        with self._lock:
            self._previous = None

    def push(self, *, force: bool = False) -> None:
        """Send new segments to the browsers (at most every ``push_period`` unless forced)."""
        now = time.monotonic()
        with self._lock:
            if not self._dirty or (not force and now - self._last_push < self.push_period):
                return
            self._last_push = now
            self._dirty = False
            total = len(self._segments)
            for index in range(self._sent // self.chunk, -(-total // self.chunk)):
                part = self._segments[index * self.chunk : (index + 1) * self.chunk]
                self._draw(index, np.array(part))
            self._sent = (total // self.chunk) * self.chunk  # full chunks are final

    def _draw(self, index: int, segments_m: NDArray[np.float64]) -> None:
        halo_points = (segments_m + self._halo_lift).astype(np.float32)
        core_points = (segments_m + self._core_lift).astype(np.float32)
        with self.server.atomic():
            if index < len(self._nodes):
                halo, core = self._nodes[index]
                halo.points = halo_points
                core.points = core_points
                return
            scene = self.server.scene
            halo = scene.add_line_segments(
                f"{self.name}/{index}/halo",
                halo_points,
                HALO_COLOUR,
                thickness=HALO_THICKNESS,
                visible=self._visible,
            )
            core = scene.add_line_segments(
                f"{self.name}/{index}/core",
                core_points,
                CORE_COLOUR,
                thickness=CORE_THICKNESS,
                visible=self._visible,
            )
            self._nodes.append((halo, core))

    def clear(self) -> None:
        """Forget and remove the whole trail."""
        with self._lock:
            nodes, self._nodes = self._nodes, []
            self._points, self._segments, self._starts = [], [], []
            self._previous, self._sent, self._dirty = None, 0, False
            with self.server.atomic():
                for halo, core in nodes:
                    halo.remove()
                    core.remove()

    def set_visible(self, visible: bool) -> None:
        """Show or hide the trail (it keeps growing while hidden)."""
        with self._lock:
            self._visible = bool(visible)
            with self.server.atomic():
                for halo, core in self._nodes:
                    halo.visible = self._visible
                    core.visible = self._visible
