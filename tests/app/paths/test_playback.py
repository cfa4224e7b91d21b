"""LED playback: re-timing within the tendon speed limit, the delayed LED track, and the control
loop switching the device's LED in the command stream."""

from __future__ import annotations

import numpy as np
import pytest

from app.devices.safety import SafetyLayer
from app.devices.simulator import SimulatorDevice
from app.live.control_loop import ControlLoop
from app.paths.playback import SPEED_MARGIN, LedPlayback
from core import Robot
from core.paths import default_drawing_plane, plan_led_path

ROBOT = Robot()


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_led_follows_the_track_with_its_delay_and_goes_off_when_paused_or_done() -> None:
    q = np.repeat(ROBOT.straight_tendons(extension=0.05)[None], 11, axis=0)
    led = np.array([False] * 3 + [True] * 4 + [False] * 4)
    clock = FakeClock()
    device = SimulatorDevice(ROBOT, initial=q[0], clock=clock)
    loop = ControlLoop(ROBOT, SafetyLayer(device, ROBOT, clock=clock), clock=clock)
    playback = LedPlayback(q, led=led, dt=0.1, led_delay=0.05)
    loop.set_playback(playback)
    seen = []
    for _ in range(24):
        loop.step()
        seen.append((round(clock.t, 3), device.read_state().led))
        clock.t += 0.05
    on_times = [t for t, on in seen if on]
    assert on_times[0] == pytest.approx(0.35)  # on from step 3 (0.3 s) + 0.05 s delay
    assert on_times[-1] == pytest.approx(0.7)  # off from step 7 (0.7 s) + 0.05 s delay
    assert not seen[-1][1]  # finished: off
    playback.seek(4.0)
    playback.play()
    loop.step()
    assert device.read_state().led
    playback.pause()
    loop.step()
    assert not device.read_state().led
    playback.play()
    loop.step()
    assert device.read_state().led
    loop.set_playback(None)  # back to teleop: the playback that lit the LED is gone
    loop.step()
    assert not device.read_state().led


def test_a_sped_up_plan_keeps_within_the_tendon_speed_limit() -> None:
    plane = default_drawing_plane(ROBOT)
    stroke = plane.from_plane(np.array([[-0.02, 0.0], [0.02, 0.0], [0.02, 0.02]]))
    plan = plan_led_path(ROBOT, [stroke], plane=plane, tip_speed=0.03, compare_stepwise=False)
    v = ROBOT.actuation.max_tendon_speed
    slow = LedPlayback.from_plan(plan, max_tendon_speed=v, speed=0.5)
    fast = LedPlayback.from_plan(plan, max_tendon_speed=v, speed=8.0)
    assert slow.duration == pytest.approx(2 * plan.duration, abs=0.05)
    assert fast.duration < plan.duration
    for playback in (slow, fast):
        rate = np.abs(np.diff(playback.tendons, axis=0)).max() / playback.dt
        assert rate <= SPEED_MARGIN * v + 1e-9
        assert playback.led.any() and not playback.led[0] and not playback.led[-1]
    start = ROBOT.straight_tendons(extension=0.01)
    moved = LedPlayback.from_plan(plan, max_tendon_speed=v, start=start)
    np.testing.assert_allclose(moved.tendons[0], start)
    assert moved.steps > LedPlayback.from_plan(plan, max_tendon_speed=v).steps
    with pytest.raises(ValueError, match="speed"):
        LedPlayback.from_plan(plan, max_tendon_speed=v, speed=0.0)
    with pytest.raises(ValueError, match="led must have shape"):
        LedPlayback(plan.tendons, led=np.zeros(2, dtype=bool), dt=0.1)
