"""STS3215 control table as plain data, plus the value encodings it needs.

Names and addresses follow Feetech's SMS/STS memory table (the same table LeRobot's
``STS_SMS_SERIES_CONTROL_TABLE`` holds). Words are little-endian on the STS series.
"""

from __future__ import annotations

# name: (address, size in bytes)
STS3215_CONTROL_TABLE: dict[str, tuple[int, int]] = {
    # EEPROM
    "Firmware_Major_Version": (0, 1),
    "Firmware_Minor_Version": (1, 1),
    "Model_Number": (3, 2),
    "ID": (5, 1),
    "Baud_Rate": (6, 1),
    "Return_Delay_Time": (7, 1),
    "Response_Status_Level": (8, 1),
    "Min_Position_Limit": (9, 2),
    "Max_Position_Limit": (11, 2),
    "Max_Temperature_Limit": (13, 1),
    "Max_Voltage_Limit": (14, 1),
    "Min_Voltage_Limit": (15, 1),
    "Max_Torque_Limit": (16, 2),
    "Phase": (18, 1),
    "Unloading_Condition": (19, 1),
    "LED_Alarm_Condition": (20, 1),
    "P_Coefficient": (21, 1),
    "D_Coefficient": (22, 1),
    "I_Coefficient": (23, 1),
    "Minimum_Startup_Force": (24, 2),
    "CW_Dead_Zone": (26, 1),
    "CCW_Dead_Zone": (27, 1),
    "Protection_Current": (28, 2),
    "Angular_Resolution": (30, 1),
    "Homing_Offset": (31, 2),
    "Operating_Mode": (33, 1),
    "Protective_Torque": (34, 1),
    "Protection_Time": (35, 1),
    "Overload_Torque": (36, 1),
    # SRAM
    "Torque_Enable": (40, 1),
    "Acceleration": (41, 1),
    "Goal_Position": (42, 2),
    "Goal_Time": (44, 2),
    "Goal_Velocity": (46, 2),
    "Torque_Limit": (48, 2),
    "Lock": (55, 1),
    "Present_Position": (56, 2),
    "Present_Velocity": (58, 2),
    "Present_Load": (60, 2),
    "Present_Voltage": (62, 1),
    "Present_Temperature": (63, 1),
    "Status": (65, 1),
    "Moving": (66, 1),
    "Present_Current": (69, 2),
}

# Registers holding sign-magnitude values: name -> index of the sign bit.
STS3215_SIGN_BITS = {"Homing_Offset": 11, "Goal_Velocity": 15, "Present_Velocity": 15,
                     "Present_Load": 10}

STS3215_MODEL_NUMBER = 777
STS3215_TICKS_PER_REV = 4096
STS3215_MAX_TICK = 4095
# Goal_Velocity / Present_Velocity unit: ticks per second (STS manual, "0.0146 rpm").
STS3215_DEFAULT_BAUD = 1_000_000


def register(name: str) -> tuple[int, int]:
    """``(address, size)`` of a register, with a clear error for an unknown name."""
    try:
        return STS3215_CONTROL_TABLE[name]
    except KeyError:
        raise KeyError(f"no register {name!r} in the STS3215 control table") from None


def encode_value(name: str, value: int) -> bytes:
    """Little-endian bytes of ``value`` for register ``name`` (sign-magnitude if signed)."""
    _, size = register(name)
    value = int(value)
    sign_bit = STS3215_SIGN_BITS.get(name)
    if sign_bit is not None:
        if abs(value) >= 1 << sign_bit:
            raise ValueError(f"{name}={value} does not fit {sign_bit} magnitude bits")
        value = (-value) | (1 << sign_bit) if value < 0 else value
    if not 0 <= value < 1 << (8 * size):
        raise ValueError(f"{name}={value} does not fit in {size} byte(s)")
    return value.to_bytes(size, "little")


def decode_value(name: str, data: bytes) -> int:
    """Inverse of :func:`encode_value`."""
    _, size = register(name)
    if len(data) != size:
        raise ValueError(f"{name} needs {size} byte(s), got {len(data)}")
    value = int.from_bytes(bytes(data), "little")
    sign_bit = STS3215_SIGN_BITS.get(name)
    if sign_bit is not None and value & (1 << sign_bit):
        value = -(value & ~(1 << sign_bit))
    return value
