"""NumberField on a real viser server: what is typed is parsed and range-checked here."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import viser

from app.studio.number_field import NumberField
from app.studio.vector_field import VectorField
from core.errors import InvalidInput


@pytest.fixture
def server() -> Iterator[viser.ViserServer]:
    server = viser.ViserServer(port=0, verbose=False)
    yield server
    server.stop()


def tip_speed(server: viser.ViserServer) -> NumberField:
    return NumberField(
        server.gui,
        "Tip speed (mm/s)",
        name="Tip speed",
        unit="mm/s",
        initial_value=20.0,
        min=1.0,
        max=100.0,
    )


@pytest.mark.parametrize("typed", ["1e9", "abc", "-1e12", "", "nan", "inf", "0.5"])
def test_an_entry_out_of_range_is_noted_and_refused_by_the_action(
    server: viser.ViserServer, typed: str
) -> None:
    field = tip_speed(server)
    field.input.value = typed
    assert field.value == 20.0  # still in use
    assert field.note.visible and "still 20 mm/s" in field.note.content
    assert "enter a number from 1 to 100 mm/s" in field.note.content
    with pytest.raises(InvalidInput) as refused:
        field.checked()
    assert refused.value.field == "Tip speed"
    assert str(refused.value) == "Tip speed: enter a number from 1 to 100 mm/s"
    assert field.input.value == "20" and "back at 20 mm/s" in field.note.content


def test_a_valid_entry_is_taken_into_use_and_clears_the_note(server: viser.ViserServer) -> None:
    field = tip_speed(server)
    used: list[float] = []
    field.on_update(used.append)
    field.input.value = "abc"
    field.input.value = " 2.5e1 "
    assert field.value == 25.0 and used == [25.0] and not field.note.visible
    assert field.checked() == 25.0
    field.value = 40.0
    assert field.input.value == "40" and used == [25.0, 40.0]
    with pytest.raises(InvalidInput):
        field.value = 500.0
    assert field.value == 40.0


def goal_field(server: viser.ViserServer) -> VectorField:
    return VectorField(
        server.gui,
        "Goal (mm, world)",
        name="Goal",
        unit="mm",
        initial_value=(100.0, 0.0, 360.0),
        min=-2000.0,
        max=2000.0,
    )


@pytest.mark.parametrize("typed", ["1e9, 0, 0", "abc", "1, 2", "1, 2, 3, 4", "nan, 0, 0"])
def test_a_vector_that_is_not_three_numbers_in_range_is_refused(
    server: viser.ViserServer, typed: str
) -> None:
    field = goal_field(server)
    field.input.value = typed
    assert field.value == (100.0, 0.0, 360.0) and "still 100, 0, 360 mm" in field.note.content
    with pytest.raises(InvalidInput) as refused:
        field.checked()
    assert refused.value.field == "Goal"
    assert "enter three numbers x, y, z from -2000 to 2000 mm" in str(refused.value)
    assert field.input.value == "100, 0, 360"


def test_a_vector_takes_commas_or_spaces(server: viser.ViserServer) -> None:
    field = goal_field(server)
    field.input.value = "540 300, 1e2"
    assert field.value == (540.0, 300.0, 100.0) and not field.note.visible
