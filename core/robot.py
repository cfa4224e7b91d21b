"""Robot model: an N-module tendon-driven extensible continuum arm (paper Table 1)."""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.physics_params import PhysicsParams, physics_from_dict, physics_to_dict

Mounting = Literal["upright", "hanging"]

TENDONS_PER_MODULE = 3


@dataclass(frozen=True)
class ModuleSpec:
    """One origami module.

    Attributes:
        min_length: Fully compressed length L0 (m).
        max_length: Fully extended length Lmax (m).
        radius: Radius of the tendon circle r (m).
        mass: Module mass (kg).
        axial_stiffness: Axial stiffness of the origami body (N/m).
        torsional_stiffness: Torsional stiffness (N·m/rad).
    """

    min_length: float = 0.08
    max_length: float = 0.18
    radius: float = 0.04
    mass: float = 0.135
    axial_stiffness: float = 261.25
    torsional_stiffness: float = 0.448 * 180.0 / math.pi

    @property
    def max_extension(self) -> float:
        """Largest tendon extension beyond L0 (m)."""
        return self.max_length - self.min_length

    @property
    def max_bend(self) -> float:
        """Largest bending angle any in-bound tendon triple reaches (rad).

        theta = 2 sqrt(l1²+l2²+l3²-l1l2-l1l3-l2l3)/(3r) is largest with one tendon at 0 and
        two at the full extension E: theta = 2E/(3r).
        """
        return 2.0 * self.max_extension / (3.0 * self.radius)


@dataclass(frozen=True)
class Actuation:
    """Motor, spool and encoder parameters shared by every tendon.

    Attributes:
        spool_radius: Radius of the tendon spool (m).
        counts_per_revolution: Encoder counts per spool revolution.
        max_tendon_speed: Tendon speed limit (m/s).
        max_tendon_acceleration: Tendon acceleration limit (m/s²).
        motor_time_constant: First-order lag of the local position loop (s).
    """

    spool_radius: float = 0.006
    counts_per_revolution: int = 2048
    max_tendon_speed: float = 0.05
    max_tendon_acceleration: float = 0.5
    motor_time_constant: float = 0.05

    @property
    def metres_per_count(self) -> float:
        """Tendon travel for one encoder count (m)."""
        return 2.0 * math.pi * self.spool_radius / self.counts_per_revolution


