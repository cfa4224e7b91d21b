"""The studio's work document: a file kept with another name of the curve bounds still loads."""

from __future__ import annotations

import pytest

from app.schemas.studio_work import StudioWork, parse_work, work_to_json


@pytest.mark.parametrize("name", ["paper", "seed"])
def test_a_kept_curve_with_another_name_of_path_arcs_loads_as_path_arcs(name: str) -> None:
    document = StudioWork().model_dump(mode="json")
    document["curve"]["bounds"] = name
    work = parse_work(document)
    assert work.curve.bounds == "path_arcs"
    assert parse_work(work_to_json(work)).curve.bounds == "path_arcs"  # saved by its name
