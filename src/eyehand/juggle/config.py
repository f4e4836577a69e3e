"""Every physical parameter of the juggler, with the report's reconstructed defaults.

The source is a control-systems course progress report (RPI ECSE-4962, the "double arm
juggling system"); its extracted text lost many digits, so the numbers below are our best
reading (see ``../shared/docs/SOURCES.md``) and each one is a field you can change.

All values are SI at the *output shaft* unless a name says otherwise: torque in N·m,
inertia in kg·m², viscous friction in N·m·s/rad, angles in rad.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, replace

import numpy as np


@dataclass(frozen=True)
class AxisConfig:
    """One joint of the pan-tilt mechanism: tau = J_eff θ'' + F_v θ' + F_c sign(θ').

    Parameters
    ----------
    name : str
        ``"tilt"`` or ``"pan"``.
    J_eff : float
        Effective inertia at the output shaft, (J_a + J_m) n² + J_L, arm and cups included.
        Tilt 2.724e-3 kg·m² is the report's figure 15 read with the dropped digit restored.
    F_v : float
        Viscous friction at the output, 5.76e-5 N·m·s (report, motor side) × n = 2.3e-3.
    F_c : float
        Coulomb friction at the output (report: 0.025–0.026 N·m).
    F_s : float
        Breakaway (stiction) torque; the report breaks it with a brief torque pulse.
    gear_ratio : float
        n = 40 (40:1 gearhead).
    motor_max_speed : float
        7200 rpm = 754 rad/s at the motor, so 18.85 rad/s at the output.
    torque_constant : float
        Motor torque constant, 0.0436 N·m/A (motor side); output torque = n K_t I.
    amp_gain : float
        Amplifier transconductance in A/V (hand-calibrated to about 0.1 A/V). One channel has
        a negative slope, as the report's figure 9 shows for pan.
    amp_offset : float
        Amplifier current offset in A.
    dac_bits : int
        DAC resolution; codes 0 .. 2**bits - 1, offset binary (mid code = 0 V).
    dac_full_scale : float
        DAC output at the extreme code, volts (±10 V).
    encoder_counts : int
        Counts per output revolution; the position register wraps at this count.
    travel : float
        Travel limit ± this angle. The report requires the tilt to travel ±30° and the pan
        ±10° ("only required to traverse"): enough for its ~1 s throw in still air. The
        modelled stage turns further, because catching in 0.5 m/s gusty wind needs it (the
        inertia and friction stay the report's; pan-tilt stages commonly turn far more).
        Pan ±20°: the cup follows balls blown 20–60 mm sideways. Tilt ±45°: a ball blown
        70–100 mm short comes down through the cups' sphere 33–42° below the horizon; at
        ±30° such balls hit the rim or fell past (6 of the 7 drops in 10 × 600 s), at ±40°
        the worst of them still met the rim (1 drop).
    """

    name: str
    J_eff: float
    F_v: float
    F_c: float
    F_s: float
    gear_ratio: float = 40.0
    motor_max_speed: float = 7200.0 * 2.0 * np.pi / 60.0
    torque_constant: float = 0.0436
    amp_gain: float = 0.1
    amp_offset: float = 0.0
    dac_bits: int = 16
    dac_full_scale: float = 10.0
    encoder_counts: int = 4096
    travel: float = np.radians(30.0)

    def __post_init__(self):
        for key in ("J_eff", "F_v", "gear_ratio", "motor_max_speed", "torque_constant"):
            if not getattr(self, key) > 0:
                raise ValueError(f"AxisConfig.{key} must be positive, got {getattr(self, key)}")
        if self.F_c < 0 or self.F_s < self.F_c:
            raise ValueError(f"need 0 <= F_c <= F_s, got F_c={self.F_c}, F_s={self.F_s}")
        if self.amp_gain == 0:
            raise ValueError("AxisConfig.amp_gain must be non-zero")

    @property
    def max_speed(self) -> float:
        """Output-shaft speed limit, rad/s (motor limit / gear ratio)."""
        return self.motor_max_speed / self.gear_ratio

    @property
    def code_zero(self) -> int:
        """The DAC code that gives 0 V."""
        return 1 << (self.dac_bits - 1)

    @property
    def code_max(self) -> int:
        return (1 << self.dac_bits) - 1

    @property
    def volts_per_code(self) -> float:
        return self.dac_full_scale / self.code_zero

    @property
    def torque_per_amp(self) -> float:
        """Output torque per amp of motor current, n K_t."""
        return self.gear_ratio * self.torque_constant

    @property
    def max_torque(self) -> float:
        """Torque at full-scale DAC code (ignoring the small offset)."""
        return abs(self.amp_gain) * self.dac_full_scale * self.torque_per_amp

    def to_dict(self) -> dict:
        return asdict(self)


def default_tilt() -> AxisConfig:
    return AxisConfig("tilt", J_eff=2.724e-3, F_v=2.30e-3, F_c=0.025, F_s=0.035,
                      amp_gain=0.1012, amp_offset=0.0042, travel=np.radians(45.0))


def default_pan() -> AxisConfig:
    # Pan carries the whole tilt stage, hence the larger inertia; its channel has the
    # negative slope of the report's figure 9.
    return AxisConfig("pan", J_eff=3.50e-3, F_v=2.30e-3, F_c=0.026, F_s=0.036,
                      amp_gain=-0.0987, amp_offset=-0.0031, travel=np.radians(20.0))


@dataclass(frozen=True)
class BallConfig:
    """An ITTF ping-pong ball: 2.7 g, 40 mm; C_d 0.445 (French 2006) to 0.50."""

    mass: float = 0.0027
    diameter: float = 0.040
    drag_coefficient: float = 0.47
    air_density: float = 1.20
    magnus_coefficient: float = 0.0
    gravity: float = 9.81

    @property
    def radius(self) -> float:
        return self.diameter / 2.0

    @property
    def area(self) -> float:
        return np.pi * self.radius**2

    @property
    def k(self) -> float:
        """Drag constant k = ρ C_d A / (2 m) in 1/m, so drag acceleration = k |v| v."""
        return self.air_density * self.drag_coefficient * self.area / (2.0 * self.mass)

    @property
    def terminal_velocity(self) -> float:
        return float(np.sqrt(self.gravity / self.k))

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class ArmConfig:
    """The double-ended arm: pivot on the tilt axis, a cup at each end.

    Frames: world z up, origin at the pivot. Pan rotates about z, tilt about the arm's
    horizontal cross axis; at zero tilt and pan the arm lies along world x with cup A at +x.
    """

    half_length: float = 0.30
    cup_inner_radius: float = 0.050
    cup_wall: float = 0.004
    cup_restitution: float = 0.30
    camera_height: float = 1.27
    camera_hfov_deg: float = 54.0
    image_width: int = 640
    image_height: int = 480
    fps: float = 30.0

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class JugglerConfig:
    """The whole juggler: both axes, the arm, the ball, and the control period."""

    tilt: AxisConfig = field(default_factory=default_tilt)
    pan: AxisConfig = field(default_factory=default_pan)
    arm: ArmConfig = field(default_factory=ArmConfig)
    ball: BallConfig = field(default_factory=BallConfig)
    control_period: float = 1e-3

    def axis(self, name: str) -> AxisConfig:
        if name not in ("tilt", "pan"):
            raise ValueError(f"axis must be 'tilt' or 'pan', got {name!r}")
        return getattr(self, name)

    def with_axis(self, cfg: AxisConfig) -> "JugglerConfig":
        return replace(self, **{cfg.name: cfg})

    def to_dict(self) -> dict:
        return {"schema_version": 1, "tilt": self.tilt.to_dict(), "pan": self.pan.to_dict(),
                "arm": self.arm.to_dict(), "ball": self.ball.to_dict(),
                "control_period": self.control_period}
