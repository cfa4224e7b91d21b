import numpy as np
import pytest

from app.jobs.kinds.grow import grow_job
from core.errors import InvalidInput
from core.grow import inverted_s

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


def test_grow_job_refuses_bad_params_naming_the_field() -> None:
    with pytest.raises(InvalidInput, match="stepz") as unknown:
        grow_job({"path": PATH, "stepz": 3}, lambda f: None)
    assert unknown.value.field == "stepz"
    with pytest.raises(InvalidInput, match=r"path\[0\]") as missing:
        grow_job({"path": [{"length": 0.1}]}, lambda f: None)
    assert missing.value.root == "path"
    with pytest.raises(InvalidInput, match="steps"):
        grow_job({"path": PATH, "steps": 5000}, lambda f: None)


def test_grow_job_takes_centreline_points_instead_of_a_path() -> None:
    path = inverted_s()
    points = path.points_at(np.linspace(0.0, path.total_length, 40)).tolist()
    # The inverted S bends more than the modules can: "free" bounds grow along it anyway ...
    out = grow_job({"points": points, "steps": 6, "bounds": "free"}, lambda f: None)
    assert not out["fit"]["within_limits"] and out["bounds"] == "free"
    assert len(out["path"]) == len(out["fit"]["arcs"])
    assert out["steps"][-1]["tip_error"] < 1e-3
    # ... "physical" bounds refuse it with the reason.
    with pytest.raises(InvalidInput) as info:
        grow_job({"points": points, "steps": 6}, lambda f: None)
    assert info.value.field == "points" and "bends too tightly" in str(info.value)
    with pytest.raises(InvalidInput) as info:
        grow_job({"points": points, "path": PATH}, lambda f: None)
    assert info.value.field == "points" and "not both" in str(info.value)
    with pytest.raises(InvalidInput) as info:
        grow_job({"steps": 6}, lambda f: None)
    assert info.value.field == "points"
    with pytest.raises(InvalidInput) as info:
        grow_job({"points": [[0, 0, 0.3], [0, 0, 0.9]]}, lambda f: None)
    assert info.value.field == "points" and "too long" in str(info.value)
