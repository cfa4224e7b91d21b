import json

import numpy as np
import pytest

from app.grow.polyline_file import parse_polyline
from core.errors import InvalidInput


def test_csv_with_a_header_and_json_lists_give_the_same_points() -> None:
    rows = [[0.0, 0.0, 0.1], [0.01, 0.0, 0.2], [0.03, 0.01, 0.3]]
    csv = "x,y,z\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n"
    np.testing.assert_allclose(parse_polyline("line.csv", csv.encode()), rows)
    np.testing.assert_allclose(parse_polyline("line.json", json.dumps(rows).encode()), rows)
    wrapped = json.dumps({"points": rows}).encode()
    np.testing.assert_allclose(parse_polyline("line.txt", wrapped), rows)


def test_a_scene_files_path_is_sampled_along_its_arcs() -> None:
    scene = {"name": "s", "path": [{"length": 0.3, "curvature": 0.0, "direction": 0.0}]}
    points = parse_polyline("scene.json", json.dumps(scene).encode())
    np.testing.assert_allclose(points[0], 0.0)
    np.testing.assert_allclose(points[-1], [0.0, 0.0, 0.3], atol=1e-12)
    assert len(points) == 61  # every 5 mm


@pytest.mark.parametrize(
    ("name", "data", "says"),
    [
        ("a.csv", b"1,2\n", "2 values"),
        ("a.csv", b"0,0,0\n1,x,2\n", "not numbers"),
        ("a.json", b"[[0, 0", "not valid JSON"),
        ("a.json", b'{"other": 1}', "points"),
        ("a.json", b"[[0, 0, NaN]]", "finite"),
        ("a.csv", b"\xff\xfe", "UTF-8"),
    ],
)
def test_bad_files_name_the_file_field(name: str, data: bytes, says: str) -> None:
    with pytest.raises(InvalidInput) as info:
        parse_polyline(name, data)
    assert info.value.field == "file" and says in str(info.value)
