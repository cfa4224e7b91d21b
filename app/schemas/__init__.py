"""The JSON contract shared by the REST API, the batch jobs and the CLI (pydantic models, SI
units), and the conversions between it and the core's objects. No FastAPI here.

Import names from their modules, so a process that needs one part of the contract (e.g.
``python -m app batch`` of IK targets) does not build every model.

Modules:
    base: strict models, finite numbers, vectors, tendon arrays and the shared field texts.
    ik, ik_results: the IK and FK contract; the IK calls REST and the jobs share.
    grow: desired arcs, growth requests and results, insertion planning.
    paths: drawing planes, text and drawings to strokes, LED plans.
    workspace: which tip positions the arm reaches for a target kind.
    robot, device, studio: the robot description, the device's report, the live studio.
    studio_work: the studio's work as one versioned document.
"""
