"""Physical parameters of the arm's physics twin (the ``physics`` block of a robot file).

The constant-curvature model needs only lengths and radii; the physics twin
(:mod:`core.physics`) also needs how the origami body resists bending and extension, how it is
damped, how stiff the tendons are and where the module's mass sits. Defaults follow the paper's
Table 1; the bending stiffness is derived from the axial stiffness (see ``docs/physics.md``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from core.errors import InvalidInput

PAPER_MASS_SPLIT = (("body", 48.0), ("motors", 38.1), ("pcb", 36.5), ("wires", 12.4))
"""The paper's Table 1 split of one module's 135 g (grams): origami body, motors, PCB, wires."""


@dataclass(frozen=True)
class PhysicsParams:
    """How the twin models every module (shared by all modules of a robot).

    Attributes:
        links_per_module: Rigid links K a module is cut into (>= 2).
        bending_stiffness: Bending stiffness of a whole module (N·m/rad), or None to derive it
            from the axial stiffness: ``k_b = k_a r² / 2``.
        damping_time: Joint damping as a time constant: damping = stiffness x this (s).
        tendon_stiffness: Stiffness of one tendon between its spool and its plate (N/m).
        tendon_damping: Damping of one tendon (N·s/m).
        mass_split: Relative weights of the module's body, motors, PCB and wires; scaled so
            they add up to the module mass. Body and wires are spread along the module, motors
            and PCB sit on its end plate.
        twist_joints: Whether links may twist about their axis (torsional stiffness of the
            module); off by default: nothing twists a symmetric arm and it costs a third more.
        armature: Rotor-like inertia added to every joint (kg·m² or kg) so the stiff tendons
            stay stable at the 1 ms step; it slows transients, not static equilibria.
        rest_length_fraction: Where the unloaded origami body would rest, as a fraction of the
            way from L0 to Lmax (1 = Lmax: the tendons hold it compressed everywhere).
    """

    links_per_module: int = 8
    bending_stiffness: float | None = None
    damping_time: float = 0.1
    tendon_stiffness: float = 20000.0
    tendon_damping: float = 100.0
    mass_split: tuple[tuple[str, float], ...] = PAPER_MASS_SPLIT
    twist_joints: bool = False
    armature: float = 5e-4
    rest_length_fraction: float = 1.0

    def __post_init__(self) -> None:
        k = self.links_per_module
        if isinstance(k, bool) or not isinstance(k, int) or not 2 <= k <= 64:
            raise InvalidInput(
                "robot.physics.links_per_module", f"must be an integer in [2, 64], got {k!r}"
            )
        if self.bending_stiffness is not None:
            _positive(self.bending_stiffness, "robot.physics.bending_stiffness")
        if not isinstance(self.twist_joints, bool):
            raise InvalidInput(
                "robot.physics.twist_joints", f"must be true or false, got {self.twist_joints!r}"
            )
        for name in ("damping_time", "tendon_stiffness", "tendon_damping", "armature"):
            _non_negative(getattr(self, name), f"robot.physics.{name}")
        _positive(self.tendon_stiffness, "robot.physics.tendon_stiffness")
        fraction = self.rest_length_fraction
        if not isinstance(fraction, int | float) or not 1.0 <= fraction <= 10.0:
            raise InvalidInput(
                "robot.physics.rest_length_fraction", f"must be in [1, 10], got {fraction!r}"
            )
        names = [name for name, _ in self.mass_split]
        if sorted(names) != sorted(n for n, _ in PAPER_MASS_SPLIT):
            raise InvalidInput(
                "robot.physics.mass_split",
                f"needs exactly the keys {sorted(n for n, _ in PAPER_MASS_SPLIT)}, got {names}",
            )
        for name, weight in self.mass_split:
            _non_negative(weight, f"robot.physics.mass_split.{name}")
        if sum(w for _, w in self.mass_split) <= 0:
            raise InvalidInput("robot.physics.mass_split", "the weights must not all be zero")

    def mass_fractions(self) -> dict[str, float]:
        """Fraction of the module mass of each part (``body``, ``motors``, ``pcb``, ``wires``)."""
        total = sum(w for _, w in self.mass_split)
        return {name: w / total for name, w in self.mass_split}

    def module_bending_stiffness(self, *, axial_stiffness: float, radius: float) -> float:
        """Bending stiffness of one module (N·m/rad): the override, else ``k_a r² / 2``."""
        if self.bending_stiffness is not None:
            return float(self.bending_stiffness)
        return 0.5 * axial_stiffness * radius**2


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidInput(where, f"must be a finite number, got {value!r}")
    return float(value)


def _positive(value: Any, where: str) -> float:
    x = _number(value, where)
    if x <= 0:
        raise InvalidInput(where, f"must be > 0, got {value!r}")
    return x


def _non_negative(value: Any, where: str) -> float:
    x = _number(value, where)
    if x < 0:
        raise InvalidInput(where, f"must be >= 0, got {value!r}")
    return x


_KEYS = {
    "links_per_module",
    "bending_stiffness",
    "damping_time",
    "tendon_stiffness",
    "tendon_damping",
    "mass_split",
    "rest_length_fraction",
    "twist_joints",
    "armature",
}


def physics_from_dict(data: Any) -> PhysicsParams:
    """The ``physics`` block of a robot file; every key is optional.

    Raises:
        InvalidInput: an unknown key or a bad value; the field is named
            (``robot.physics.tendon_stiffness``).
    """
    if not isinstance(data, Mapping):
        raise InvalidInput("robot.physics", "expected an object")
    unknown = set(data) - _KEYS
    if unknown:
        raise InvalidInput("robot.physics", f"unknown keys {sorted(unknown)}")
    values: dict[str, Any] = {}
    for key, value in data.items():
        where = f"robot.physics.{key}"
        if key in ("links_per_module", "twist_joints"):
            values[key] = value  # type and range checked by PhysicsParams
        elif key == "bending_stiffness":
            values[key] = None if value is None else _positive(value, where)
        elif key == "mass_split":
            if not isinstance(value, Mapping):
                raise InvalidInput(where, "expected an object of part weights")
            values[key] = tuple(
                (str(k), _non_negative(v, f"{where}.{k}")) for k, v in value.items()
            )
        else:
            values[key] = _number(value, where)
    return PhysicsParams(**values)


def physics_to_dict(params: PhysicsParams) -> dict[str, Any]:
    """The JSON form of ``params`` (inverse of :func:`physics_from_dict`)."""
    return {
        "links_per_module": params.links_per_module,
        "bending_stiffness": params.bending_stiffness,
        "damping_time": params.damping_time,
        "tendon_stiffness": params.tendon_stiffness,
        "tendon_damping": params.tendon_damping,
        "mass_split": dict(params.mass_split),
        "rest_length_fraction": params.rest_length_fraction,
        "twist_joints": params.twist_joints,
        "armature": params.armature,
    }
