"""Per-joint servo calibration for the serial backends, kept in a small TOML file.

Two kinds of servo, one file layout (``schema_version = 1``):

* hobby PWM servos behind Firmata (:class:`PulseServo`): the joint angle maps to a pulse
  width, ``pulse_us = zero_us + direction * us_per_rad * q``, clamped to
  ``[min_us, max_us]``;
* Feetech bus servos (:class:`TickServo`): ``ticks = zero_ticks + direction * q *
  4096 / (2 pi)``, clamped to ``[min_ticks, max_ticks]``.

Joint limits come from :mod:`eyehand.robot.model`; a calibration only narrows them (the
pulse or tick range may cover less than the joint range). The packaged defaults are
``data/firmata_uno.toml`` and ``data/feetech_so101.toml``; a user's calibration lives in
``~/.config/eyehand/<backend>.toml`` (``eyehand arm calibrate`` writes it).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import asdict, dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from eyehand.robot.model import GRIPPER_JOINT_NAME, GRIPPER_LIMITS, JOINT_LIMITS, JOINT_NAMES

SCHEMA_VERSION = 1
BACKENDS = ("firmata", "feetech")
DEFAULT_FILES = {"firmata": "firmata_uno.toml", "feetech": "feetech_so101.toml"}
# Arduino's Servo library reads a value below 544 as degrees, not microseconds, and stores
# its attach() limits as (544 - min) / 4 and (2400 - max) / 4: limits off that 4 µs grid
# would be moved by the firmware, so the host could not predict the pulse.
SERVO_LIB_MIN_US, SERVO_LIB_MAX_US, SERVO_LIB_GRID_US = 544, 2400, 4
TICKS_PER_RAD = 4096 / (2 * math.pi)


class CalibrationError(ValueError):
    """A calibration file or value is invalid; the message names the file and the field."""


@dataclass(frozen=True)
class PulseServo:
    """A hobby servo on an Arduino pin, driven with pulse widths in microseconds."""

    name: str
    pin: int
    zero_us: float
    direction: int
    us_per_rad: float
    min_us: int
    max_us: int
    lower: float
    upper: float

    def angle_range(self) -> tuple[float, float]:
        """Joint range (rad) reachable inside both the joint and the pulse limits."""
        a, b = ((u - self.zero_us) / (self.direction * self.us_per_rad)
                for u in (self.min_us, self.max_us))
        return max(self.lower, min(a, b)), min(self.upper, max(a, b))

    def pulse_from_angle(self, q: float) -> int:
        """Whole-µs pulse for angle ``q`` (rad), clamped to the joint and pulse limits."""
        lo, hi = self.angle_range()
        q = min(max(float(q), lo), hi)
        us = round(self.zero_us + self.direction * self.us_per_rad * q)
        return int(min(max(us, self.min_us), self.max_us))

    def angle_from_pulse(self, us: float) -> float:
        return (float(us) - self.zero_us) / (self.direction * self.us_per_rad)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class TickServo:
    """A Feetech bus servo: position in ticks, 4096 per revolution."""

    name: str
    servo_id: int
    zero_ticks: int
    direction: int
    min_ticks: int
    max_ticks: int
    lower: float
    upper: float

    def angle_range(self) -> tuple[float, float]:
        a, b = ((t - self.zero_ticks) / (self.direction * TICKS_PER_RAD)
                for t in (self.min_ticks, self.max_ticks))
        return max(self.lower, min(a, b)), min(self.upper, max(a, b))

    def ticks_from_angle(self, q: float) -> int:
        lo, hi = self.angle_range()
        q = min(max(float(q), lo), hi)
        t = round(self.zero_ticks + self.direction * TICKS_PER_RAD * q)
        return int(min(max(t, self.min_ticks), self.max_ticks))

    def angle_from_ticks(self, ticks: int) -> float:
        return (int(ticks) - self.zero_ticks) / (self.direction * TICKS_PER_RAD)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ArmCalibration:
    """Five joints (in :data:`~eyehand.robot.model.JOINT_NAMES` order) and the gripper."""

    backend: str
    joints: tuple
    gripper: PulseServo | TickServo
    start_pose: tuple[float, ...]
    start_speed: float
    source: str = ""

    @property
    def servos(self) -> tuple:
        return (*self.joints, self.gripper)

    def joint_ranges(self) -> np.ndarray:
        """``(5, 2)`` joint range (rad) the servos can reach within every limit."""
        return np.array([j.angle_range() for j in self.joints])

    def clamp(self, q) -> np.ndarray:
        r = self.joint_ranges()
        return np.clip(np.asarray(q, float), r[:, 0], r[:, 1])

    def to_dict(self) -> dict:
        return {"schema_version": SCHEMA_VERSION, "backend": self.backend,
                "start_pose": list(self.start_pose), "start_speed": self.start_speed,
                "joints": [j.to_dict() for j in self.joints], "gripper": self.gripper.to_dict(),
                "source": self.source}


def default_path(backend: str) -> Path:
    """The packaged default calibration file for ``backend``."""
    _check_backend(backend)
    return Path(str(resources.files("eyehand.robot.backends") / "data" / DEFAULT_FILES[backend]))


def user_path(backend: str) -> Path:
    """Where ``eyehand arm calibrate`` saves: ``$XDG_CONFIG_HOME/eyehand/<backend>.toml``."""
    _check_backend(backend)
    base = os.environ.get("XDG_CONFIG_HOME") or os.path.join(os.path.expanduser("~"), ".config")
    return Path(base) / "eyehand" / f"{backend}.toml"


def _check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise CalibrationError(f"backend must be one of {BACKENDS}, got {backend!r}")


def load_calibration(backend: str, path: str | os.PathLike | None = None) -> ArmCalibration:
    """Read a calibration: ``path``, else the user's file if it exists, else the default."""
    _check_backend(backend)
    if path is None:
        path = user_path(backend) if user_path(backend).exists() else default_path(backend)
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CalibrationError(f"calibration file {path} does not exist") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CalibrationError(f"calibration file {path} is not valid TOML: {exc}") from None
    return parse_calibration(data, backend, str(path))


