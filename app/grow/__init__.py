"""Grow-to-shape for the studio, REST and jobs: requests as dicts, scene colliders, plots."""

from app.grow.centreline import centreline_fit, centreline_to_dict, run_fit_arcs
from app.grow.plan import GrowPlan, plan_from_result
from app.grow.plots import sweep_png
from app.grow.service import (
    path_from_arcs,
    path_to_arcs,
    run_grow,
    run_plan,
    scene_collider,
    scene_to_dict,
)

__all__ = [
    "GrowPlan",
    "centreline_fit",
    "centreline_to_dict",
    "path_from_arcs",
    "path_to_arcs",
    "plan_from_result",
    "run_fit_arcs",
    "run_grow",
    "run_plan",
    "scene_collider",
    "scene_to_dict",
    "sweep_png",
]
