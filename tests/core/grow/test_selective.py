import numpy as np

from core.grow import inverted_s, optimized_modules, straddling_modules


def test_only_modules_across_a_boundary_straddle() -> None:
    path = inverted_s()
    assert straddling_modules(path, 0.0, np.array([0.16, 0.16, 0.16])).tolist() == [False] * 3
    assert straddling_modules(path, 0.0, np.array([0.12, 0.08, 0.08])).tolist() == [
        False,
        True,
        False,
    ]
    assert optimized_modules(path, 0.0, np.array([0.16, 0.16, 0.16]), selective=False).all()