def parse_calibration(data: dict, backend: str, source: str = "<dict>") -> ArmCalibration:
    """Validate a TOML-shaped dict; every error names ``source`` and the field."""
    def fail(msg):
        raise CalibrationError(f"{source}: {msg}")

    if data.get("schema_version") != SCHEMA_VERSION:
        fail(f"schema_version must be {SCHEMA_VERSION}, got {data.get('schema_version')!r}")
    if data.get("backend") != backend:
        fail(f"backend is {data.get('backend')!r}, expected {backend!r}")
    joints_tbl = data.get("joints", {})
    limits = {**{n: tuple(JOINT_LIMITS[i]) for i, n in enumerate(JOINT_NAMES)},
              GRIPPER_JOINT_NAME: tuple(GRIPPER_LIMITS)}
    servos = []
    for name in (*JOINT_NAMES, GRIPPER_JOINT_NAME):
        tbl = data.get("gripper") if name == GRIPPER_JOINT_NAME else joints_tbl.get(name)
        if not isinstance(tbl, dict):
            fail(f"missing table [{'gripper' if name == GRIPPER_JOINT_NAME else 'joints.' + name}]")
        try:
            servos.append(_parse_servo(backend, name, tbl, *limits[name]))
        except (KeyError, TypeError, ValueError) as exc:
            fail(f"joint {name}: {exc}")
    pins = [getattr(s, "pin", getattr(s, "servo_id", None)) for s in servos]
    if len(set(pins)) != len(pins):
        fail(f"two joints share a {'pin' if backend == 'firmata' else 'servo id'}: {pins}")
    start = data.get("start_pose", [0.0] * 5)
    if len(start) != 5 or not all(isinstance(v, (int, float)) for v in start):
        fail(f"start_pose must be 5 numbers (rad), got {start!r}")
    speed = data.get("start_speed", 0.3)
    if not isinstance(speed, (int, float)) or not speed > 0:
        fail(f"start_speed must be > 0 rad/s, got {speed!r}")
    return ArmCalibration(backend, tuple(servos[:5]), servos[5],
                          tuple(float(v) for v in start), float(speed), source)


