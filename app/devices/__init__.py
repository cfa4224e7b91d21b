"""Devices that take tendon commands, and the sources that measure the arm.

``Device`` is the interface; ``SafetyLayer`` clamps every command to the calibrated position and
rate limits before it reaches one. Devices: the simulator, the serial link to the bridge board,
and an emulated bridge on a pseudo-terminal. Pose sources: simulated mocap and a UDP receiver.

Names load from their modules on first use: ``import app.devices.base`` (the server does at
once) does not pull in the serial link, the emulator or the mocap sources.
"""

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.devices.base import Device, DeviceState
    from app.devices.emulator import EmulatedBridge, EmulatorStats, FaultInjection
    from app.devices.mocap import PoseSample, PoseSource, SimulatedMocap, UdpPoseReceiver
    from app.devices.motion_refused import (
        ESTOP_MESSAGE,
        CollisionRefused,
        EStopActive,
        HomingRefused,
        MotionRefused,
        ResetRefused,
    )
    from app.devices.safety import SafetyLayer
    from app.devices.serial_link import LinkError, LinkStats, SerialLinkDevice
    from app.devices.simulator import SimulatorDevice
    from app.devices.stop_reason import StopReason

_MODULES: dict[str, str] = {
    "Device": "base",
    "DeviceState": "base",
    "EmulatedBridge": "emulator",
    "EmulatorStats": "emulator",
    "FaultInjection": "emulator",
    "PoseSample": "mocap",
    "PoseSource": "mocap",
    "SimulatedMocap": "mocap",
    "UdpPoseReceiver": "mocap",
    "ESTOP_MESSAGE": "motion_refused",
    "CollisionRefused": "motion_refused",
    "EStopActive": "motion_refused",
    "HomingRefused": "motion_refused",
    "MotionRefused": "motion_refused",
    "ResetRefused": "motion_refused",
    "SafetyLayer": "safety",
    "LinkError": "serial_link",
    "LinkStats": "serial_link",
    "SerialLinkDevice": "serial_link",
    "SimulatorDevice": "simulator",
    "StopReason": "stop_reason",
}
"""Each public name and the module of this package that defines it."""


def __getattr__(name: str) -> Any:
    if name in _MODULES:
        return getattr(importlib.import_module(f"app.devices.{_MODULES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "ESTOP_MESSAGE",
    "CollisionRefused",
    "Device",
    "DeviceState",
    "EStopActive",
    "EmulatedBridge",
    "EmulatorStats",
    "FaultInjection",
    "HomingRefused",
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
