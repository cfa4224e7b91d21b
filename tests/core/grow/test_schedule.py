import numpy as np
import pytest

from core import Robot
from core.grow import ArcPath, desired_backbone, final_configuration, growth_schedule, inverted_s


def test_modules_grow_base_to_tip_one_after_another() -> None:
    schedule = growth_schedule(Robot(), inverted_s(), steps=25)
    L = schedule.lengths
    np.testing.assert_allclose(L[0], 0.08)
    np.testing.assert_allclose(L[-1], 0.16)
    assert np.all(np.diff(L, axis=0) >= -1e-15)
    # While module 2 grows, module 1 is already final and module 3 still compressed.
    growing2 = (L[:, 1] > 0.08 + 1e-9) & (L[:, 1] < 0.16 - 1e-9)
    assert growing2.any()
    assert np.allclose(L[growing2, 0], 0.16) and np.allclose(L[growing2, 2], 0.08)
    assert np.all(np.diff(schedule.tip_arc_length) > 0)


def test_stage_inserts_first_along_the_leading_straight() -> None:
    path = ArcPath.from_rows([[0.2, 0.0, 0.0], [0.16, 4.0, 0.0], [0.16, 4.0, 1.0], [0.16, 0.0, 0]])
    stage, lengths = final_configuration(Robot(), path, base_stage=0.3)
    assert stage == pytest.approx(0.2)
    np.testing.assert_allclose(lengths, 0.16)
    schedule = growth_schedule(Robot(), path, steps=11, base_stage=0.3)
    assert schedule.stage[0] == 0.0 and schedule.stage[-1] == pytest.approx(0.2)
    first_growth = np.flatnonzero(schedule.lengths[:, 0] > 0.08 + 1e-12)[0]
    assert schedule.stage[first_growth] == pytest.approx(0.2)


def test_paths_the_arm_cannot_cover_are_rejected() -> None:
    with pytest.raises(ValueError, match="shorter than the compressed arm"):
        final_configuration(Robot(), ArcPath.from_rows([[0.1, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="exceeds"):
        final_configuration(Robot(), ArcPath.from_rows([[0.7, 0.0, 0.0]]))
    with pytest.raises(ValueError, match="steps"):
        growth_schedule(Robot(), inverted_s(), steps=1)


def test_desired_backbone_is_on_the_path_at_equal_arc_length() -> None:
    path = inverted_s()
    pts = desired_backbone(path, 0.0, np.array([0.16, 0.16, 0.16]), points_per_module=10)
    assert pts.shape == (31, 3)
    np.testing.assert_allclose(pts[-1], path.points_at([0.48])[0], atol=1e-12)
    np.testing.assert_allclose(pts[10], path.points_at([0.16])[0], atol=1e-12)
