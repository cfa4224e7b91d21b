"""The viser studio: the only package that talks to viser.

:class:`app.studio.studio.Studio` is imported from its module (this face imports nothing), so
the server's proxy needs only :mod:`app.studio.proxy_gate` and the REST API answers before viser
has loaded; :mod:`app.studio.launch` builds the studio on a thread of its own beside the API.

Modules:
    studio: the studio, its Teleop and Device folders, chart and gizmo; panels/ one file per
        folder (grow, centreline, paths, workspace, trajectory, feedback, session).
    context: what the panels share.
    arm_drawing, origami_mesh, physics_arm: the drawn arms (measured, ghost, physics twin) and
        their geometry.
    scene_obstacles, camera_framing, lighting, led_trail, translucent_points: the 3D scene.
    tendon_chart, colour_key, colour_legend: the chart and the colours it shares with the arm.
    number_field, count_field, vector_field: typed fields the server checks, with a note.
    scene_click_mode: "clicks in the scene add points", for the panels that have it.
    counted: counts with their noun in the right number.
    downloads: files handed to the browser at once.
    work, work_store: the studio's work as one document, and the file it is kept in.
    launch, proxy_gate: building the studio beside the API; its port open only to the proxy.
"""
