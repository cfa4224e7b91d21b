"""Where measured tip poses come from: simulated motion capture, or a real tracker over UDP.

Every source offers :meth:`PoseSource.latest`: the newest :class:`PoseSample` that has
*arrived* (capture time + latency <= now), or None. Poses are ``T_base_tip`` (4, 4) in the
robot base frame, metres.

UDP stream format (one JSON object per datagram, UTF-8), e.g. from an OptiTrack/NatNet
bridge script::

    {"position": [x, y, z], "quaternion": [w, x, y, z], "timestamp": 12.345}

``position`` in metres; the rotation either as ``quaternion`` (scalar first, normalized on
receipt) or ``rotation`` (3x3 row-major); ``timestamp`` (s, the tracker's clock) is optional.
Poses are given in the tracker frame and mapped by ``T_base_tracker``.
"""

from __future__ import annotations

import abc
import ipaddress
import json
import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from app.process.threads import PeriodicThread, StoppableThread

MAX_DATAGRAM = 4096


@dataclass(frozen=True, eq=False)
class PoseSample:
    """One measured tip pose.

    Attributes:
        T_base_tip: Tip pose in the robot base frame (4, 4) (m).
        captured: When the pose was captured (s, the consumer's monotonic clock).
        received: When it became available (s, same clock).
    """

    T_base_tip: NDArray[np.float64]
    captured: float
    received: float


class PoseSource(abc.ABC):
    """A stream of measured tip poses."""

    @abc.abstractmethod
    def latest(self, *, now: float | None = None) -> PoseSample | None:
        """The newest sample available at ``now`` (default: the source's clock), or None."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release resources (threads, sockets)."""


def _rotation_from_vector(v: NDArray[np.float64]) -> NDArray[np.float64]:
    angle = float(np.linalg.norm(v))
    if angle < 1e-15:
        return np.eye(3)
    k = v / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


class SimulatedMocap(PoseSource):
    """Motion capture of a simulated arm: fixed frame rate, latency and Gaussian noise.

    Feed the true pose with :meth:`observe` as the simulation advances (or let
    :meth:`start` poll a truth function in real time); frames are captured on the
    ``rate_hz`` grid and become available ``latency`` seconds later.

    Args:
        rate_hz: Capture rate (Hz); OptiTrack as in the paper: 120.
        latency: Capture-to-delivery delay (s).
        position_noise: Standard deviation of position noise per axis (m).
        orientation_noise: Standard deviation of the rotation-noise vector per axis (rad).
        seed: Noise generator seed.
        clock: Monotonic clock (s) used when ``now``/``t`` is not given.
    """

    def __init__(
        self,
        *,
        rate_hz: float = 120.0,
        latency: float = 0.01,
        position_noise: float = 0.0002,
        orientation_noise: float = math.radians(0.1),
        seed: int = 0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not math.isfinite(rate_hz) or not 1.0 <= rate_hz <= 10000.0:
            raise ValueError(f"mocap: rate_hz must be in [1, 10000], got {rate_hz}")
        for name, value in (
            ("latency", latency),
            ("position_noise", position_noise),
            ("orientation_noise", orientation_noise),
        ):
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"mocap: {name} must be a finite number >= 0, got {value}")
        self.rate_hz = float(rate_hz)
        self.latency = float(latency)
        self.position_noise = float(position_noise)
        self.orientation_noise = float(orientation_noise)
        self._rng = np.random.default_rng(seed)
        self._clock = clock
        self._lock = threading.Lock()
        self._next_frame: float | None = None
        self._frames: deque[PoseSample] = deque(maxlen=1024)
        self._worker: PeriodicThread | None = None

    def observe(self, T_true: ArrayLike, *, t: float | None = None) -> None:
        """Report the true tip pose at time ``t``; captures every frame due by ``t``."""
        T = np.asarray(T_true, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError("mocap: T_true must be a finite 4x4 transform")
        now = self._clock() if t is None else float(t)
        period = 1.0 / self.rate_hz
        with self._lock:
            if self._next_frame is None:
                self._next_frame = math.ceil(now * self.rate_hz) / self.rate_hz
            while self._next_frame <= now + 1e-12:
                captured = self._next_frame
                self._frames.append(
                    PoseSample(
                        T_base_tip=self._noisy(T),
                        captured=captured,
                        received=captured + self.latency,
                    )
                )
                self._next_frame = captured + period

    def _noisy(self, T: NDArray[np.float64]) -> NDArray[np.float64]:
        out = T.copy()
        out[:3, 3] += self._rng.normal(0.0, self.position_noise, 3)
        out[:3, :3] = (
            _rotation_from_vector(self._rng.normal(0.0, self.orientation_noise, 3)) @ T[:3, :3]
        )
        return out

    def latest(self, *, now: float | None = None) -> PoseSample | None:
        """The newest frame whose delivery time has passed."""
        t = self._clock() if now is None else float(now)
        with self._lock:
            for sample in reversed(self._frames):
                if sample.received <= t + 1e-12:
                    return sample
        return None

    def start(self, truth: Callable[[], ArrayLike]) -> SimulatedMocap:
        """Poll ``truth()`` (a 4x4 pose) at the capture rate in a daemon thread; returns self."""
        if self._worker is None:
            self._worker = PeriodicThread(
                lambda: self.observe(truth()),
                period=0.5 / self.rate_hz,
                name="simulated-mocap",
                skip=(ValueError,),  # a bad truth sample is skipped
            )
        self._worker.start()
        return self

    def close(self) -> None:
        """Stop the polling thread, if any."""
        if self._worker is not None:
            self._worker.stop()


def _parse_pose(data: Any) -> NDArray[np.float64]:
    """T_tracker_tip from a decoded JSON datagram; ValueError explains what is wrong."""
    if not isinstance(data, dict):
        raise ValueError("pose datagram: expected a JSON object")
    unknown = set(data) - {"position", "quaternion", "rotation", "timestamp"}
    if unknown:
        raise ValueError(f"pose datagram: unknown keys {sorted(unknown)}")
    position = np.asarray(data.get("position"), dtype=float)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        raise ValueError("pose datagram: 'position' must be 3 finite numbers (m)")
    if ("quaternion" in data) == ("rotation" in data):
        raise ValueError("pose datagram: give exactly one of 'quaternion' or 'rotation'")
    if "quaternion" in data:
        q = np.asarray(data["quaternion"], dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)):
            raise ValueError("pose datagram: 'quaternion' must be 4 finite numbers [w, x, y, z]")
        norm = float(np.linalg.norm(q))
        if not 0.9 < norm < 1.1:
            raise ValueError(f"pose datagram: quaternion norm {norm:.3f} is not ~1")
        w, x, y, z = q / norm
        R = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
    else:
        R = np.asarray(data["rotation"], dtype=float)
        if R.shape != (3, 3) or not np.all(np.isfinite(R)):
            raise ValueError("pose datagram: 'rotation' must be a 3x3 array of finite numbers")
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-3 or np.linalg.det(R) < 0:
            raise ValueError("pose datagram: 'rotation' is not a rotation matrix")
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, position
    return T


