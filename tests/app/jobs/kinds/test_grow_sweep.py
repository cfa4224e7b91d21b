"""The grow_sweep job kind: the paper's Fig. 7A sweep and its PNG."""

import pytest

from app.grow import sweep_png
from app.jobs.kinds.grow_sweep import sweep_job, sweep_result_png
from core import Robot
from core.errors import InvalidInput
from core.grow import sweep_min_module_length


def test_sweep_job_and_bad_params() -> None:
    out = sweep_job({"values": [0.08, 0.02], "methods": ["heuristic"], "steps": 10}, lambda f: None)
    assert out["values"] == [0.08, 0.02]
    assert out["tip_error"]["heuristic"][0] > out["tip_error"]["heuristic"][1]
    assert sweep_result_png(out)[:4] == b"\x89PNG"
    with pytest.raises(InvalidInput, match="parameter") as bad:
        sweep_job({"parameter": "colour"}, lambda f: None)
    assert bad.value.field == "parameter"


def test_sweep_png_is_a_png() -> None:
    sweep = sweep_min_module_length(
        Robot(), min_lengths=[0.08, 0.04], methods=("heuristic",), steps=8
    )
    png = sweep_png([sweep])
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
