"""The physics twin in a real viser studio: its links drawn, contact coloured, readouts."""

from __future__ import annotations

import numpy as np
import pytest

from app.devices.physics import PhysicsDevice, twin_options
from app.live.controller import StudioController
from app.scenes.scene import load_scene
from app.studio.physics_arm import CONTACT_COLOUR, PHYSICS_COLOUR
from app.studio.studio import Studio
from core import Robot

pytestmark = pytest.mark.processes


def test_the_twin_is_drawn_and_a_wall_contact_turns_red(robot: Robot) -> None:
    device = PhysicsDevice(robot, options=twin_options(robot, load_scene("wall_two_holes")))
    controller = StudioController(robot, device)
    studio = Studio(controller, port=0, scene_name="wall_two_holes")
    try:
        view = studio.physics_arm
        assert view is not None
        assert "No contact" in view.readout.content
        colours = np.asarray(view.links.batched_colors)
        assert (colours == PHYSICS_COLOUR).all()
        device.send_tendon_targets(np.array([[0.0, 0.1, 0.1], [0.08] * 3, [0.08] * 3]))
        device.advance(4000)
        view.update(device.snapshot())
        colours = np.asarray(view.links.batched_colors)
        assert (colours == CONTACT_COLOUR).all(axis=1).any()
        assert "Contact" in view.readout.content and " on wall_" in view.readout.content
        positions = np.asarray(view.links.batched_positions)
        assert np.isclose(positions[:, 2].max(), device.snapshot().T_base_tip[2, 3], atol=0.02)
    finally:
        controller.close()
        studio.stop()


def test_a_twin_folded_onto_the_floor_says_so_and_reset_twin_stands_it_up(robot: Robot) -> None:
    start = robot.straight_tendons(extension=0.05)
    options = twin_options(robot, load_scene("default"))  # as serve builds the twin
    device = PhysicsDevice(robot, options=options, initial=start)
    controller = StudioController(robot, device)
    studio = Studio(controller, port=0, scene_name="default")
    try:
        view = studio.physics_arm
        assert view is not None
        assert "No contact" in view.readout.content and "Beyond" not in view.readout.content
        # Fully extended and leaning 1 mm, the straight arm stands a while, then buckles.
        device.send_tendon_targets(np.array([[0.099, 0.1, 0.1]] * 3))
        for _ in range(60):
            device.advance(500)
            if device.holding().fold_clearance is not None and device.snapshot().at_rest:
                break
        view.update(device.snapshot())
        text = view.readout.content
        assert "on floor (module" in text, text
        assert "Folded" in text and "second rest pose" in text, text  # no payload to blame
        device.advance(10_000)  # ten more seconds without a payload: it stays there
        assert device.holding().fold_clearance is not None
        controller.reset_twin()
        view.update(device.snapshot())
        assert "No contact" in view.readout.content and "Beyond" not in view.readout.content
        assert np.allclose(device.read_state().measured_tendons, start, atol=2e-5)
    finally:
        controller.close()
        studio.stop()
