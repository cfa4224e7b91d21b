"""What the studio sends its viewers during a playback, read as a browser reads it: viser's
websocket on the studio's real port (the scene replayed to a new tab, then the live stream)."""

from __future__ import annotations

import asyncio
import threading
import time
from collections.abc import Iterator
from typing import Any

import msgspec
import numpy as np
import pytest
import viser
import websockets
import zstandard
from origami_testing import RunningStudio, wait_for
from websockets.asyncio.client import connect

from app.studio.origami_mesh import bone_transforms
from app.studio.studio import Studio
from core import Target

pytestmark = pytest.mark.processes


class Viewer:
    """A viser client on ``port`` in a thread: every message it is sent, decoded, in order.

    Attributes:
        replay: The messages replayed on connect (the scene a new tab gets).
        live: The messages after the replay.
    """

    def __init__(self, port: int) -> None:
        self.replay: list[dict[str, Any]] = []
        self.live: list[dict[str, Any]] = []
        self.replayed = threading.Event()
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._uri = f"ws://127.0.0.1:{port}"
        self._thread = threading.Thread(target=lambda: asyncio.run(self._read()), daemon=True)
        self._thread.start()
        assert self.replayed.wait(60.0), "the viewer got no replay of the scene"

    async def _read(self) -> None:
        protocol = websockets.Subprotocol(f"viser-v{viser.__version__}")
        decompress = zstandard.ZstdDecompressor()
        async with connect(self._uri, subprotocols=[protocol], max_size=None) as ws:
            while not self._closing.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                assert isinstance(frame, bytes)
                size = int.from_bytes(frame[:8], "little")
                end = 16 + int.from_bytes(frame[8:16], "little")
                inner = decompress.decompress(frame[16:end], max_output_size=size)
                for message in msgspec.msgpack.decode(inner)["messages"]:
                    with self._lock:
                        if message["type"] == "ReplayDoneMessage":
                            self.replayed.set()
                        elif self.replayed.is_set():
                            self.live.append(message)
                        else:
                            self.replay.append(message)

    def take_live(self) -> list[dict[str, Any]]:
        """The live messages so far (and forget them)."""
        with self._lock:
            taken, self.live = self.live, []
        return taken

    def close(self) -> None:
        self._closing.set()
        self._thread.join(timeout=10.0)


def naming(messages: list[dict[str, Any]], prefix: str) -> list[dict[str, Any]]:
    """The messages about scene nodes at or under ``prefix``."""
    return [m for m in messages if str(m.get("name", "")).startswith(prefix)]


@pytest.fixture
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def play_trajectory(studio: Studio, *, steps: int = 300, dt: float = 0.05) -> None:
    """Play a sweep of the tendons (15 s at speed 1) that keeps the arm moving."""
    robot = studio.robot
    u = 0.5 + 0.4 * np.sin(np.linspace(0.0, 6 * np.pi, steps))[:, None, None]
    tendons = robot.tendon_lower + u * (robot.tendon_upper - robot.tendon_lower)
    tendons[:, :, 1:] = robot.tendon_lower[:, 1:] + 0.5 * (
        robot.tendon_upper[:, 1:] - robot.tendon_lower[:, 1:]
    )  # one tendon of each module sweeps: the arm bends to and fro
    studio.controller.play(tendons, dt=dt, name="sweep")


