"""Devices that take tendon commands: the simulator and the serial hardware link."""
