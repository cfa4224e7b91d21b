"""Schemathesis against the OpenAPI schema: generated requests (valid and not) never get a 5xx,
and responses conform to the schema. Bounded: a few examples per operation."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from origami_testing import http
from schemathesis.core.result import Ok
from schemathesis.specs.openapi.checks import positive_data_acceptance

from app.http import create_api
from app.http.local_server import serve_in_thread
from core import Robot

pytestmark = pytest.mark.processes


@pytest.fixture(scope="module")
def base_url(tmp_path_factory: pytest.TempPathFactory, module_studio: Any) -> Iterator[str]:
    db: Path = tmp_path_factory.mktemp("fuzz") / "studio.db"
    app = create_api(robot=Robot(), db_path=db, studio=module_studio)
    # No job runner: submitted jobs stay queued, so fuzzed sweeps cost nothing.
    with serve_in_thread(app, lifespan=False) as url:
        yield url


def test_no_server_errors_anywhere(base_url: str) -> None:
    schema = schemathesis.openapi.from_url(f"{base_url}/openapi.json")
    results = list(schema.get_all_operations())
    assert all(isinstance(r, Ok) for r in results), [r for r in results if not isinstance(r, Ok)]
    operations = [r.ok() for r in results if isinstance(r, Ok)]
    assert len(operations) >= 12
    failures: list[str] = []
    for operation in operations:

        @given(case=operation.as_strategy())
        @settings(
            max_examples=12,
            deadline=None,
            database=None,
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
        )
        def check(case: Any) -> None:
            response = case.call(base_url=base_url, timeout=60)
            if response.status_code >= 500:
                failures.append(f"{case.method} {case.formatted_path}: {response.status_code}")
            # Tendon shapes and bounds depend on the loaded robot, so a schema-valid body can
            # still be a (documented) 422; every other check runs.
            case.validate_response(response, excluded_checks=[positive_data_acceptance])

        check()
    assert failures == []
    # and the server is still healthy
    assert http.get(f"{base_url}/api/v1/robot").status_code == 200