@dataclass(frozen=True)
class Robot:
    """A serial chain of modules, base to tip.

    Attributes:
        name: Human-readable name.
        modules: Module specs, base (index 0) to tip.
        mounting: "upright" (base on the ground, z up) or "hanging" (base on the ceiling).
        actuation: Motor/spool/encoder parameters.
        physics: Parameters of the physics twin only (stiffness, damping, mass placement).
    """

    name: str = "origami3"
    modules: tuple[ModuleSpec, ...] = field(default_factory=lambda: (ModuleSpec(),) * 3)
    mounting: Mounting = "upright"
    actuation: Actuation = field(default_factory=Actuation)
    physics: PhysicsParams = field(default_factory=PhysicsParams)

    def __post_init__(self) -> None:
        if not self.modules:
            raise InvalidInput("robot.modules", "at least one module is required")
        for i, module in enumerate(self.modules):
            _check_module(module, f"robot.modules[{i}]")
        if self.mounting not in ("upright", "hanging"):
            raise InvalidInput(
                "robot.mounting", f"must be 'upright' or 'hanging', got {self.mounting!r}"
            )
        _check_actuation(self.actuation)

    @property
    def n_modules(self) -> int:
        """Number of modules N."""
        return len(self.modules)

    @property
    def n_tendons(self) -> int:
        """Number of tendons 3N."""
        return TENDONS_PER_MODULE * len(self.modules)

    @functools.cached_property
    def min_lengths(self) -> NDArray[np.float64]:
        """L0 per module, shape (N,) (m)."""
        return _frozen(np.array([m.min_length for m in self.modules]))

    @functools.cached_property
    def radii(self) -> NDArray[np.float64]:
        """Tendon circle radius per module, shape (N,) (m)."""
        return _frozen(np.array([m.radius for m in self.modules]))

    @functools.cached_property
    def tendon_lower(self) -> NDArray[np.float64]:
        """Lower tendon-extension bounds, shape (N, 3) (m): all zero."""
        return _frozen(np.zeros((self.n_modules, TENDONS_PER_MODULE)))

    @functools.cached_property
    def tendon_upper(self) -> NDArray[np.float64]:
        """Upper tendon-extension bounds, shape (N, 3) (m): Lmax - L0 per module."""
        ext = np.array([m.max_extension for m in self.modules])
        return _frozen(np.repeat(ext[:, None], TENDONS_PER_MODULE, axis=1))

    @functools.cached_property
    def _tendon_limits(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(lower, upper) tendon bounds widened by 1e-9 m: what :meth:`check_tendons` accepts."""
        slack = 1e-9
        return _frozen(self.tendon_lower - slack), _frozen(self.tendon_upper + slack)

    @property
    def max_reach(self) -> float:
        """Length of the fully extended straight arm (m)."""
        return float(sum(m.max_length for m in self.modules))

    def straight_tendons(self, *, extension: float = 0.0) -> NDArray[np.float64]:
        """Tendon extensions of a straight arm, every tendon at ``extension`` (m), (N, 3)."""
        return np.full((self.n_modules, TENDONS_PER_MODULE), float(extension))

    def check_tendons(self, tendons: Any, *, name: str = "tendons") -> NDArray[np.float64]:
        """Validate tendon extensions and return them as an (N, 3) float array.

        Accepts shape (N, 3) or flat (3N,).

        Raises:
            ValueError: wrong shape, non-finite values, or values outside [0, Lmax - L0].
        """
        arr = np.asarray(tendons, dtype=float)
        if arr.shape == (self.n_tendons,):
            arr = arr.reshape(self.n_modules, TENDONS_PER_MODULE)
        if arr.shape != (self.n_modules, TENDONS_PER_MODULE):
            raise InvalidInput(
                name,
                f"expected shape ({self.n_modules}, 3) or ({self.n_tendons},), got {arr.shape}",
            )
        lower, upper = self.tendon_lower, self.tendon_upper
        low, high = self._tendon_limits
        # One pass for the common case (NaN fails both comparisons); the error path says why.
        if not ((arr >= low) & (arr <= high)).all():
            if not np.all(np.isfinite(arr)):
                raise InvalidInput(name, "values must be finite (got NaN or inf)")
            bad = (arr < low) | (arr > high)
            i, j = np.argwhere(bad)[0]
            raise InvalidInput(
                f"{name}[{i}][{j}]",
                f"{arr[i, j]:.6g} m is outside the module's tendon bounds "
                f"[{lower[i, j]:.6g}, {upper[i, j]:.6g}] m",
            )
        return np.clip(arr, lower, upper)


def _frozen(a: NDArray[np.float64]) -> NDArray[np.float64]:
    a.setflags(write=False)
    return a


def _positive(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidInput(where, f"must be a number, got {value!r}")
    if not math.isfinite(value) or value <= 0:
        raise InvalidInput(where, f"must be a finite number > 0, got {value!r}")
    return float(value)


def _check_module(module: ModuleSpec, where: str) -> None:
    for attr in (
        "min_length",
        "max_length",
        "radius",
        "mass",
        "axial_stiffness",
        "torsional_stiffness",
    ):
        _positive(getattr(module, attr), f"{where}.{attr}")
    if module.max_length <= module.min_length:
        raise InvalidInput(
            f"{where}.max_length",
            f"({module.max_length}) must be greater than min_length ({module.min_length})",
        )


def _check_actuation(act: Actuation) -> None:
    for attr in (
        "spool_radius",
        "max_tendon_speed",
        "max_tendon_acceleration",
        "motor_time_constant",
    ):
        _positive(getattr(act, attr), f"robot.actuation.{attr}")
    cpr = act.counts_per_revolution
    if isinstance(cpr, bool) or not isinstance(cpr, int) or cpr <= 0:
        raise InvalidInput(
            "robot.actuation.counts_per_revolution", f"must be a positive integer, got {cpr!r}"
        )


_MODULE_KEYS = {
    "min_length",
    "max_length",
    "radius",
    "mass",
    "axial_stiffness",
    "torsional_stiffness",
}
_ACTUATION_KEYS = {
    "spool_radius",
    "counts_per_revolution",
    "max_tendon_speed",
    "max_tendon_acceleration",
    "motor_time_constant",
}


def robot_from_dict(data: Mapping[str, Any]) -> Robot:
    """Build a :class:`Robot` from its JSON form (see ``scenes/robots/origami3.json``).

    ``modules`` is either a list of module objects or ``{"count": N, "module": {...}}``.
    Unknown keys are rejected so typos do not pass silently.

    Raises:
        ValueError: a field is missing, unknown, mistyped or out of range; the message names it.
    """
    if not isinstance(data, Mapping):
        raise InvalidInput("robot", f"expected a JSON object, got {type(data).__name__}")
    unknown = set(data) - {"name", "modules", "mounting", "actuation", "physics", "description"}
    if unknown:
        raise InvalidInput("robot", f"unknown keys {sorted(unknown)}")
    name = data.get("name", "robot")
    if not isinstance(name, str) or not name:
        raise InvalidInput("robot.name", "must be a non-empty string")
    raw_modules = data.get("modules")
    if isinstance(raw_modules, Mapping):
        count = raw_modules.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= 64:
            raise InvalidInput(
                "robot.modules.count", f"must be an integer in [1, 64], got {count!r}"
            )
        raw_modules = [raw_modules.get("module", {})] * count
    if not isinstance(raw_modules, list) or not raw_modules:
        raise InvalidInput("robot.modules", "must be a non-empty list of module objects")
    if len(raw_modules) > 64:
        raise InvalidInput("robot.modules", f"at most 64 modules, got {len(raw_modules)}")
    modules = []
    for i, raw in enumerate(raw_modules):
        where = f"robot.modules[{i}]"
        if not isinstance(raw, Mapping):
            raise InvalidInput(where, "expected an object")
        bad = set(raw) - _MODULE_KEYS
        if bad:
            raise InvalidInput(where, f"unknown keys {sorted(bad)}")
        values = {k: _positive(v, f"{where}.{k}") for k, v in raw.items()}
        modules.append(ModuleSpec(**values))
    raw_act = data.get("actuation", {})
    if not isinstance(raw_act, Mapping):
        raise InvalidInput("robot.actuation", "expected an object")
    bad = set(raw_act) - _ACTUATION_KEYS
    if bad:
        raise InvalidInput("robot.actuation", f"unknown keys {sorted(bad)}")
    act_values: dict[str, Any] = {}
    for k, v in raw_act.items():
        if k == "counts_per_revolution":
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise InvalidInput(
                    "robot.actuation.counts_per_revolution",
                    f"must be a positive integer, got {v!r}",
                )
            act_values[k] = v
        else:
            act_values[k] = _positive(v, f"robot.actuation.{k}")
    mounting = data.get("mounting", "upright")
    if mounting not in ("upright", "hanging"):
        raise InvalidInput("robot.mounting", f"must be 'upright' or 'hanging', got {mounting!r}")
    physics = physics_from_dict(data["physics"]) if "physics" in data else PhysicsParams()
    return Robot(
        name=name,
        modules=tuple(modules),
        mounting=mounting,
        actuation=Actuation(**act_values),
        physics=physics,
    )


def robot_to_dict(robot: Robot) -> dict[str, Any]:
    """The JSON form of a robot (inverse of :func:`robot_from_dict`).

    The ``physics`` block is written only when it differs from the defaults.
    """
    extra = {} if robot.physics == PhysicsParams() else {"physics": physics_to_dict(robot.physics)}
    return {
        "name": robot.name,
        "mounting": robot.mounting,
        "modules": [
            {
                "min_length": m.min_length,
                "max_length": m.max_length,
                "radius": m.radius,
                "mass": m.mass,
                "axial_stiffness": m.axial_stiffness,
                "torsional_stiffness": m.torsional_stiffness,
            }
            for m in robot.modules
        ],
        "actuation": {
            "spool_radius": robot.actuation.spool_radius,
            "counts_per_revolution": robot.actuation.counts_per_revolution,
            "max_tendon_speed": robot.actuation.max_tendon_speed,
            "max_tendon_acceleration": robot.actuation.max_tendon_acceleration,
            "motor_time_constant": robot.actuation.motor_time_constant,
        },
        **extra,
    }
