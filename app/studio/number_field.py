"""A number field the server checks: what the user typed, parsed and range-checked here.

viser's own number input parses on the client and drops what it cannot parse: typed ``1e9``
reaches the server as 19, ``-1e12`` as -112, and ``abc`` as nothing at all (the field shows
empty while the server keeps its old value); its ``min``/``max`` are not enforced on the
server. So a :class:`NumberField` is a text input whose raw text the server parses. The
browser sends every keystroke; once the text has settled (:data:`SETTLE_TIME`, so that the
"1" of a "1e9" being typed is not taken) a valid entry is taken into use, and for any other a
note right under the field says what is wrong (naming the field and its range) and which
value is still in use. The action that uses the value (:meth:`NumberField.checked`) reads the
text as it is, refuses a refused entry and puts the field back to the value in use, so nothing
runs with a value the field does not show. :class:`TypedField` is that behaviour for any typed
value (:class:`app.studio.vector_field.VectorField`: three numbers).
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

import viser

from core.errors import InvalidInput

SETTLE_TIME = 0.4
"""Seconds the typed text must stay unchanged before it is taken into use or refused."""

T = TypeVar("T")


class TypedField(Generic[T]):
    """A text input of numbers the server parses, with a note under it (see the module).

    Subclasses say what the text must be: :meth:`parse`, :meth:`format`, :meth:`coerce` and
    :attr:`range_message`.

    Args:
        gui: Where to add it (inside the current folder).
        label: The input's label, e.g. "Tip speed (mm/s)".
        name: The field's name in messages, e.g. "Tip speed".
        unit: The unit named in messages ("mm/s"; "" for none).
        initial_value: The value in use at first (valid).
        hint: Tooltip of the input.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        label: str,
        *,
        name: str,
        unit: str,
        initial_value: T,
        hint: str | None = None,
    ) -> None:
        self.name = name
        self.unit = unit
        self._value = self.coerce(initial_value)
        self._lock = threading.RLock()
        self._putting_back = False
        self._settle: threading.Timer | None = None
        self._listeners: list[Callable[[T], None]] = []
        self.input = gui.add_text(label, initial_value=self.format(self._value), hint=hint)
        self.note = gui.add_markdown("", visible=False)
        """The line under the input: why an entry was refused, which value is in use."""
        self.input.on_update(self._on_input)

    @property
    def range_message(self) -> str:
        """What the field takes, e.g. "enter a number from 1 to 100 mm/s"."""
        raise NotImplementedError

    def format(self, value: T) -> str:
        """``value`` as the field shows it."""
        raise NotImplementedError

    def parse(self, text: str) -> T:
        """The value ``text`` says.

        Raises:
            InvalidInput: not what the field takes (field :attr:`name`).
        """
        raise NotImplementedError

    def coerce(self, value: T) -> T:
        """``value`` checked as :meth:`parse` checks text.

        Raises:
            InvalidInput: not what the field takes (field :attr:`name`).
        """
        raise NotImplementedError

    @property
    def disabled(self) -> bool:
        """Whether the input is greyed out."""
        return self.input.disabled

    @disabled.setter
    def disabled(self, disabled: bool) -> None:
        self.input.disabled = disabled

    @property
    def value(self) -> T:
        """The value in use: the last valid entry."""
        return self._value

    @value.setter
    def value(self, value: T) -> None:
        """Show and use ``value``.

        Raises:
            InvalidInput: not what the field takes (field :attr:`name`).
        """
        checked = self.coerce(value)
        with self._lock:
            self._cancel_settle()
            self.input.value = self.format(checked)  # the update callback takes it into use
            self._show_note("")
            if self._value != checked:  # the text was already shown: no callback ran
                self._accept(checked)

    def on_update(self, callback: Callable[[T], None]) -> None:
        """Call ``callback(value)`` whenever a new valid value is taken into use."""
        self._listeners.append(callback)

    def checked(self) -> T:
        """The value for an action that uses it now (Plan, Compute, ...).

        Raises:
            InvalidInput: the field holds an entry that was refused (field :attr:`name`); it
                is put back to the value in use, which the note says.
        """
        with self._lock:
            self._cancel_settle()
            text = self.input.value  # set before any callback runs: the latest typed
            try:
                number = self.parse(text)
            except InvalidInput as exc:
                kept = self.format(self._value)
                # The note first: once the field shows the kept value, the note says why.
                self._show_note(
                    f"**{self.name}**: {self.range_message}; {shown(text)} was refused and "
                    f"the field is back at {kept}{self._unit_suffix}."
                )
                self._putting_back = True
                try:
                    self.input.value = kept
                finally:
                    self._putting_back = False
                raise exc
            if number != self._value:
                self._accept(number)
            return number

    @property
    def _unit_suffix(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def _on_input(self, event: viser.GuiEvent) -> None:
        with self._lock:
            if self._putting_back:  # its note stays
                return
            self._cancel_settle()
            if event.client is None:  # set by the server: in use at once
                self._settled()
                return
            timer = threading.Timer(SETTLE_TIME, self._settled)
            timer.daemon = True
            self._settle = timer
            timer.start()

    def _cancel_settle(self) -> None:
        if self._settle is not None:
            self._settle.cancel()
            self._settle = None

    def _settled(self) -> None:
        with self._lock:
            self._settle = None
            text = self.input.value
            try:
                number = self.parse(text)
            except InvalidInput:
                self._show_note(
                    f"**{self.name}**: {self.range_message}; {shown(text)} is not used, "
                    f"still {self.format(self._value)}{self._unit_suffix}."
                )
                return
            self._show_note("")
            if number != self._value:
                self._accept(number)

    def _accept(self, number: T) -> None:
        self._value = number
        self._show_note("")
        for callback in self._listeners:
            callback(number)

    def _show_note(self, content: str) -> None:
        self.note.content = content
        self.note.visible = bool(content)


class NumberField(TypedField[float]):
    """A labelled number input with a note under it.

    Args:
        gui: Where to add it (inside the current folder).
        label: The input's label, e.g. "Tip speed (mm/s)".
        name: The field's name in messages, e.g. "Tip speed".
        unit: The unit named in messages ("mm/s"; "" for none).
        initial_value: The value in use at first (within ``min``..``max``).
        min: Smallest value accepted.
        max: Largest value accepted.
        hint: Tooltip of the input.
    """

    def __init__(
        self,
        gui: viser.GuiApi,
        label: str,
        *,
        name: str,
        unit: str,
        initial_value: float,
        min: float,
        max: float,
        hint: str | None = None,
    ) -> None:
        self.min = float(min)
        self.max = float(max)
        super().__init__(
            gui, label, name=name, unit=unit, initial_value=float(initial_value), hint=hint
        )

    @property
    def range_message(self) -> str:
        """What the field takes, e.g. "enter a number from 1 to 100 mm/s"."""
        low, high = self.format(self.min), self.format(self.max)
        return f"enter a number from {low} to {high}{self._unit_suffix}"

    def format(self, value: float) -> str:
        """``value`` as the field shows it (``20``, ``2.5``)."""
        return f"{value:g}"

    def coerce(self, value: float) -> float:
        """``value`` if a finite number within the range.

        Raises:
            InvalidInput: it is not (field :attr:`name`).
        """
        return self.parse(repr(float(value)))

    def parse(self, text: str) -> float:
        """The number ``text`` says, if within the range.

        Raises:
            InvalidInput: not a finite number within the range (field :attr:`name`).
        """
        try:
            number = float(text.strip())
        except ValueError:
            number = math.nan
        if not math.isfinite(number) or not self.min <= number <= self.max:
            raise InvalidInput(self.name, self.range_message)
        return number


def shown(text: str) -> str:
    """A typed entry as a note quotes it ("an empty field" for nothing)."""
    text = text.strip()
    return f"“{text[:24]}”" if text else "an empty field"
