"""Feetech STS/SCS bus servos (the SO-101's STS3215): protocol, register table, bus,
emulator and the :class:`~eyehand.robot.backends.feetech.backend.FeetechBackend`."""
