"""Devices that take tendon commands, and the sources that measure the arm.

Import names from their modules: ``app.devices.base`` (which the server imports at once) does
not pull in the serial link, the emulator or the mocap sources.

Modules:
    base: the interface every tendon device implements, and the state it reports.
    safety: the one gate every tendon command passes (calibrated position and rate limits).
    motion_refused, stop_reason: why a motion was refused, and why a device is stopped.
    motor_device, simulator: the command latch and e-stop of simulated motors; the simulated arm.
    physics/: the MuJoCo twin (gravity, payload, contact with the scene).
    serial_link, link_process: the hardware arm over USB serial, in a process of its own.
    emulator, emulator_wire: the emulated bridge and module boards on a pty or TCP.
    measurements, mocap: what devices measure beyond their tendons; measured tip poses
        (simulated motion capture, or a tracker over UDP).
"""
