"""A real insertion plan through ``wall_two_holes`` played on the twin (gravity off, so only
the plan decides): as planned it passes the holes without touching; with an error injected
into its tendons (the base module pulled 15 mm on one tendon) the body scrapes a wall and the
twin reports that contact."""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from app.devices.physics import PhysicsDevice, twin_options
from app.devices.physics.twin import Contact
from app.grow import run_plan
from app.grow.plan import GrowPlan, plan_from_result
from app.scenes.scene import load_scene
from app.schemas.grow import InsertionPlanRequest
from core import Robot

SCENE = "wall_two_holes"
SAMPLE_STEPS = 50
"""Physics steps per plan sample (its 50 ms at 1 kHz)."""


def _play(robot: Robot, plan: GrowPlan, error: NDArray[np.float64]) -> list[Contact]:
    """Every contact while the plan, plus ``error`` on its tendons (N, 3) (m), plays."""
    tendons, steps = plan.timeline(robot.actuation.max_tendon_speed)
    options = dataclasses.replace(twin_options(robot, load_scene(SCENE)), gravity=(0.0, 0.0, 0.0))

    def commanded(q: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.clip(q + error, robot.tendon_lower, robot.tendon_upper)

    device = PhysicsDevice(robot, options=options, initial=commanded(tendons[0]))
    contacts: list[Contact] = []
    for q, step in zip(tendons, steps, strict=True):
        device.set_stage(plan.stage_at(float(step)))
        device.send_tendon_targets(commanded(q))
        device.advance(SAMPLE_STEPS)
        contacts.extend(device.snapshot().contacts)
    return contacts


def test_a_plan_with_injected_error_scrapes_a_wall_and_the_plan_itself_does_not(
    robot: Robot,
) -> None:
    result = run_plan(robot, InsertionPlanRequest(scene=SCENE))
    assert result["status"] == "ok"
    plan = plan_from_result(result, scene=SCENE, method="full", status=result["status"])
    assert _play(robot, plan, np.zeros((robot.n_modules, 3))) == []
    error = np.zeros((robot.n_modules, 3))
    error[0, 0] = 0.015
    contacts = _play(robot, plan, error)
    assert contacts, "the plan with the error should touch a wall"
    assert {c.obstacle.split("/")[0] for c in contacts} <= {"wall_a", "wall_b"}
    assert max(c.force for c in contacts) > 0.1  # N: pressing, not grazing
