"""A count field the server checks: a whole number shown in full, with thousands separators.

A slider's number box is narrow: a count of six digits or more shows cut ("10000" for
100,000). A :class:`CountField` is a :class:`~app.studio.number_field.TypedField` (a text
input the server parses, with a note under it) that shows the count as the readouts write it,
"100,000", and takes it typed with or without separators ("250000", "250,000", "250 000").
"""

from __future__ import annotations

import viser

from app.studio.number_field import TypedField
from core.errors import InvalidInput


class CountField(TypedField[int]):
    """A labelled whole-number input with a note under it.

    Args:
        gui: Where to add it (inside the current folder).
        label: The input's label, e.g. "Samples".
        name: The field's name in messages.
        initial_value: The count in use at first (within ``min``..``max``).
        min: Smallest count accepted.
        max: Largest count accepted.
        hint: Tooltip of the input.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        label: str,
        *,
        name: str,
        initial_value: int,
        min: int,
        max: int,
        hint: str | None = None,
    ) -> None:
        self.min = int(min)
        self.max = int(max)
        super().__init__(gui, label, name=name, unit="", initial_value=initial_value, hint=hint)

    @property
    def range_message(self) -> str:
        """What the field takes, e.g. "enter a whole number from 10,000 to 1,000,000"."""
        return f"enter a whole number from {self.format(self.min)} to {self.format(self.max)}"

    def format(self, value: int) -> str:
        """``value`` as the field shows it ("100,000")."""
        return f"{value:,}"

    def coerce(self, value: int) -> int:
        """``value`` if a whole number within the range.

        Raises:
            InvalidInput: it is not (field :attr:`name`).
        """
        if isinstance(value, bool) or int(value) != value:
            raise InvalidInput(self.name, self.range_message)
        return self.parse(str(int(value)))

    def parse(self, text: str) -> int:
        """The count ``text`` says ("250000", "250,000", "250 000"), if within the range.

        Raises:
            InvalidInput: not a whole number within the range (field :attr:`name`).
        """
        digits = text.strip().replace(",", "").replace(" ", "").replace("_", "")
        if not (digits.isascii() and digits.isdigit()) or not self.min <= int(digits) <= self.max:
            raise InvalidInput(self.name, self.range_message)
        return int(digits)
