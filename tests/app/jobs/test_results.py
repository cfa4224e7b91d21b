"""A done job's result in each format: an ik_batch job's stored arrays give the same rows as JSON,
CSV and NPZ, a result stored as JSON text (before results were kept as arrays) is still served,
and a format the kind lacks is refused by name."""

from __future__ import annotations

import csv
import io
import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from job_testing import job_record, pick_and_place_target_dicts

from app.jobs.array_result import arrays_of_npz, npz_bytes
from app.jobs.kind import CHUNK_TARGETS
from app.jobs.kinds import IK_BATCH
from app.jobs.results import result_file, result_json
from app.jobs.schema_versions import SCHEMA_VERSION
from app.jobs.store import JobStore
from app.jobs.worker import execute_chunk
from app.schemas.ik_results import solutions_arrays, target_from_dict
from core import Robot, robot_to_dict, solve_ik
from core.errors import InvalidInput

ROBOT = Robot()


def _done_ik_batch(store: JobStore, steps: int) -> tuple[str, list[dict]]:
    targets = pick_and_place_target_dicts(ROBOT, steps=steps)
    params = {"targets": targets, "method": "cost3"}
    job_id = store.submit("ik_batch", params, robot_to_dict(ROBOT))
    store.claim_next()
    payloads = IK_BATCH.plan(ROBOT, params)
    store.set_plan(job_id, len(payloads))
    robot_json = json.dumps(robot_to_dict(ROBOT))
    for index, payload in reversed(list(enumerate(payloads))):  # chunks finish in any order
        store.save_chunk(job_id, index, execute_chunk("ik_batch", robot_json, payload, None))
    assert store.finish(job_id, None, keep_chunks=True)
    return job_id, targets


def test_an_ik_batch_result_is_the_same_rows_as_json_csv_and_npz(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    job_id, targets = _done_ik_batch(store, 1200)  # two chunks
    record = job_record(store, job_id)
    media_type, body = result_file(store, record, "json")
    rows = json.loads(body)["results"]
    assert media_type == "application/json" and body.decode() == result_json(store, record)
    assert len(rows) == 1200
    for i in (0, 999, 1000, 1199):
        single = solve_ik(ROBOT, target_from_dict(targets[i]))
        assert rows[i]["tendons"] == single.tendons.tolist()
        assert rows[i]["status"] == single.status
    media_type, data = result_file(store, record, "npz")
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        assert npz["tendons"].tolist() == [r["tendons"] for r in rows]
        assert npz["arcs"][:, :, 0].tolist() == [[a["length"] for a in r["arcs"]] for r in rows]
    table = list(csv.reader(io.StringIO(result_file(store, record, "csv")[1].decode())))
    assert len(table) == 1201 and table[1 + 1000][1] == rows[1000]["status"]


def test_chunks_an_older_server_stored_whole_upgrade_to_the_same_result(
    tmp_path: Path,
) -> None:
    store = JobStore(tmp_path / "jobs.db")
    job_id, targets = _done_ik_batch(store, 1200)
    record = job_record(store, job_id)
    new_json, new_npz = result_json(store, record), result_file(store, record, "npz")[1]
    # The older server stored every value of a chunk, arcs and statuses as text included.
    first = [target_from_dict(t) for t in targets[:CHUNK_TARGETS]]
    whole = solutions_arrays([solve_ik(ROBOT, t) for t in first])
    with sqlite3.connect(tmp_path / "jobs.db") as db:
        db.execute(
            "UPDATE chunks SET result = ? WHERE job_id = ? AND idx = 0", (npz_bytes(whole), job_id)
        )
        db.execute("PRAGMA user_version = 1")  # the schema before chunks were stored compact
    store.close()
    store = JobStore(tmp_path / "jobs.db")  # opening it upgrades the chunk, once
    with sqlite3.connect(tmp_path / "jobs.db") as db:
        assert db.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
        (upgraded,) = db.execute(
            "SELECT result FROM chunks WHERE job_id = ? AND idx = 0", (job_id,)
        ).fetchone()
    assert "arcs" not in arrays_of_npz(upgraded)
    mixed = json.loads(result_json(store, record))["results"]
    for old, new in zip(mixed, json.loads(new_json)["results"], strict=True):
        assert {**old, "solve_time": 0} == {**new, "solve_time": 0}
    with (
        np.load(io.BytesIO(new_npz)) as a,
        np.load(io.BytesIO(result_file(store, record, "npz")[1])) as b,
    ):
        assert a.files == b.files and np.array_equal(a["arcs"], b["arcs"])


def test_a_result_stored_as_json_text_is_still_served(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    job_id = store.submit("ik_batch", {"targets": []}, robot_to_dict(ROBOT))
    store.claim_next()
    store.finish(job_id, '{"results":[]}')
    record = job_record(store, job_id)
    assert result_json(store, record) == '{"results":[]}'
    with pytest.raises(InvalidInput, match="no npz export") as caught:
        result_file(store, record, "npz")
    assert caught.value.field == "format"


def test_a_format_the_kind_lacks_is_refused_by_name(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    record = job_record(store, _done_ik_batch(store, 6)[0])
    for fmt, words in (("png", "no png plot"), ("ply", "no ply export"), ("xml", "unknown")):
        with pytest.raises(InvalidInput, match=words) as caught:
            result_file(store, record, fmt)
        assert caught.value.field == "format"
