import numpy as np
import pytest

from core import Robot
from core.grow import sweep_min_module_length, sweep_segment_length


def test_min_length_sweep_reproduces_the_seed_trend() -> None:
    sweep = sweep_min_module_length(Robot(), min_lengths=[0.08, 0.04, 0.01], steps=20)
    h, f, s = (sweep.tip_error[m] for m in ("heuristic", "full", "selective"))
    assert np.all(np.diff(h) < 0)  # falls with the minimum length ...
    assert h[-1] - f[-1] < 0.2 * (h[0] - f[0])  # ... towards full optimization's
    assert np.all(s <= h + 1e-9)
    assert sweep.values.tolist() == [0.08, 0.04, 0.01]


def test_segment_length_sweep_runs_and_rejects_bad_values() -> None:
    sweep = sweep_segment_length(
        Robot(), segment_lengths=[0.16, 0.32], methods=("heuristic",), steps=10
    )
    assert sweep.tip_error["heuristic"].shape == (2,)
    with pytest.raises(ValueError, match="segment_lengths"):
        sweep_segment_length(Robot(), segment_lengths=[-1.0])