def _number(tbl: dict, key: str) -> float:
    value = tbl[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{key} must be a finite number, got {value!r}")
    return value


def _parse_servo(backend, name, tbl, lower, upper):
    direction = tbl.get("direction", 1)
    if direction not in (1, -1):
        raise ValueError(f"direction must be 1 or -1, got {direction!r}")
    if backend == "firmata":
        pin, lo, hi = int(_number(tbl, "pin")), int(_number(tbl, "min_us")), int(_number(tbl, "max_us"))
        if not 2 <= pin <= 13:
            raise ValueError(f"pin must be an Uno servo pin 2..13, got {pin}")
        if not SERVO_LIB_MIN_US <= lo < hi:
            raise ValueError(f"need {SERVO_LIB_MIN_US} <= min_us < max_us, got {lo}, {hi} "
                             "(the Servo library reads values below 544 as degrees)")
        if (lo - SERVO_LIB_MIN_US) % SERVO_LIB_GRID_US or (hi - SERVO_LIB_MAX_US) % SERVO_LIB_GRID_US:
            raise ValueError(f"min_us - 544 and max_us - 2400 must be multiples of 4 µs "
                             f"(the Servo library's limit resolution), got {lo}, {hi}")
        us_per_rad = _number(tbl, "us_per_rad")
        if not us_per_rad > 0:
            raise ValueError(f"us_per_rad must be > 0, got {us_per_rad}")
        return PulseServo(name, pin, float(_number(tbl, "zero_us")), direction, float(us_per_rad),
                          lo, hi, float(lower), float(upper))
    servo_id = int(_number(tbl, "servo_id"))
    if not 0 <= servo_id <= 252:
        raise ValueError(f"servo_id must be 0..252, got {servo_id}")
    lo, hi = int(tbl.get("min_ticks", 0)), int(tbl.get("max_ticks", 4095))
    if not 0 <= lo < hi <= 4095:
        raise ValueError(f"need 0 <= min_ticks < max_ticks <= 4095, got {lo}, {hi}")
    return TickServo(name, servo_id, int(_number(tbl, "zero_ticks")), direction, lo, hi,
                     float(lower), float(upper))


_FIELDS = {"firmata": ("pin", "zero_us", "direction", "us_per_rad", "min_us", "max_us"),
           "feetech": ("servo_id", "zero_ticks", "direction", "min_ticks", "max_ticks")}


def dumps_calibration(cal: ArmCalibration) -> str:
    """TOML text of a calibration (the layout :func:`load_calibration` reads)."""
    def table(header, servo):
        rows = [f"[{header}]"] + [f"{k} = {getattr(servo, k)!r}" for k in _FIELDS[cal.backend]]
        return "\n".join(rows) + "\n"

    head = (f"# eyehand arm calibration ({cal.backend}); angles in rad.\n"
            f"schema_version = {SCHEMA_VERSION}\nbackend = \"{cal.backend}\"\n"
            f"start_pose = [{', '.join(repr(v) for v in cal.start_pose)}]\n"
            f"start_speed = {cal.start_speed!r}\n\n")
    body = "\n".join(table(f"joints.{j.name}", j) for j in cal.joints)
    return head + body + "\n" + table("gripper", cal.gripper)


def save_calibration(cal: ArmCalibration, path: str | os.PathLike) -> Path:
    """Write ``cal`` to ``path`` (parents created); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps_calibration(cal))
    return path


def with_zero(cal: ArmCalibration, index: int, zero: float) -> ArmCalibration:
    """A copy of ``cal`` whose servo ``index`` (0..4 joints, 5 gripper) has a new zero
    (µs for Firmata, ticks for Feetech)."""
    servos = list(cal.servos)
    key = "zero_us" if cal.backend == "firmata" else "zero_ticks"
    servos[index] = replace(servos[index], **{key: type(getattr(servos[index], key))(zero)})
    return replace(cal, joints=tuple(servos[:5]), gripper=servos[5])
