import numpy as np
import pytest

from core import segment_transform
from core.grow import ArcPath, arc_transforms, inverted_s


def test_arc_transforms_match_segment_transform() -> None:
    for S, K, phi in [(0.1, 0.0, 0.3), (0.16, 4.9087, np.pi), (0.05, 12.0, -1.0), (0.2, 1e-9, 2.0)]:
        T = arc_transforms([S], [K], [phi])[0]
        np.testing.assert_allclose(T, segment_transform(S, K * S, phi), atol=1e-12)


def test_inverted_s_points_and_frames() -> None:
    path = inverted_s()
    assert path.n_segments == 3
    assert path.total_length == pytest.approx(0.48)
    np.testing.assert_allclose(path.points_at([0.0])[0], 0.0, atol=1e-15)
    frames = path.frames_at(path.boundaries)
    np.testing.assert_allclose(frames, path.segment_frames(), atol=1e-12)
    # Planar in x-z, first bend towards +x by K S = 45 degrees.
    assert np.allclose(path.points_at(np.linspace(0, 0.48, 20))[:, 1], 0.0, atol=1e-12)
    np.testing.assert_allclose(
        frames[1][:3, 2], [np.sin(np.pi / 4), 0, np.cos(np.pi / 4)], atol=1e-4
    )


def test_points_are_unit_speed() -> None:
    path = inverted_s()
    s = np.linspace(0, path.total_length, 2001)
    steps = np.linalg.norm(np.diff(path.points_at(s), axis=0), axis=1)
    assert steps.sum() == pytest.approx(path.total_length, rel=1e-5)


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ([[0.0, 1.0, 0.0]], "length"),
        ([[0.1, -1.0, 0.0]], "curvature"),
        ([[0.1, np.nan, 0.0]], "finite"),
    ],
)
def test_bad_paths_name_the_field(rows: list[list[float]], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        ArcPath.from_rows(rows)


def test_arc_length_outside_path_is_rejected() -> None:
    with pytest.raises(ValueError, match="arc lengths must"):
        inverted_s().points_at([0.6])
