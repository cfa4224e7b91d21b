"""The studio's lighting: viser's two default directional lights, without shadows, plus a
sky/ground hemisphere light in place of viser's default environment map.

No light casts a shadow. The arm, its ghost and every marker were already drawn without one, so
the shadow map held little more than the base; yet every frame rendered it and every material
sampled it. Under software WebGL (headless Chromium, 2 cores, ``benchmarks/studio_viewers.py
--rounds 3``) the shadows cut the frame rate during an LED drawing from 5.5 to 2.2 frames a
second and made a gizmo drag 2.15x as slow as bare viser's (1.13x without).

The environment map arrives after the first frames (an image fetched, decoded and filtered on
the GPU), and when it does every material's shader is compiled again with it. Under software
WebGL (SwiftShader) that second round of compiles holds the page for seconds. A hemisphere
light gives the same soft fill (bright from above, dim from below) from the first frame, with
one round of compiles. Colours and intensity are set so the arm, base and ground shade as they
did under viser's default map (mean screen colours within a few percent); only the map's faint
white sheen on flat tops is gone.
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
