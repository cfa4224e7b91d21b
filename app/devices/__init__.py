"""Devices that take tendon commands, and the sources that measure the arm.

``Device`` is the interface; ``SafetyLayer`` clamps every command to the calibrated position and
rate limits before it reaches one. Devices: the simulator, the serial link to the bridge board,
and an emulated bridge on a pseudo-terminal. Pose sources: simulated mocap and a UDP receiver.
"""

from app.devices.base import Device, DeviceState
from app.devices.emulator import EmulatedBridge, EmulatorStats, FaultInjection
from app.devices.mocap import PoseSample, PoseSource, SimulatedMocap, UdpPoseReceiver
from app.devices.motion_refused import (
    ESTOP_MESSAGE,
    CollisionRefused,
    EStopActive,
    MotionRefused,
    ResetRefused,
)
from app.devices.safety import SafetyLayer
from app.devices.serial_link import LinkError, LinkStats, SerialLinkDevice
from app.devices.simulator import SimulatorDevice
from app.devices.stop_reason import StopReason

__all__ = [
    "ESTOP_MESSAGE",
    "CollisionRefused",
    "Device",
    "DeviceState",
    "EStopActive",
    "EmulatedBridge",
    "EmulatorStats",
    "FaultInjection",
    "LinkError",
    "LinkStats",
    "MotionRefused",
    "PoseSample",
    "PoseSource",
    "ResetRefused",
    "SafetyLayer",
    "SerialLinkDevice",
    "SimulatedMocap",
    "SimulatorDevice",
    "StopReason",
    "UdpPoseReceiver",
]