def scene_state(studio: Studio) -> list[dict[str, Any]]:
    """The scene messages viser holds for a new tab (what it replays), as a recording of the
    scene taken now starts with them."""
    recording = studio.server.get_scene_serializer().serialize()
    size = int.from_bytes(recording[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(recording[8:], max_output_size=size)
    length = int.from_bytes(inner[:8], "little")
    return [message for _, message in msgspec.msgpack.decode(inner[8 : 8 + length])["messages"]]


def test_the_scene_a_new_tab_gets_does_not_grow_with_an_led_drawing(studio: Studio) -> None:
    panel = studio.paths_panel
    panel.height.value = 40.0  # mm
    panel.tip_speed.value = 10.0  # mm/s: a drawing of about 50 s
    assert panel.set_text("WPI")
    plan = panel.plan()
    assert plan is not None and plan.reachable
    assert panel.play()
    device = studio.controller.device
    wait_for(lambda: device.read_state().led, timeout=120.0, what="the LED on")
    wait_for(lambda: len(panel.trail.points) >= 20, timeout=120.0, what="the trail begun")
    early = scene_state(studio)
    drawn = len(panel.trail.points)
    wait_for(  # more poses than the trail holds per node: a node or more added since
        lambda: len(panel.trail.points) >= drawn + 300, timeout=120.0, what="300 more poses"
    )
    late = scene_state(studio)
    assert panel.handle is not None and panel.handle.phase == "playing"  # still drawing
    # Every pose sent replaces the one before; only the trail adds a node per 256 segments.
    assert len(late) <= len(early) + 10
    outside_trail = [m for m in late if not str(m.get("name", "")).startswith("/robot/led")]
    assert len(outside_trail) <= len(early)


def test_a_hidden_ghost_sends_nothing_during_a_playback_and_shows_the_plan_when_shown(
    studio: Studio,
) -> None:
    studio.show_ghost.value = False  # as the "Show planned (ghost)" checkbox unticked
    play_trajectory(studio)
    viewer = Viewer(studio.port)
    try:
        viewer.take_live()
        wait_for(
            lambda: len(naming(viewer.live, "/robot/actual/body")) > 200,
            what="the playback's arm poses at the viewer",
        )
        assert naming(viewer.take_live(), "/robot/planned") == []
        studio.show_ghost.value = True
        wait_for(lambda: studio.ghost.visible, what="the ghost shown (the plan leads the arm)")

        def ghost_types() -> set[str]:
            return {m["type"] for m in naming(viewer.live, "/robot/planned")}

        # The viewer gets its pose and its visibility (posed when it is shown).
        wait_for(
            lambda: {"SetBonePositionMessage", "SetSceneNodeVisibilityMessage"} <= ghost_types(),
            what="the shown ghost at the viewer",
        )
    finally:
        viewer.close()

    def drawn_at_the_plan() -> bool:
        frame = studio.controller.loop.latest
        if frame is None or not studio.ghost.visible:
            return False
        expected = bone_transforms(studio.robot, frame.planned, studio.ghost.mesh)[:, :3, 3]
        got = np.array([bone.position for bone in studio.ghost.body.bones])
        return bool(np.allclose(got, expected, atol=1e-6))

    wait_for(drawn_at_the_plan, what="the ghost drawn at the current plan")


def test_the_ghost_unticked_while_a_frame_shows_it_stays_hidden(studio: Studio) -> None:
    ghost = studio.ghost
    show = ghost.set_visible
    about_to_show, unticked = threading.Event(), threading.Event()
    shown_after_untick: list[bool] = []

    def show_late(visible: bool) -> None:
        if visible and not ghost.visible and not about_to_show.is_set():
            about_to_show.set()  # a frame read the box ticked; the user unticks it meanwhile
            unticked.wait(timeout=2.0)
        show(visible)
        if unticked.is_set() and ghost.visible:
            shown_after_untick.append(True)

    ghost.set_visible = show_late
    play_trajectory(studio)  # the plan leads the arm: a frame shows the ghost
    assert about_to_show.wait(60.0), "no frame showed the ghost"

    def untick() -> None:  # as a click on "Show planned (ghost)" (a viser thread)
        studio.show_ghost.value = False
        unticked.set()

    clicker = threading.Thread(target=untick)
    clicker.start()
    clicker.join(timeout=30.0)
    frames: list[bool] = []
    studio.controller.add_frame_listener(lambda frame: frames.append(ghost.visible))
    wait_for(lambda: len(frames) >= 3, what="frames after the untick")
    assert not ghost.visible and not any(frames)
    assert shown_after_untick == []


def drag_to(controller: Any, position: Any) -> None:
    controller.set_target(Target(position=position, axis=[0.0, 0.0, 1.0]), source="gizmo")


def test_a_drag_does_not_rewrite_the_teleop_readout_every_frame(
    running_studio: RunningStudio,
) -> None:
    with running_studio() as studio:  # stepped by hand: one frame per gizmo event
        controller, loop = studio.controller, studio.controller.loop
        wait_for(lambda: studio.kernels_ready, timeout=300.0, what="the IK kernels loaded")
        # Past the arm's reach: the best effort's position error grows with every event, so
        # every frame's readout differs from the one before.
        start = np.array([0.45, 0.0, 0.3])
        for k in range(5):  # the first-solve note shown and gone
            drag_to(controller, start - np.array([0.001 * (5 - k), 0.0, 0.0]))
            loop.step()
        viewer = Viewer(studio.port)
        try:
            viewer.take_live()
            frames = 60
            period = 1.0 / loop.rate_hz
            for k in range(frames):  # a drag on outwards at the loop's rate, 0.5 mm per event
                drag_to(controller, start + np.array([0.0005 * k, 0.0, 0.0]))
                loop.step()
                time.sleep(period)
            time.sleep(0.3)
            loop.step()  # a frame after the drag: the readout catches up with its last solve
            uuid = studio.readout._impl.uuid

            def rewrites() -> list[dict[str, Any]]:
                return [m for m in viewer.live if m.get("uuid") == uuid]

            now = studio.readout.content
            assert "**pos err**" in now  # the figures of the drag's last solve
            wait_for(
                lambda: [m["updates"].get("_markdown") for m in rewrites()][-1:] == [now],
                timeout=60.0,
                what="the viewer's readout showing the drag's last solve",
            )
            shown = rewrites()
        finally:
            viewer.close()
        assert len(shown) < frames // 2  # not once per frame: at most a few times a second
