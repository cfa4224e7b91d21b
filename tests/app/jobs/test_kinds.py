"""Job kinds in-process: chunk plans are fixed by the params, chunks combine into the same
result as the endpoints, and a one-function kind is one entry."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from job_testing import pick_and_place_target_dicts

from app.ik.trajectories import solve_trajectory_request
from app.jobs.array_result import arrays_of_npz, joined_arrays, npz_bytes
from app.jobs.kind import CHUNK_TARGETS, ArrayJobKind, JsonJobKind, single_step_kind
from app.jobs.kinds import IK_BATCH
from app.jobs.kinds.ik_batch import result_arrays
from app.jobs.registry import JOB_KINDS
from app.jobs.worker import execute_chunk
from app.schemas.ik import TrajectoryRequest
from app.schemas.ik_results import batch_arrays, solutions_arrays, target_arrays, target_from_dict
from core import Robot, TargetBatch, robot_to_dict, solve_ik, solve_ik_batch

ROBOT = Robot()
ROBOT_JSON = json.dumps(robot_to_dict(ROBOT))


def test_every_kind_is_registered_by_name() -> None:
    assert {"ik_batch", "ik_trajectory", "sweep"} <= set(JOB_KINDS)
    assert all(name == kind.name for name, kind in JOB_KINDS.items())


def test_ik_batch_chunks_equal_solve_ik_and_combine_in_order() -> None:
    targets = pick_and_place_target_dicts(ROBOT, steps=CHUNK_TARGETS + 7)
    params = {"targets": targets, "method": "cost3", "initial_tendons": None, "options": None}
    payloads = IK_BATCH.plan(ROBOT, params)
    assert [len(p["target_arrays"]["positions"]) for p in payloads] == [CHUNK_TARGETS, 7]
    chunks = [execute_chunk("ik_batch", ROBOT_JSON, p, None) for p in payloads]
    assert all(isinstance(c, bytes) for c in chunks)  # NPZ arrays, not JSON text
    assert IK_BATCH.json_of_arrays is not None
    shown = [result_arrays(ROBOT, arrays_of_npz(c)) for c in chunks if isinstance(c, bytes)]
    results = IK_BATCH.json_of_arrays(joined_arrays(shown))["results"]
    assert len(results) == len(targets)
    for i in (0, CHUNK_TARGETS, len(targets) - 1):
        expected = solve_ik(ROBOT, target_from_dict(targets[i]))
        assert np.allclose(results[i]["tendons"], expected.tendons, atol=1e-12)
        assert results[i]["status"] == expected.status


def test_ik_batch_chunks_of_arrays_and_of_target_dicts_give_the_same_solutions() -> None:
    targets = pick_and_place_target_dicts(ROBOT, steps=40)
    params = {"targets": targets, "method": "cost3", "initial_tendons": None, "options": None}
    (arrays,) = IK_BATCH.plan(ROBOT, params)
    assert "targets" not in arrays
    np.testing.assert_array_equal(arrays["target_arrays"]["axes"][3], targets[3]["axis"])
    dicts = {**{k: v for k, v in arrays.items() if k != "target_arrays"}, "targets": targets}
    a, b = (arrays_of_npz(execute_chunk("ik_batch", ROBOT_JSON, p, None)) for p in (arrays, dicts))  # type: ignore[arg-type]
    for name in a:
        if name != "solve_time":
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def _same_bits(shown: dict[str, np.ndarray], whole: dict[str, np.ndarray]) -> None:
    assert list(shown) == list(whole)
    for name, array in whole.items():
        if name == "solve_time":  # the clock's
            continue
        assert shown[name].tolist() == array.tolist(), name
        if array.dtype.kind == "f":
            assert shown[name].tobytes() == array.tobytes(), name


def test_ik_batch_chunks_store_less_and_give_every_value_back() -> None:
    targets = pick_and_place_target_dicts(ROBOT, steps=30)
    targets[4] = {"position": [0.0, 0.0, 9.0], "axis": [0.0, 0.0, 1.0]}  # beyond reach
    params = {"targets": targets, "method": "cost3"}
    (payload,) = IK_BATCH.plan(ROBOT, params)
    stored = execute_chunk("ik_batch", ROBOT_JSON, payload, None)
    assert isinstance(stored, bytes)
    arrays = target_arrays(targets)
    assert arrays is not None
    batch = solve_ik_batch(ROBOT, TargetBatch(**arrays), method="cost3")
    whole = batch_arrays(ROBOT, batch)
    assert len(stored) < 0.7 * len(npz_bytes(whole))  # the job database's share
    shown = result_arrays(ROBOT, arrays_of_npz(stored))
    assert set(shown["status"].tolist()) == {"converged", "unreachable"}
    _same_bits(shown, whole)
    chained = execute_chunk("ik_batch", ROBOT_JSON, {**params, "warm_start": "previous"}, None)
    solutions, q = [], None
    for target in targets:
        solutions.append(solve_ik(ROBOT, target_from_dict(target), method="cost3", initial=q))
        q = solutions[-1].tendons if solutions[-1].status != "failed" else q
    assert isinstance(chained, bytes)
    _same_bits(result_arrays(ROBOT, arrays_of_npz(chained)), solutions_arrays(solutions))


def test_ik_batch_chains_and_mixed_kinds_are_planned_as_target_dicts() -> None:
    targets = pick_and_place_target_dicts(ROBOT, steps=6)
    chained = IK_BATCH.plan(ROBOT, {"targets": targets, "warm_start": "previous"})
    mixed = IK_BATCH.plan(ROBOT, {"targets": [*targets, {"position": [0.0, 0.0, 0.3]}]})
    assert [p["targets"] for p in chained] == [targets]
    assert len(mixed[0]["targets"]) == 7


def test_mixed_target_kinds_are_solved_one_by_one() -> None:
    mixed = [{"position": [0.0, 0.0, 0.3]}, {"position": [0.0, 0.0, 0.3], "axis": [0, 0, 1]}]
    data = execute_chunk("ik_batch", ROBOT_JSON, {"targets": mixed, "method": "dls"}, None)
    assert isinstance(data, bytes)
    assert result_arrays(ROBOT, arrays_of_npz(data))["status"].tolist() == ["converged"] * 2


def test_trajectory_chunks_carry_the_last_tendons() -> None:
    targets = pick_and_place_target_dicts(ROBOT, steps=CHUNK_TARGETS + 30)
    kind = JOB_KINDS["ik_trajectory"]
    assert isinstance(kind, JsonJobKind)
    params = {"targets": targets, "method": "cost3", "mode": "stepwise"}
    first, second = kind.plan(ROBOT, params)
    a = execute_chunk("ik_trajectory", ROBOT_JSON, first, None)
    assert isinstance(a, str)  # a JSON kind
    b = execute_chunk("ik_trajectory", ROBOT_JSON, second, a)
    combined = kind.combine(ROBOT, params, [json.loads(a), json.loads(b)])
    whole = solve_trajectory_request(ROBOT, TrajectoryRequest.model_validate(params)).model_dump()
    assert np.allclose(combined["tendons"], whole["tendons"], atol=1e-12)
    assert combined["smoothness"] == whole["smoothness"]
    assert kind.to_csv is not None and kind.to_csv(combined).count("\n") == len(targets) + 1


def test_a_one_function_kind() -> None:
    seen = []

    def double(params: dict[str, object], progress: object) -> dict[str, object]:
        seen.append(params)
        return {"twice": 2 * int(params["x"])}  # type: ignore[call-overload]

    kind = single_step_kind(name="double", description="2x", run=double)
    (payload,) = kind.plan(ROBOT, {"x": 21})
    assert kind.combine is not None
    result = kind.combine(ROBOT, {"x": 21}, [kind.run_chunk(ROBOT, payload, None)])
    # The function runs for the server's robot unless the params name one.
    assert result == {"twice": 42} and seen == [{"robot": robot_to_dict(ROBOT), "x": 21}]
    assert kind.params_model.model_validate({"x": 21}).model_dump() == {"x": 21}


def test_a_kind_combines_json_chunks_and_keeps_array_chunks_as_they_are() -> None:
    common = {
        name: getattr(IK_BATCH, name)
        for name in ("name", "description", "params_model", "result_model", "plan", "run_chunk")
    }
    with pytest.raises(TypeError, match="combine"):
        JsonJobKind(**common)  # JSON chunks need a combine
    extras: list[dict[str, Any]] = [
        {"combine": lambda robot, params, chunks: {}},
        {"sequential": True},
    ]
    for extra in extras:
        with pytest.raises(TypeError, match="unexpected keyword"):
            ArrayJobKind(**common, json_of_arrays=IK_BATCH.json_of_arrays, **extra)
    assert isinstance(JOB_KINDS["ik_batch"], ArrayJobKind)
    assert isinstance(JOB_KINDS["ik_trajectory"], JsonJobKind)
