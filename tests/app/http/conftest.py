"""Fixtures of the HTTP tests: a studio that records what it is told, and job polling."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from fastapi import FastAPI
from numpy.typing import NDArray

from app.devices.measurements import NoPayload, NoTwin
from app.devices.motion_refused import HomingRefused
from app.http import create_api
from core import Robot, Target
from core.targets import TargetKind


class RecordingStudio:
    """A StudioPort that remembers every command (stands in for the viser studio)."""

    def __init__(self) -> None:
        self.targets: list[Target] = []
        self.played: list[tuple[NDArray[np.float64], float]] = []
        self.stops = 0

    def state(self) -> dict[str, Any]:
        target = self.targets[-1] if self.targets else None
        return {
            "target": None if target is None else {"position": target.position.tolist()},
            "commanded_tendons": [[0.0, 0.0, 0.0]] * 3,
            "measured_tendons": None,
            "device": {"kind": "simulator", "connected": True, "estopped": self.stops > 0},
        }

    def set_target(
        self,
        target: Target,
        *,
        kind: TargetKind | None = None,
        refuse_out_of_reach: bool = False,
    ) -> TargetKind:
        self.targets.append(target)
        return kind or target.kind

    def play(self, tendons: NDArray[np.float64], *, dt: float) -> None:
        self.played.append((tendons, dt))

    def stop(self) -> None:
        self.stops += 1

    def set_payload(self, grams: float) -> None:
        raise NoPayload("the 'simulator' device carries no payload")

    def reset_twin(self) -> None:
        raise NoTwin("the 'simulator' device has no twin to reset")

    def reset_estop(self) -> None:
        self.stops = 0

    def home_device(self) -> None:
        raise HomingRefused("The 'simulator' device has no encoders to home.")


def _wait_for_job(client: Any, job_id: str, *, timeout: float = 90.0) -> dict[str, Any]:
    """Poll GET /jobs/{id} until the job is done, failed or cancelled; returns its info."""
    deadline = time.monotonic() + timeout
    while True:
        info = client.get(f"/api/v1/jobs/{job_id}").json()
        if info["status"] in ("done", "failed", "cancelled"):
            return info
        if time.monotonic() > deadline:
            raise TimeoutError(f"job {job_id} still {info['status']} after {timeout} s")
        time.sleep(0.05)


@pytest.fixture
def wait_for_job() -> Callable[..., dict[str, Any]]:
    """wait_for_job(client, job_id, timeout=90) -> the job's final info."""
    return _wait_for_job


@pytest.fixture
def recording_studio() -> RecordingStudio:
    """A fresh recording studio."""
    return RecordingStudio()


@pytest.fixture(scope="module")
def module_studio() -> RecordingStudio:
    """A recording studio shared by a module's tests."""
    return RecordingStudio()


@pytest.fixture(scope="module")
def api_app(tmp_path_factory: pytest.TempPathFactory) -> FastAPI:
    """The whole API for the paper's robot (no live studio, job runner not started)."""
    return create_api(robot=Robot(), db_path=tmp_path_factory.mktemp("api") / "jobs.db")
