"""Switching the live IK method: the loop keeps serving with the old method until the new one's
kernels are loaded, then solves with the new one; the last switch asked for wins."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from origami_testing import wait_for

from app.devices.safety import SafetyLayer
from app.devices.simulator import SimulatorDevice
from app.live.control_loop import ControlLoop
from core import Robot, Target, forward_kinematics
from core.errors import InvalidInput

ROBOT = Robot()


def _loop() -> ControlLoop:
    sim = SimulatorDevice(ROBOT, initial=ROBOT.straight_tendons(extension=0.05))
    return ControlLoop(ROBOT, SafetyLayer(sim, ROBOT))


def _nudge(loop: ControlLoop, k: int) -> None:
    tip = forward_kinematics(ROBOT, ROBOT.straight_tendons(extension=0.05))[:3, 3]
    loop.set_target(Target(position=tip + np.array([0.002 * (k % 10), 0.0, -0.01]), axis=[0, 0, 1]))


def _loaders() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("ik-kernels-")]


def test_the_loop_solves_with_the_new_method_once_it_is_loaded() -> None:
    loop = _loop()
    loop.step()
    loop.set_method("dls")
    frames = []
    for k in range(2000):  # the loop keeps stepping (and solving) while the kernels load
        _nudge(loop, k)
        frames.append(loop.step())
        if frames[-1].method == "dls":
            break
    assert frames[-1].method == "dls" and loop.method == "dls"
    assert all(f.method == "cost3" for f in frames[:-1])
    assert all(f.solved and f.solution is not None for f in frames)
    assert frames[-1].solution is not None and frames[-1].solution.status == "converged"


def test_the_last_switch_asked_for_wins() -> None:
    loop = _loop()
    loop.set_method("cost1")
    loop.set_method("cost2")
    wait_for(lambda: not _loaders(), timeout=120.0, what="the kernel loads to end")
    assert loop.method == "cost2"
    loop.set_method("cost3")  # loaded before: switches at once
    wait_for(lambda: loop.method == "cost3", timeout=30.0, what="the switch back")
    _nudge(loop, 3)
    frame = loop.step()
    assert frame.method == "cost3" and frame.solution is not None
    np.testing.assert_array_less(-1e-12, frame.planned)


def test_an_unknown_method_is_refused_at_once() -> None:
    loop = _loop()
    with pytest.raises(InvalidInput) as info:
        loop.set_method("newton")  # type: ignore[arg-type]
    assert info.value.field == "method"
    assert loop.method == "cost3" and not _loaders()


def test_preloading_reports_progress_per_method_and_then_switches_at_once() -> None:
    from app.live.kernel_preload import is_loaded, preload_methods

    reports: list[tuple[int, int, str | None]] = []
    tip = forward_kinematics(ROBOT, ROBOT.straight_tendons(extension=0.05))[:3, 3]
    target = Target(position=tip, axis=[0, 0, 1])
    loop = _loop()
    methods = ("dls", "cost2")
    preload_methods(
        robot=ROBOT,
        methods=methods,
        target=target,
        options=loop.options,
        progress=lambda done, total, method: reports.append((done, total, method)),
    )
    wait_for(lambda: reports and reports[-1][2] is None, timeout=120.0, what="the preload")
    assert reports[-1] == (2, 2, None)
    assert all(total == 2 for _, total, _ in reports)
    assert all(is_loaded(ROBOT, m, "position_axis") for m in methods)
    loop.set_method("cost2")  # loaded: applied on this thread, no loader started
    assert loop.method == "cost2"
