"""The Fig. 7A sweep as a PNG (matplotlib, Agg backend): tip error and solve time per method."""

from __future__ import annotations

import io
from collections.abc import Sequence

import numpy as np

from core.errors import InvalidInput
from core.grow import GrowSweep

_ERROR_FLOOR_MM = 1e-4

_COLORS = {"heuristic": "tab:orange", "full": "tab:blue", "selective": "tab:green"}
_STYLE = {"path_arcs": "-", "physical": "--"}
_XLABEL = {
    "min_module_length": "minimum module length (mm)",
    "segment_length": "desired segment length (mm)",
}


def sweep_png(sweeps: Sequence[GrowSweep], *, title: str = "Grow-to-shape, inverted S") -> bytes:
    """PNG bytes: one column per swept parameter, rows tip error (mm) and solve time (µs).

    Solid lines are the paper's bounds, dashed the physical (tendon) bounds.
    """
    if not sweeps:
        raise InvalidInput("sweeps", "need at least one sweep")
    import matplotlib  # ~0.5 s to import: only when a plot is drawn

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    parameters = list(dict.fromkeys(s.parameter for s in sweeps))
    fig, axes = plt.subplots(2, len(parameters), figsize=(5.5 * len(parameters), 7), squeeze=False)
    for col, parameter in enumerate(parameters):
        ax_err, ax_time = axes[0, col], axes[1, col]
        for sweep in (s for s in sweeps if s.parameter == parameter):
            x = sweep.values * 1e3
            for method in sweep.methods:
                style = dict(
                    color=_COLORS.get(method),
                    linestyle=_STYLE[sweep.bounds],
                    marker="o",
                    markersize=3,
                    label=f"{method} ({sweep.bounds} bounds)",
                )
                ax_err.plot(x, np.maximum(sweep.tip_error[method] * 1e3, _ERROR_FLOOR_MM), **style)
                ax_time.plot(x, sweep.solve_time[method] * 1e6, **style)
        ax_err.set_ylabel(f"mean tip error (mm, log; floor {_ERROR_FLOOR_MM:g})")
        ax_err.set_yscale("log")
        ax_time.set_ylabel("mean solve time per step (µs)")
        ax_time.set_yscale("log")
        for ax in (ax_err, ax_time):
            ax.set_xlabel(_XLABEL[parameter])
            ax.grid(True, alpha=0.3)
        if parameter == "min_module_length":
            for ax in (ax_err, ax_time):
                ax.invert_xaxis()
        ax_err.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    plt.close(fig)
    return buffer.getvalue()
