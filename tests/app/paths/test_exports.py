"""CSV/JSON exports of the timed tendon and LED commands."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from app.paths.exports import led_at, plan_to_csv, plan_to_json, timed_commands
from core import Robot
from core.paths import LedPathPlan, default_drawing_plane, plan_led_path


@pytest.fixture(scope="module")
def plan(robot: Robot) -> LedPathPlan:
    plane = default_drawing_plane(robot)
    line = plane.from_plane(np.array([[-0.02, 0.0], [0.02, 0.0]]))
    return plan_led_path(robot, [line], mode="stepwise", compare_stepwise=False)


def test_json_round_trips_the_plan(plan: LedPathPlan) -> None:
    data = json.loads(plan_to_json(plan))
    np.testing.assert_allclose(data["tendons"], plan.tendons)
    assert data["led"] == plan.led.tolist()
    assert data["duration"] == pytest.approx(plan.duration)
    assert data["reachable"] is True


def test_csv_has_one_row_per_command_with_led_and_tendons(plan: LedPathPlan) -> None:
    rows = list(csv.reader(io.StringIO(plan_to_csv(plan, led_delay=0.0))))
    assert rows[0][:3] == ["t_s", "led", "q1_1_m"] and len(rows[0]) == 2 + 9
    assert len(rows) == len(plan.times) + 1
    led = np.array([int(r[1]) for r in rows[1:]], dtype=bool)
    # On from the stroke's first sample up to (not including) its last: the LED switches at
    # the start of each commanded segment.
    on = np.flatnonzero(plan.led)
    assert led[on[:-1]].all() and not led[: on[0]].any() and not led[on[-1] :].any()


def test_led_switches_later_by_the_motor_lag(robot: Robot, plan: LedPathPlan) -> None:
    assert plan.led_delay == robot.actuation.motor_time_constant
    t, _, led = timed_commands(plan, dt=0.01)
    _, _, undelayed = timed_commands(plan, dt=0.01, led_delay=0.0)
    first_on = t[np.argmax(led)]
    assert first_on - t[np.argmax(undelayed)] == pytest.approx(plan.led_delay, abs=0.011)


def test_uniform_rate_export_keeps_the_led_on_only_while_drawing(plan: LedPathPlan) -> None:
    t, q, led = timed_commands(plan, dt=0.02, led_delay=0.0)
    assert np.allclose(np.diff(t)[:-1], 0.02)
    assert q.shape == (len(t), 3, 3)
    on_time = np.count_nonzero(led) * 0.02
    first, last = np.flatnonzero(plan.led)[[0, -1]]
    assert on_time == pytest.approx(plan.times[last] - plan.times[first], abs=0.05)
    assert not led_at(plan, np.array([0.0]))[0]
    rows = plan_to_csv(plan, dt=0.02).strip().splitlines()
    assert len(rows) == len(t) + 1
