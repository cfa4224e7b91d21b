"""The robot description the API returns (``GET /api/v1/robot``)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class ModuleOut(BaseModel):
    """One origami module."""

    min_length: float = Field(description="Fully compressed length L0 (m).")
    max_length: float = Field(description="Fully extended length Lmax (m).")
    radius: float = Field(description="Tendon circle radius r (m).")
    mass: float = Field(description="Mass (kg).")
    axial_stiffness: float = Field(description="Axial stiffness (N/m).")
    torsional_stiffness: float = Field(description="Torsional stiffness (N·m/rad).")
    max_extension: float = Field(description="Largest tendon extension Lmax - L0 (m).")
    max_bend: float = Field(description="Largest bending angle (rad).")


class ActuationOut(BaseModel):
    """Motor, spool and encoder parameters shared by every tendon."""

    spool_radius: float = Field(description="Spool radius (m).")
    counts_per_revolution: int = Field(description="Encoder counts per spool revolution.")
    max_tendon_speed: float = Field(description="Tendon speed limit (m/s).")
    max_tendon_acceleration: float = Field(description="Tendon acceleration limit (m/s^2).")
    motor_time_constant: float = Field(description="Position-loop lag (s).")
    metres_per_count: float = Field(description="Tendon travel per encoder count (m).")


class RobotOut(BaseModel):
    """The loaded robot."""

    name: str
    mounting: Literal["upright", "hanging"] = Field(
        description="'upright' (base on the ground) or 'hanging' (base on the ceiling)."
    )
    n_modules: int
    n_tendons: int
    max_reach: float = Field(description="Length of the fully extended straight arm (m).")
    modules: list[ModuleOut] = Field(description="Modules, base to tip.")
    actuation: ActuationOut
