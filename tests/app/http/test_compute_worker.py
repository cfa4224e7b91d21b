"""Answers encoded in a compute worker are what FastAPI's response model would answer, and a
result the model refuses is a server error, never a 422 blaming the request."""

from __future__ import annotations

import json
from typing import Any

import pytest

from app.http.compute_worker import ResponseModelError, encode_json
from app.schemas.ik import FKResponse

pytestmark = pytest.mark.processes


def _fk_result(points: int) -> dict[str, Any]:
    return {
        "tip": {"position": [0.0, 0.0, 0.3], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 1]]},
        "arcs": [{"length": 0.1, "theta": 0.0, "phi": 0.0}] * 3,
        "backbone": [[0.0, 0.0, 0.01 * i] for i in range(points)],
    }


def _echo(value: Any) -> Any:
    return value


def test_the_encoded_answer_is_the_response_models_json() -> None:
    result = _fk_result(30)
    encoded = json.loads(encode_json(FKResponse, _echo, (result,), {}))
    expected = FKResponse.model_validate(result).model_dump(mode="json", by_alias=True)
    assert encoded == expected
    assert encoded["tip"]["rotation"][0] == [1.0, 0.0, 0.0]


def test_a_result_the_model_refuses_is_not_a_request_error() -> None:
    broken = {**_fk_result(3), "tip": "nowhere"}
    with pytest.raises(ResponseModelError, match="FKResponse") as caught:
        encode_json(FKResponse, _echo, (broken,), {})
    assert not isinstance(caught.value, ValueError)  # routes turn ValueError into 422


def test_errors_of_the_work_propagate_as_they_are() -> None:
    def fail() -> None:
        raise ValueError("target: out of reach")

    with pytest.raises(ValueError, match="out of reach"):
        encode_json(FKResponse, fail, (), {})
