"""The studio's lighting: viser's two default directional lights, without shadows, plus a
sky/ground hemisphere light in place of viser's default environment map.

No light casts a shadow: the arm, its ghost and the markers were drawn without one, and under
software WebGL the shadow map cut a playback's frame rate to less than half. The hemisphere light
stands in for viser's environment map, which arrives after the first frames and makes every
material compile again. Measurements: ``docs/decisions.md``.
"""

from __future__ import annotations

import viser

SKY_COLOUR = (255, 255, 255)
"""Fill from above (RGB)."""
GROUND_COLOUR = (90, 80, 80)
"""Fill from below, the ground's warm bounce light (RGB)."""
FILL_INTENSITY = 3.2
"""Hemisphere light intensity (three.js units)."""


def configure_lighting(server: viser.ViserServer) -> viser.HemisphereLightHandle:
    """Light the studio's scene from the first frame, without an environment map or shadows.

    The hemisphere light's sky is world +z (the node's position is its direction).
    """
    scene = server.scene
    scene.configure_environment_map(None)
    scene.configure_default_lights(enabled=True, cast_shadow=False)
    return scene.add_light_hemisphere(
        "/lights/fill",
        sky_color=SKY_COLOUR,
        ground_color=GROUND_COLOUR,
        intensity=FILL_INTENSITY,
        position=(0.0, 0.0, 1.0),
    )
