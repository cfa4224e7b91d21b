"""A studio on a robot this machine has never compiled for: up and solving at once on casadi's
virtual machine, Teleop naming the kernels compiled in the background until they are in."""

from __future__ import annotations

from pathlib import Path

import pytest
from origami_testing import RunningStudio, wait_for

from core import Robot
from core.kernel_cache import compiling, wait_for_builds
from core.robot import ModuleSpec

pytestmark = pytest.mark.processes  # runs gcc


def test_teleop_names_the_kernels_compiling_and_drops_the_line_once_they_are_in(
    running_studio: RunningStudio, empty_kernel_cache: Path
) -> None:
    robot = Robot(name="one-module-lab-arm", modules=(ModuleSpec(radius=0.0443),))
    with running_studio(robot=robot, start=True) as studio:
        wait_for(lambda: studio.kernels_ready, timeout=120.0, what="every method's kernels")
        wait_for(
            lambda: "in the background (ik_" in studio.readout.content,
            timeout=60.0,
            what="Teleop naming the kernels being compiled",
        )
        assert compiling(), "the line is shown only while kernels compile"
        assert wait_for_builds(600.0)
        wait_for(
            lambda: "Compiling" not in studio.readout.content,
            timeout=60.0,
            what="the line gone with the last build",
        )
        assert "**pos err**" in studio.readout.content  # it solved all along
