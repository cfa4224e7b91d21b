"""Live uPlot chart of the 3N tendon extensions, commanded and measured, over a time window.

Line colours follow the studio's colour key (:mod:`app.studio.colour_key`), the same as the 3D
tendons; the legend names every line ("m2 t3": module 2, tendon 3).
"""

from __future__ import annotations

import collections
import threading

import numpy as np
import viser
from numpy.typing import NDArray
from viser import uplot

from app.studio.colour_key import ColourKey, hex_colour, tendon_colours, tendon_name
from core.robot import Robot

X_LABEL = "time (s, 0 = now)"
Y_LABEL = "extension (mm)"


class TendonChart:
    """A rolling window of tendon extensions drawn with uPlot (mm over seconds).

    Args:
        gui: Where to add the chart (a folder of the shared GUI).
        robot: The robot (3N series each for commanded and measured).
        key: What a line's hue stands for (tendon or module); see :meth:`set_key`.
        window: Seconds of history shown.
        push_rate_hz: How often the chart data are re-sent to browsers.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        robot: Robot,
        *,
        key: ColourKey = "tendon",
        window: float = 6.0,
        push_rate_hz: float = 2.0,
    ) -> None:
        self.robot = robot
        self.window = float(window)
        self._push_period = 1.0 / push_rate_hz
        self._last_push = -np.inf
        self._last_change = -np.inf
        self._lock = threading.Lock()
        self._samples: collections.deque[tuple[float, NDArray, NDArray]] = collections.deque()
        n = robot.n_tendons
        self.key: ColourKey = key
        empty = tuple(np.zeros(2) for _ in range(1 + 2 * n))
        self.handle = server.gui.add_uplot(
            data=empty,
            series=self._series(key),
            title=f"Tendon {Y_LABEL} vs {X_LABEL}: dashed commanded, solid measured",
            scales={
                "x": {"time": False, "auto": True},
                "y": {"range": (0.0, 1e3 * float(robot.tendon_upper.max()))},
            },
            axes=({"label": X_LABEL}, {"label": Y_LABEL}),
            legend={"show": True, "live": False},
            aspect=1.2,
        )

    def _series(self, key: ColourKey) -> tuple[uplot.Series, ...]:
        colours = tendon_colours(self.robot.n_modules, key)
        series: list[uplot.Series] = [{"label": X_LABEL}]
        for kind, dash in (("cmd", (4.0, 3.0)), ("meas", None)):
            for k, rgb in enumerate(colours):
                entry: uplot.Series = {
                    "label": f"{tendon_name(k)} {kind}",
                    "stroke": hex_colour(rgb),
                    "width": 1.0 if dash else 1.5,
                }
                if dash:
                    entry["dash"] = dash
                series.append(entry)
        return tuple(series)

    def set_key(self, key: ColourKey) -> None:
        """Recolour the lines: hue by tendon index or by module (the 3D tendons do the same)."""
        if key != self.key:
            self.key = key
            self.handle.series = self._series(key)

    def stroke_of(self, k: int, *, measured: bool = True) -> str:
        """The chart's line colour (``#rrggbb``) of tendon k = 3 i + j."""
        offset = 1 + (self.robot.n_tendons if measured else 0)
        return str(self.handle.series[offset + k].get("stroke", ""))

    def add(self, t: float, commanded: NDArray[np.float64], measured: NDArray[np.float64]) -> None:
        """Record one sample (time s, tendons (N, 3) m) and re-send the chart if due.

        Once nothing has moved for a whole window the chart stops being re-sent: redrawing
        uPlot costs the browser more than anything else on the page.
        """
        sample = (t, commanded.reshape(-1).copy(), measured.reshape(-1).copy())
        with self._lock:
            if self._samples:
                _, last_cmd, last_meas = self._samples[-1]
                if not (
                    np.array_equal(last_cmd, sample[1]) and np.array_equal(last_meas, sample[2])
                ):
                    self._last_change = t
            else:
                self._last_change = t
            self._samples.append(sample)
            while self._samples and self._samples[0][0] < t - self.window:
                self._samples.popleft()
            due = (
                t - self._last_push >= self._push_period
                and self._last_push <= self._last_change + self.window
            )
            data = self._data(t) if due else None
            if due:
                self._last_push = t
        if data is not None:
            self.handle.data = data

    def _data(self, now: float) -> tuple[NDArray[np.float64], ...]:
        times = np.array([s[0] - now for s in self._samples])
        commanded = 1e3 * np.array([s[1] for s in self._samples])
        measured = 1e3 * np.array([s[2] for s in self._samples])
        return (times, *commanded.T, *measured.T)