class UdpPoseReceiver(PoseSource):
    """Receives tracker poses as JSON datagrams on a loopback UDP port.

    Args:
        host: Loopback address to bind (only loopback is allowed).
        port: UDP port; 0 picks a free one (see :attr:`port`).
        T_base_tracker: Pose of the tracker frame in the robot base frame (4, 4); default I.
        latency: Assumed capture-to-receipt delay, subtracted for ``captured`` (s).
        clock: Monotonic clock (s).
    """

    def __init__(
        self,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        T_base_tracker: ArrayLike | None = None,
        latency: float = 0.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        try:
            loopback = ipaddress.ip_address(host).is_loopback
        except ValueError:
            loopback = False
        if not loopback:
            raise ValueError(f"udp pose receiver: host must be a loopback address, got {host!r}")
        if not 0 <= port <= 65535:
            raise ValueError(f"udp pose receiver: port must be in [0, 65535], got {port}")
        T = np.eye(4) if T_base_tracker is None else np.asarray(T_base_tracker, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise ValueError("udp pose receiver: T_base_tracker must be a finite 4x4 transform")
        self.T_base_tracker = T
        self.latency = float(latency)
        self.received = 0
        self.rejected = 0
        self.last_error: str | None = None
        self._clock = clock
        self._lock = threading.Lock()
        self._latest: PoseSample | None = None
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind((host, port))
        self._socket.settimeout(0.1)
        self._worker = StoppableThread(self._run, name="udp-pose-receiver")
        self._worker.start()

    @property
    def port(self) -> int:
        """The bound UDP port."""
        return int(self._socket.getsockname()[1])

    def _run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            try:
                data, _ = self._socket.recvfrom(MAX_DATAGRAM)
            except TimeoutError:
                continue
            except OSError:
                break
            now = self._clock()
            try:
                T = self.T_base_tracker @ _parse_pose(json.loads(data.decode("utf-8")))
            except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError is a ValueError
                with self._lock:
                    self.rejected += 1
                    self.last_error = str(exc)
                continue
            with self._lock:
                self.received += 1
                self._latest = PoseSample(T_base_tip=T, captured=now - self.latency, received=now)

    def latest(self, *, now: float | None = None) -> PoseSample | None:
        """The newest valid pose received (``now`` is ignored: receipt is delivery)."""
        with self._lock:
            return self._latest

    def close(self) -> None:
        """Stop receiving and close the socket."""
        self._worker.stop()
        self._socket.close()
