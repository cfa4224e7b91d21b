"""Grow-to-shape: desired arc paths, follow-the-leader growth (heuristic, full and selective
optimization), arc fitting, centrelines to grow along, parameter sweeps, insertion planning
through obstacles and the retraction back to the compressed arm.
"""

from core.grow.arc_fit import ArcLimits, fit_arcs
from core.grow.arc_path import ArcPath, arc_transforms, inverted_s
from core.grow.centreline import (
    ArcCheck,
    CentrelineFit,
    arm_reach,
    centreline_limits,
    check_centreline,
    fit_centreline,
    growable_path,
    module_curvature_limit,
    with_limits,
)
from core.grow.growth import (
    GROW_METHODS,
    GrowMethod,
    GrowthResult,
    grow_to_shape,
    hypothetical_robot,
)
from core.grow.heuristic import heuristic_arcs, interpolate_arcs
from core.grow.insertion import InsertionPlan, PlannerOptions, plan_insertion
from core.grow.optimization import (
    BOUNDS_ALIASES,
    GrowBounds,
    check_bounds,
    compiled_grow_step,
    optimize_step,
)
from core.grow.retraction import RETRACTION_STEPS, retraction
from core.grow.schedule import desired_backbone, final_configuration, growth_schedule
from core.grow.selective import optimized_modules, straddling_modules
from core.grow.sweep import (
    DEFAULT_MIN_LENGTHS,
    DEFAULT_SEGMENT_LENGTHS,
    GrowSweep,
    sweep_min_module_length,
    sweep_segment_length,
)

__all__ = [
    "BOUNDS_ALIASES",
    "DEFAULT_MIN_LENGTHS",
    "DEFAULT_SEGMENT_LENGTHS",
    "GROW_METHODS",
    "RETRACTION_STEPS",
    "ArcCheck",
    "ArcLimits",
    "ArcPath",
    "CentrelineFit",
    "GrowBounds",
    "GrowMethod",
    "GrowSweep",
    "GrowthResult",
    "InsertionPlan",
    "PlannerOptions",
    "arc_transforms",
    "arm_reach",
    "centreline_limits",
    "check_bounds",
    "check_centreline",
    "compiled_grow_step",
    "desired_backbone",
    "final_configuration",
    "fit_arcs",
    "fit_centreline",
    "grow_to_shape",
    "growable_path",
    "growth_schedule",
    "heuristic_arcs",
    "hypothetical_robot",
    "interpolate_arcs",
    "inverted_s",
    "module_curvature_limit",
    "optimize_step",
    "optimized_modules",
    "plan_insertion",
    "retraction",
    "straddling_modules",
    "sweep_min_module_length",
    "sweep_segment_length",
    "with_limits",
]
