"""Three numbers typed into one field ("x, y, z"), checked on the server.

viser's vector input parses each box on the client as its number input does (typed ``1e9``
arrives as 19); this is a :class:`~app.studio.number_field.TypedField` instead, so what was
typed is refused at the field, with its range, and never used silently.
"""

from __future__ import annotations

import math
import re

import numpy as np
import viser
from numpy.typing import ArrayLike

from app.studio.number_field import TypedField
from core.errors import InvalidInput

Vector3 = tuple[float, float, float]


class VectorField(TypedField[Vector3]):
    """A labelled "x, y, z" input with a note under it.

    Args:
        gui: Where to add it (inside the current folder).
        label: The input's label, e.g. "Goal (mm, world)".
        name: The field's name in messages, e.g. "Goal".
        unit: The unit named in messages ("mm"; "" for none).
        initial_value: The value in use at first (valid).
        min: Smallest value of each component.
        max: Largest value of each component.
        nonzero: Whether (0, 0, 0) is refused (a direction).
        hint: Tooltip of the input.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        label: str,
        *,
        name: str,
        unit: str,
        initial_value: ArrayLike,
        min: float,
        max: float,
        nonzero: bool = False,
        hint: str | None = None,
    ) -> None:
        self.min = float(min)
        self.max = float(max)
        self.nonzero = nonzero
        super().__init__(
            gui, label, name=name, unit=unit, initial_value=self.coerce(initial_value), hint=hint
        )

    @property
    def range_message(self) -> str:
        """What the field takes, e.g. "enter three numbers x, y, z from -2000 to 2000 mm"."""
        low, high = self._number(self.min), self._number(self.max)
        unit = f" {self.unit}" if self.unit else ""
        rule = f"enter three numbers x, y, z from {low} to {high}{unit}"
        return rule + (", not all zero" if self.nonzero else "")

    @staticmethod
    def _number(value: float) -> str:
        return f"{value:g}"

    def format(self, value: Vector3) -> str:
        """``value`` as the field shows it (``540, 300, 100``)."""
        return ", ".join(self._number(v) for v in value)

    def coerce(self, value: ArrayLike) -> Vector3:
        """``value`` (3,) if each component is a finite number within the range.

        Raises:
            InvalidInput: it is not (field :attr:`name`).
        """
        parts = [float(v) for v in np.asarray(value, dtype=float).reshape(-1)]
        return self.parse(", ".join(repr(v) for v in parts))

    def parse(self, text: str) -> Vector3:
        """The three numbers ``text`` gives (separated by commas or spaces), if within range.

        Raises:
            InvalidInput: not three finite numbers within the range (field :attr:`name`).
        """
        parts = [p for p in re.split(r"[,\s;]+", text.strip()) if p]
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            numbers = []
        if (
            len(numbers) != 3
            or not all(math.isfinite(v) and self.min <= v <= self.max for v in numbers)
            or (self.nonzero and not any(numbers))
        ):
            raise InvalidInput(self.name, self.range_message)
        x, y, z = numbers
        return (x, y, z)
