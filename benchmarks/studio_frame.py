"""Per-frame cost of a gizmo drag: new target -> warm-started IK -> safety -> scene update.

Runs the real studio (a viser server on a free port, no browser needed) on the simulator and
steps the control loop by hand with a target moving like a drag. Baseline, same run: the same
frames but the scene updated by re-sending the whole deformed body mesh of both arms (what a
naive studio would do) instead of bone poses.

    .venv/bin/python benchmarks/studio_frame.py [--frames 300]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _harness import median_p95_ms

from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.studio.origami_mesh import bone_transforms, skin_vertices
from app.studio.studio import Studio
from core import Robot, Target


def drag_targets(centre: np.ndarray, frames: int) -> list[Target]:
    """A drag along a 4 cm circle around ``centre`` with the end plate kept level."""
    angles = np.linspace(0.0, 4 * np.pi, frames)
    return [
        Target(position=centre + 0.04 * np.array([np.cos(a) - 1.0, np.sin(a), 0.0]), axis=[0, 0, 1])
        for a in angles
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=300)
    args = parser.parse_args()

    robot = Robot()
    device = SimulatorDevice(robot)
    controller = StudioController(robot, device)
    studio = Studio(controller, port=18480)
    device.connect()
    loop = controller.loop
    centre = np.asarray(loop.target.position)
    targets = drag_targets(centre, args.frames)

    for target in targets[:30]:  # warm-up: the first solve compiles the IK
        controller.set_target(target, source="gizmo")
        loop.step()

    def ours(block: list[Target]) -> list[float]:
        times = []
        for target in block:
            t0 = time.perf_counter()
            controller.set_target(target, source="gizmo")
            loop.step()  # IK, safety, device, studio.push_frame inside server.atomic()
            times.append(time.perf_counter() - t0)
        return times

    body = studio.actual.mesh
    naive = {
        drawing: studio.server.scene.add_mesh_simple(
            f"/bench/{name}", body.vertices, body.faces, opacity=0.5, flat_shading=True
        )
        for name, drawing in (("actual", studio.actual), ("planned", studio.ghost))
    }

    def baseline(block: list[Target]) -> list[float]:
        # Same frames and same studio code, but each arm's body is re-sent as a whole mesh.
        saved = {drawing: drawing.update_body for drawing in naive}
        for drawing, handle in naive.items():

            def resend(q: np.ndarray, *, force: bool = False, handle=handle) -> None:
                del force
                handle.vertices = skin_vertices(body, bone_transforms(robot, q, body)).astype(
                    np.float32
                )

            drawing.update_body = resend  # type: ignore[method-assign]
        try:
            return ours(block)
        finally:
            for drawing, method in saved.items():
                drawing.update_body = method  # type: ignore[method-assign]

    # Alternate blocks of frames so both variants see the same machine load.
    ours_times: list[float] = []
    base_times: list[float] = []
    for start in range(0, len(targets), 30):
        block = targets[start : start + 30]
        ours_times += ours(block)
        base_times += baseline(block)
    latest = loop.latest
    ik_ms = 1e3 * latest.solution.solve_time if latest and latest.solution else float("nan")
    device.close()
    studio.stop()

    med, p95 = median_p95_ms(ours_times)
    bmed, bp95 = median_p95_ms(base_times)
    n_bones = studio.actual.mesh.n_bones
    print(f"studio frame (gizmo drag path), {args.frames} frames, {robot.n_modules} modules")
    print(f"  bone poses ({2 * n_bones} bones, 2 arms): median {med:.2f} ms  p95 {p95:.2f} ms")
    print(
        f"  baseline whole-mesh resend ({len(body.vertices)} verts x 2): "
        f"median {bmed:.2f} ms  p95 {bp95:.2f} ms"
    )
    print(f"  ratio ours/baseline: median {med / bmed:.2f}  p95 {p95 / bp95:.2f}")
    print(f"  last IK solve (inside the frame): {ik_ms:.2f} ms")
    print(f"  goal median <= 10 ms: {'met' if med <= 10 else 'NOT met'}")


if __name__ == "__main__":
    main()
