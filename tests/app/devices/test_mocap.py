"""Pose sources: simulated motion capture (rate, latency, noise) and the UDP tracker stream."""

from __future__ import annotations

import json
import math
import socket
import time
from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import wait_for

from app.devices.mocap import SimulatedMocap, UdpPoseReceiver


def pose(x: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = [x, 0.0, 0.3]
    return T


def test_mocap_delivers_frames_on_its_grid_after_the_latency() -> None:
    mocap = SimulatedMocap(rate_hz=120, latency=0.01, position_noise=0.0, orientation_noise=0.0)
    for k in range(600):  # 1 s of truth at 600 Hz moving at 0.1 m/s
        t = k / 600
        mocap.observe(pose(0.1 * t), t=t)
    assert mocap.latest(now=0.005) is None  # the first frame (t = 0) arrives at 10 ms
    sample = mocap.latest(now=0.5)
    assert sample is not None
    assert sample.captured * 120 == pytest.approx(round(sample.captured * 120))
    assert 0.5 - 0.01 - 1 / 120 < sample.captured <= 0.5 - 0.01 + 1e-9
    assert sample.received == pytest.approx(sample.captured + 0.01)
    assert sample.T_base_tip[0, 3] == pytest.approx(0.1 * sample.captured, abs=0.1 / 600)


def test_mocap_noise_has_the_configured_spread() -> None:
    mocap = SimulatedMocap(position_noise=0.001, orientation_noise=math.radians(0.5), seed=3)
    positions, angles = [], []
    for k in range(2400):
        mocap.observe(np.eye(4), t=k / 120)
        sample = mocap.latest(now=k / 120 + 0.0101)
        assert sample is not None
        positions.append(sample.T_base_tip[:3, 3])
        angles.append(math.acos(min(1.0, (np.trace(sample.T_base_tip[:3, :3]) - 1) / 2)))
    assert np.std(np.array(positions), axis=0) == pytest.approx([0.001] * 3, rel=0.15)
    assert np.mean(angles) == pytest.approx(math.radians(0.5) * math.sqrt(8 / math.pi), rel=0.15)


def test_mocap_polls_a_truth_function_in_real_time() -> None:
    mocap = SimulatedMocap(position_noise=0.0, orientation_noise=0.0).start(lambda: pose(0.07))
    try:
        end = time.monotonic() + 2.0
        while mocap.latest() is None and time.monotonic() < end:
            time.sleep(0.01)
        sample = mocap.latest()
        assert sample is not None and sample.T_base_tip[0, 3] == pytest.approx(0.07)
    finally:
        mocap.close()


def test_mocap_refuses_bad_settings_and_poses() -> None:
    with pytest.raises(ValueError, match="rate_hz"):
        SimulatedMocap(rate_hz=0)
    with pytest.raises(ValueError, match="latency"):
        SimulatedMocap(latency=-1)
    with pytest.raises(ValueError, match="4x4"):
        SimulatedMocap().observe(np.eye(3), t=0.0)


@pytest.fixture
def receiver() -> Iterator[UdpPoseReceiver]:
    rx = UdpPoseReceiver(host="127.0.0.1", port=0)
    yield rx
    rx.close()


def send(rx: UdpPoseReceiver, payload: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        tx.sendto(payload, ("127.0.0.1", rx.port))


def test_udp_stream_quaternion_pose(receiver: UdpPoseReceiver) -> None:
    half = math.sqrt(0.5)  # 90 degrees about z
    send(
        receiver,
        json.dumps({"position": [0.1, 0.2, 0.3], "quaternion": [half, 0, 0, half]}).encode(),
    )
    assert wait_for(lambda: receiver.received == 1)
    sample = receiver.latest()
    assert sample is not None
    assert np.allclose(sample.T_base_tip[:3, 3], [0.1, 0.2, 0.3])
    assert np.allclose(sample.T_base_tip[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)


def test_udp_stream_rotation_and_tracker_calibration() -> None:
    T_base_tracker = np.eye(4)
    T_base_tracker[:3, 3] = [0.0, 0.0, -1.0]
    rx = UdpPoseReceiver(T_base_tracker=T_base_tracker)
    try:
        message = {"position": [0.0, 0.0, 1.4], "rotation": np.eye(3).tolist(), "timestamp": 1.0}
        send(rx, json.dumps(message).encode())
        assert wait_for(lambda: rx.received == 1)
        sample = rx.latest()
        assert sample is not None and sample.T_base_tip[2, 3] == pytest.approx(0.4)
    finally:
        rx.close()


@pytest.mark.parametrize(
    "payload",
    [
        b"not json",
        b"\xff\xfe",
        b"[1, 2, 3]",
        json.dumps({"position": [0, 0]}).encode(),
        json.dumps({"position": [0, 0, 0], "quaternion": [2, 0, 0, 0]}).encode(),
        json.dumps({"position": [0, 0, 0], "rotation": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}).encode(),
        json.dumps({"position": [0, 0, 0]}).encode(),
        json.dumps({"position": [0, 0, "x"], "quaternion": [1, 0, 0, 0]}).encode(),
        json.dumps({"position": [0, 0, 0], "quaternion": [1, 0, 0, 0], "extra": 1}).encode(),
    ],
)
def test_udp_garbage_is_counted_and_the_last_good_pose_kept(
    receiver: UdpPoseReceiver, payload: bytes
) -> None:
    send(receiver, json.dumps({"position": [0.1, 0, 0], "quaternion": [1, 0, 0, 0]}).encode())
    assert wait_for(lambda: receiver.received == 1)
    send(receiver, payload)
    assert wait_for(lambda: receiver.rejected == 1)
    assert receiver.last_error
    sample = receiver.latest()
    assert sample is not None and sample.T_base_tip[0, 3] == pytest.approx(0.1)


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.2", "localhost-ish"])
def test_udp_binds_loopback_only(host: str) -> None:
    with pytest.raises(ValueError, match="loopback"):
        UdpPoseReceiver(host=host)
