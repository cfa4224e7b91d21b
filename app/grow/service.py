"""Grow-to-shape and insertion planning as services (shared by REST, jobs and the studio).

A service takes the validated request model (SI units) and answers in the JSON form of its
route. Collision reporting for plans uses :mod:`app.scenes.collision` (fcl cylinders along the
backbone at every growth step).
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import numpy as np

from app.grow.arcs import path_from_arcs, path_to_arcs
from app.grow.centreline import centreline_fit, centreline_to_dict
from app.scenes.scene import Scene, load_scene, shape_to_dict
from app.schemas.grow import GrowRequest, InsertionPlanRequest
from core.errors import InvalidInput
from core.grow import (
    GrowthResult,
    InsertionPlan,
    PlannerOptions,
    check_bounds,
    grow_to_shape,
    growable_path,
    plan_insertion,
)
from core.robot import Robot

if TYPE_CHECKING:
    from app.scenes.collision import SceneCollider  # python-fcl: imported where it collides


def growth_to_dict(result: GrowthResult, *, backbones: bool = False) -> dict[str, Any]:
    """JSON form of a growth: one entry per step, SI units."""
    steps = []
    for k, step in enumerate(result.steps):
        entry: dict[str, Any] = {
            "modules": [{"length": S, "theta": th, "phi": ph} for S, th, ph in step.arcs.tolist()],
            "tendons": step.tendons.tolist(),
            "stage": step.stage,
            "tip_error": step.tip_error,
            "path_error": step.path_error,
            "solve_time": step.solve_time,
            "feasible": step.feasible,
        }
        if backbones:
            entry["backbone"] = result.backbones[k].tolist()
        steps.append(entry)
    return {
        "method": result.method,
        "bounds": result.bounds,
        "min_module_length": float(result.robot.min_lengths.min()),
        "path": path_to_arcs(result.path),
        "steps": steps,
    }


def run_grow(robot: Robot, request: GrowRequest) -> dict[str, Any]:
    """The ``POST /grow`` response: grow along ``request.path`` (or the arcs fitted to the
    centreline ``request.points``, base frame) with the request's method and options.

    Raises:
        ValueError: the path, the centreline or options are invalid for this robot (the
            message names why; a centreline out of reach, or with "physical" bounds one whose
            arcs bend more than a module can, names ``points``).
    """
    bounds = check_bounds(request.bounds)
    fit = None
    if request.points is not None:
        centreline = centreline_fit(
            robot, request.points, limits=request.limits, base_stage=request.base_stage
        )
        path = growable_path(centreline, bend_limits=bounds == "physical")
        fit = centreline_to_dict(centreline)
    elif request.path is not None:
        path = path_from_arcs([arc.model_dump() for arc in request.path])
    else:
        raise InvalidInput("path", "give a path of arcs or the centreline points")
    result = grow_to_shape(
        robot,
        path,
        method=request.method,
        bounds=bounds,
        min_module_length=request.min_module_length,
        steps=request.steps,
        base_stage=request.base_stage,
        points_per_module=request.points_per_module,
    )
    out = growth_to_dict(result, backbones=request.backbones)
    if fit is not None:
        out["fit"] = fit
    return out


@functools.lru_cache(maxsize=16)
def scene_collider(name: str) -> SceneCollider:
    """The (memoized) collider of a scene file."""
    from app.scenes.collision import SceneCollider

    return SceneCollider(load_scene(name))


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """JSON form of a validated scene: walls appear as the boxes around their holes."""
    T = scene.T_world_base
    return {
        "name": scene.name,
        "description": scene.description,
        "base": {
            "position": scene.base_position.tolist(),
            "axis": scene.base_axis.tolist(),
            "mounting": scene.mounting,
            "T_world_base": T.tolist(),
        },
        "stage": None if scene.stage is None else {"max_insertion": scene.stage},
        "obstacles": [shape_to_dict(s) for s in scene.obstacles],
        "objects": [shape_to_dict(s) for s in scene.objects],
        "path": None if scene.path is None else path_to_arcs(scene.path),
        "goal": None
        if scene.goal is None
        else {
            "position": scene.goal.tolist(),
            "approach": None if scene.approach is None else scene.approach.tolist(),
        },
        "canvas": None
        if scene.canvas is None
        else {k: v.tolist() for k, v in scene.canvas.items()},
        "source": scene.data,
    }


def plan_to_dict(plan: InsertionPlan, collider: SceneCollider, radius: float) -> dict[str, Any]:
    """JSON form of a plan, with the fcl body check of every growth step (world frame)."""
    checks = [collider.check_body_base(b, radius) for b in plan.growth.backbones]
    growth = growth_to_dict(plan.growth, backbones=True)
    for entry, check, backbone in zip(growth["steps"], checks, plan.growth.backbones, strict=True):
        entry["clearance"] = check.min_clearance
        entry["collides"] = check.collides
        entry["colliding_segments"] = check.colliding_segments.tolist()
        entry["backbone_world"] = collider.to_world(backbone).tolist()
    min_clearance = min(plan.path_clearance.min(), min(c.min_clearance for c in checks))
    collides = any(c.collides for c in checks) or min_clearance < 0.0
    # A plan whose body penetrates an obstacle collides, whether or not it reaches the goal.
    status = "collision" if collides else plan.status
    return {
        "status": status,
        "stage": plan.stage,
        "path": path_to_arcs(plan.path),
        "tendons": plan.tendons.tolist(),
        "tip_error": plan.tip_error,
        "approach_error": plan.approach_error,
        "path_clearance": plan.path_clearance.tolist(),
        "min_clearance": min_clearance,
        "collision_free": status == "ok",
        "candidates": plan.candidates,
        "solve_time": plan.solve_time,
        "growth": growth,
    }


def run_plan(robot: Robot, request: InsertionPlanRequest) -> dict[str, Any]:
    """The ``POST /plan`` response: plan in scene ``request.scene`` to its goal (or
    ``request.goal``, world frame).

    Raises:
        KeyError: unknown scene.
        ValueError: no goal, or invalid options.
    """
    name = request.scene
    collider = scene_collider(name)
    scene = collider.scene
    T = scene.T_world_base
    goal_world: Any = request.goal
    approach_world: Any = request.approach
    if goal_world is None:
        if scene.goal is None:
            raise InvalidInput("goal", f"scene {name!r} has no goal; give one (world frame, m)")
        goal_world = scene.goal
        approach_world = scene.approach if approach_world is None else approach_world
    goal = T[:3, :3].T @ (np.asarray(goal_world, float) - T[:3, 3])
    approach = None if approach_world is None else T[:3, :3].T @ np.asarray(approach_world, float)
    options = PlannerOptions(
        margin=request.margin, growth_method=request.method, growth_steps=request.steps
    )
    plan = plan_insertion(
        robot,
        collider.clearance_in_base,
        goal,
        approach=approach,
        max_stage=scene.stage or 0.0,
        options=options,
    )
    out = plan_to_dict(plan, collider, float(robot.radii.max()))
    out["scene"] = name
    return out
