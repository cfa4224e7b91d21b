import pytest

from app.job_kind_grow import grow_job, sweep_job, sweep_result_png
from app.plots_grow import sweep_png
from core import Robot
from core.grow_sweep import sweep_min_module_length

PATH = [
    {"length": 0.16, "curvature": 4.9087, "direction": 0.0},
    {"length": 0.16, "curvature": 4.9087, "direction": 3.141592653589793},
    {"length": 0.16, "curvature": 4.9087, "direction": 3.141592653589793},
]


def test_grow_job_reports_progress_and_steps() -> None:
    seen: list[float] = []
    out = grow_job({"path": PATH, "steps": 8}, seen.append)
    assert seen[0] == 0.0 and seen[-1] == 1.0
    assert len(out["steps"]) == 8
    assert {"modules", "tendons", "tip_error", "path_error", "solve_time"} <= set(out["steps"][0])


def test_sweep_job_and_bad_params() -> None:
    out = sweep_job({"values": [0.08, 0.02], "methods": ["heuristic"], "steps": 10}, lambda f: None)
    assert out["values"] == [0.08, 0.02]
    assert out["tip_error"]["heuristic"][0] > out["tip_error"]["heuristic"][1]
    assert sweep_result_png(out)[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="unknown keys"):
        grow_job({"path": PATH, "stepz": 3}, lambda f: None)
    with pytest.raises(ValueError, match=r"path\[0\]"):
        grow_job({"path": [{"length": 0.1}]}, lambda f: None)
    with pytest.raises(ValueError, match="parameter"):
        sweep_job({"parameter": "colour"}, lambda f: None)


def test_sweep_png_is_a_png() -> None:
    sweep = sweep_min_module_length(
        Robot(), min_lengths=[0.08, 0.04], methods=("heuristic",), steps=8
    )
    png = sweep_png([sweep])
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
