"""Parameters of the physics sandbox's robot: mass properties, imperfections, motors.

Also the geometry of its contacts (:func:`contact_model`), which the wheel
model (:mod:`ceilnav.sim.substep`) reads.

Defaults are the ideal robot (no imperfection) with documented estimates of
the paper's hardware; see :class:`BodyParams` and :class:`DriveParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..kinematics import wheel_geometry
from ..robot import RobotParams
from ..validate import in_range
from .contact import G_M_S2, normal_loads
from .elementwise import sqrt

__all__ = ["MOTOR_DATASHEET", "Part", "PARTS", "parts_mass_kg", "parts_inertia_kg_m2",
           "parts_com_height_m",
           "BodyParams", "ServoParams", "DriveParams", "ContactModel", "contact_model",
           "pull_out_curve", "G_M_S2"]


def _numbers(name, v, count, lo, hi, what):
    """``v`` as a tuple of ``count`` numbers in ``[lo, hi]``; ``what`` they are, for the message."""
    try:
        vals = tuple(v)
    except TypeError:
        vals = None
    if vals is None or len(vals) != count:
        raise ValueError(f"{name} must be {what}, got {v!r}")
    return tuple(in_range(f"{name}[{i}]", x, lo, hi) for i, x in enumerate(vals))


#: Where :class:`DriveParams`' defaults come from (representative parts of the class the
#: paper names; the paper gives no part numbers).
MOTOR_DATASHEET = {
    "motor": "Faulhaber 3564 K 024 B brushless DC-servomotor (35 mm, 24 V) datasheet: "
             "stall torque 371 mN m, rotor inertia 34 g cm^2, no-load speed 11 300 rpm, "
             "n-M slope 31 rpm/mN m, 310 g; for gearheads 30/1, 32/3, 38A, 38/1, 38/2",
    "gearhead": "IMS Gear planetary gearbox catalogue (04/2005): 42 mm metal (PM) "
                "planetary gearheads rated 3.0-15.0 N m output torque",
    "torque against lag": "the synchronous motor's load-angle curve, sinusoidal over "
                          "+-2 full steps, peak at 1, unstable at 2, next stable at 4 "
                          "(Rummenich, as discussed at schrittmotor-blog.de, 'Lastwinkel')",
    "servo loops": "Kinco CD420 servo driver manual, section 8.1: the velocity loop's "
                   "bandwidth at least twice the position loop's, else oscillation",
    "following-error limit": "Fuji Electric RYS-S3 servo amplifier manual, section 5.4.6: "
                             "'deviation excessive' alarm, factory setting about 15.2 motor "
                             "revolutions; the LM628 servo controller shuts the motor off "
                             "past its error limit",
}


@dataclass(frozen=True)
class Part:
    """One item of the robot's parts estimate (:data:`PARTS`).

    Attributes
    ----------
    name : str
    count : int
        How many (the three wheels' parts sit at 120 deg around the centre).
    mass_kg : float
        Each one's mass.
    radius_m : float
        Distance of each one's centre of mass from the robot's vertical axis.
    height_m : float
        Height of its centre of mass above the floor.
    own_inertia_kg_m2 : float
        Each one's moment of inertia about its own vertical axis.
    source : str
        Where the number comes from.
    """

    name: str
    count: int
    mass_kg: float
    radius_m: float
    height_m: float
    own_inertia_kg_m2: float
    source: str


_W_M, _R_M = 0.22746, 0.05093          # the paper's platform and wheel radii (section 5.2)
_DECK_R_M = _W_M + 0.02                 # the deck reaches 2 cm past the wheel contacts

#: The parts estimate behind :class:`BodyParams`' defaults (the paper gives no mass):
#: the paper's dimensions (W = 22.746 cm, R = 5.093 cm, section 5.2), its boards
#: (Figures 7 and 11: a Terasic DE2-115 and its VEEK-MT LCD/camera kit), and a
#: representative motor and gearhead of the class it names (a brushless DC servomotor
#: with a multi-stage planetary gearhead of 246:1, :class:`DriveParams`). Every
#: mass not from a datasheet is an estimate; see docs/physics.md for the table.
PARTS = (
    Part("deck: 3 mm aluminium disc, radius W + 2 cm", 1, 2700.0 * math.pi * _DECK_R_M ** 2
         * 0.003, 0.0, _R_M, 0.5 * 2700.0 * math.pi * _DECK_R_M ** 2 * 0.003 * _DECK_R_M ** 2,
         "geometry x density 2700 kg/m^3"),
    Part("motor (brushless DC servomotor, 35 mm)", 3, 0.31, 0.15, _R_M, 0.0,
         "datasheet: Faulhaber 3564 K 024 B, 310 g"),
    Part("planetary gearhead, 246:1 (4 stages)", 3, 0.35, 0.19, _R_M, 0.0,
         "estimate: 38 mm metal planetary gearheads weigh 0.2-0.5 kg"),
    Part("omni wheel, 10 cm diameter, aluminium hub", 3, 0.25, _W_M, _R_M, 0.0,
         "estimate: 100 mm double-row omni wheels weigh 0.2-0.3 kg"),
    Part("battery, 24 V NiMH pack about 4 Ah (15 x 10 cm)", 1, 1.5, 0.0, 0.09,
         1.5 * (0.15 ** 2 + 0.10 ** 2) / 12.0, "estimate"),
    Part("FPGA board DE2-115 (22.8 x 15.2 cm) on standoffs", 1, 0.45, 0.0, 0.12,
         0.45 * (0.228 ** 2 + 0.152 ** 2) / 12.0, "estimate"),
    Part("VEEK-MT 7-inch LCD with the upward camera", 1, 0.5, 0.0, 0.16,
         0.5 * (0.20 ** 2 + 0.13 ** 2) / 12.0, "estimate"),
    Part("three motor drives", 3, 0.1, 0.10, 0.08, 0.0, "estimate"),
    Part("wiring, standoffs, brackets, fasteners", 1, 0.4, 0.12, 0.08, 0.0,
         "estimate (a ring at 12 cm)"),
)


def parts_mass_kg(parts=PARTS) -> float:
    """The parts' total mass."""
    return float(sum(p.count * p.mass_kg for p in parts))


def parts_inertia_kg_m2(parts=PARTS) -> float:
    """The parts' moment of inertia about the vertical axis (each part's own plus ``m r^2``)."""
    return float(sum(p.count * (p.own_inertia_kg_m2 + p.mass_kg * p.radius_m ** 2)
                     for p in parts))


def parts_com_height_m(parts=PARTS) -> float:
    """Height of the parts' centre of mass above the floor."""
    return float(sum(p.count * p.mass_kg * p.height_m for p in parts) / parts_mass_kg(parts))


@dataclass(frozen=True)
class BodyParams:
    """Mass properties of the robot and its imperfections (defaults: the ideal robot).

    Parameters
    ----------
    mass_kg : float
        Chassis mass. Default: the parts estimate :data:`PARTS`
        (:func:`parts_mass_kg`, 7.4 kg), not a measurement.
    inertia_kg_m2 : float or None
        Moment of inertia of the chassis about its centre of mass. None: the
        parts estimate's (:func:`parts_inertia_kg_m2`, 0.16 kg m^2) scaled to
        ``mass_kg`` (the same distribution of mass).
    com_offset_m : (float, float)
        Chassis centre of mass in the robot frame (an assembly imperfection).
    payload_kg : float
        A point payload (0-20 kg).
    payload_offset_m : (float, float)
        Where the payload sits in the robot frame.
    com_height_m : float
        Height of the centre of mass above the floor, for the load transfer
        under acceleration (0: static loads). Default: the parts estimate's
        (:func:`parts_com_height_m`, 7.3 cm).
    wheel_radius_error : (float, float, float)
        Relative error of each wheel's true radius (0.01 = 1 % larger than
        the R guidance believes).
    mounting_angle_error_rad : (float, float, float)
        Rotation of each wheel's drive direction about its contact point.
    """

    mass_kg: float = parts_mass_kg()
    inertia_kg_m2: float | None = None
    com_offset_m: tuple[float, float] = (0.0, 0.0)
    payload_kg: float = 0.0
    payload_offset_m: tuple[float, float] = (0.0, 0.0)
    com_height_m: float = parts_com_height_m()
    wheel_radius_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mounting_angle_error_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        s = object.__setattr__
        xy, wheels = "a pair (x, y) in metres", "three numbers (one per wheel)"
        s(self, "mass_kg", in_range("BodyParams.mass_kg", self.mass_kg, 0.5, 200.0))
        if self.inertia_kg_m2 is not None:
            s(self, "inertia_kg_m2",
              in_range("BodyParams.inertia_kg_m2", self.inertia_kg_m2, 0.0, 100.0, low_open=True))
        s(self, "com_offset_m",
          _numbers("BodyParams.com_offset_m", self.com_offset_m, 2, -0.2, 0.2, xy))
        s(self, "payload_kg", in_range("BodyParams.payload_kg", self.payload_kg, 0.0, 20.0))
        s(self, "payload_offset_m",
          _numbers("BodyParams.payload_offset_m", self.payload_offset_m, 2, -0.3, 0.3, xy))
        s(self, "com_height_m", in_range("BodyParams.com_height_m", self.com_height_m, 0.0, 1.0))
        s(self, "wheel_radius_error",
          _numbers("BodyParams.wheel_radius_error", self.wheel_radius_error, 3, -0.2, 0.2,
                   wheels))
        s(self, "mounting_angle_error_rad",
          _numbers("BodyParams.mounting_angle_error_rad", self.mounting_angle_error_rad, 3,
                   -0.2, 0.2, wheels))

    @property
    def total_mass_kg(self) -> float:
        """Chassis plus payload."""
        return self.mass_kg + self.payload_kg

    def centre_of_mass_robot(self) -> np.ndarray:
        """Centre of mass of chassis and payload in the robot frame, metres."""
        c = np.asarray(self.com_offset_m) * self.mass_kg
        c = c + np.asarray(self.payload_offset_m) * self.payload_kg
        return c / self.total_mass_kg

    def inertia_about_com(self, params: RobotParams) -> float:
        """Moment of inertia of chassis and payload about their common centre of mass."""
        i_chassis = self.inertia_kg_m2
        if i_chassis is None:
            i_chassis = parts_inertia_kg_m2() * self.mass_kg / parts_mass_kg()
        c = self.centre_of_mass_robot()
        d_chassis = np.asarray(self.com_offset_m) - c
        d_payload = np.asarray(self.payload_offset_m) - c
        return float(i_chassis + self.mass_kg * d_chassis @ d_chassis
                     + self.payload_kg * d_payload @ d_payload)


@dataclass(frozen=True)
class ServoParams:
    """A servo drive's position loop: the paper's pulse-type position control (section 5.2).

    The drive counts the command pulses against the motor's encoder (its
    error counter, ``e`` steps) and closes a position loop around a velocity
    loop: torque ``T = k_v (K_p e / s + w_cmd - w)`` at the wheel (``s``
    steps per wheel radian, ``w_cmd`` the commanded wheel rate, i.e. full
    velocity feed-forward), limited by the motor's torque-speed line and the
    gearhead (:func:`ceilnav.sim.motor.servo_torque_limit`). The commutation
    follows the encoder, so no lag loses a step: the lag grows at an abrupt
    start and is recovered. Defaults: the Faulhaber 3564 K 024 B
    (:data:`MOTOR_DATASHEET`).

    Parameters
    ----------
    stall_torque_n_m : float
        Motor side, at 0 rpm (datasheet: 0.371 N m at 24 V); also the drive's
        current limit when braking.
    no_load_speed_rpm : float
        Motor side (datasheet: 11 300 rpm at 24 V); the torque available in the
        direction of motion falls linearly from the stall torque to 0 there.
    velocity_bandwidth_hz : float
        The velocity loop's bandwidth ``f_v``: ``k_v = 2 pi f_v J`` with ``J``
        the reflected inertia. 40 Hz is a choice (the paper gives no gains):
        a fiftieth of the sandbox's substep rate (1968 Hz, ``omega_n dt`` =
        0.064, so the implicit loop behaves as the continuous one); the model
        has no drive-train compliance, whose resonance a real tuning would
        also have to stay under.
    position_gain_1_s : float or None
        The position loop's gain ``K_p`` (velocity per position error).
        None: ``2 pi f_v / 4``, a position loop 4x slower than the velocity
        loop (the tuning rule that the velocity loop's bandwidth be at least
        twice the position loop's, :data:`MOTOR_DATASHEET`): the closed loop
        ``e'' + 2 pi f_v e' + 2 pi f_v K_p e = 0`` is then critically damped
        (``zeta = sqrt(2 pi f_v / K_p) / 2 = 1``), ``omega_n = pi f_v``.
    following_error_limit_steps : float
        The error counter's alarm level: a lag beyond it is a following-error
        fault (the drive switches off, :class:`ceilnav.sim.motor.FollowingErrorFault`).
        1500 steps = 15 motor revolutions (a servo amplifier's factory
        setting of about 15 revolutions, :data:`MOTOR_DATASHEET`).
    """

    stall_torque_n_m: float = 0.371
    no_load_speed_rpm: float = 11300.0
    velocity_bandwidth_hz: float = 40.0
    position_gain_1_s: float | None = None
    following_error_limit_steps: float = 1500.0

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "stall_torque_n_m",
          in_range("ServoParams.stall_torque_n_m", self.stall_torque_n_m, 0.0, 20.0,
                   low_open=True))
        s(self, "no_load_speed_rpm",
          in_range("ServoParams.no_load_speed_rpm", self.no_load_speed_rpm, 0.0, 1e6,
                   low_open=True))
        s(self, "velocity_bandwidth_hz",
          in_range("ServoParams.velocity_bandwidth_hz", self.velocity_bandwidth_hz, 0.0,
                   1e4, low_open=True))
        if self.position_gain_1_s is not None:
            s(self, "position_gain_1_s",
              in_range("ServoParams.position_gain_1_s", self.position_gain_1_s, 0.0, 1e4,
                       low_open=True))
        s(self, "following_error_limit_steps",
          in_range("ServoParams.following_error_limit_steps",
                   self.following_error_limit_steps, 0.0, 1e9, low_open=True))

    @property
    def position_gain(self) -> float:
        """``K_p`` in 1/s (the tuning rule's ``2 pi f_v / 4`` unless given)."""
        if self.position_gain_1_s is not None:
            return self.position_gain_1_s
        return 2.0 * math.pi * self.velocity_bandwidth_hz / 4.0


@dataclass(frozen=True)
class DriveParams:
    """The three position-commanded motors behind the 246:1 gears.

    The paper's motors are brushless DC servomotors under pulse-type position
    control (section 5.2: 100 pulses per motor revolution, f_max = 7872
    pulses/s, i.e. 4723 rpm at the motor, 246:1 gear trains); it names no
    part. The defaults are that kind of drive built from a datasheet
    (:data:`MOTOR_DATASHEET`): the Faulhaber 3564 K 024 B brushless DC
    servomotor (34 g cm^2 rotor, 0.371 N m stall, 11 300 rpm no-load), four
    planetary stages (efficiency 0.65) with the gearhead's 15 N m output
    limit, and a servo closing a position loop on its error counter
    (:class:`ServoParams`). With ``servo=None`` the drive instead follows the
    pulse train as a synchronous motor does: its torque against the lag ``e``
    (in steps) is ``T_po(f) sin(pi e / 2)``, peaking at one step of lag (90
    electrical degrees) and falling to 0 at two, past which the rotor drops
    into the next stable position and loses 4 steps (:mod:`ceilnav.sim.motor`);
    the torque at the wheel is capped by the gearhead's output torque limit.

    Parameters
    ----------
    rotor_inertia_kg_m2 : float
        Rotor inertia (motor side). Default the datasheet's 34 g cm^2 (0.21
        kg m^2 reflected through 246:1 to the wheel).
    wheel_inertia_kg_m2 : float
        Omni wheel (wheel side): 0.25 kg, radius 5.093 cm, ``m r^2 / 2``
        (the parts estimate's wheel, :data:`PARTS`).
    gear_efficiency : float
        Torque efficiency of the gear train (multi-stage: 0.6-0.8; four
        planetary stages of about 0.9: 0.65).
    holding_torque_n_m : float
        Peak torque at low step rates, motor side (synchronous drive only;
        the datasheet motor's stall torque, 0.371 N m).
    corner_rate_hz : float
        Step rate at which the peak torque has fallen by 1/sqrt(2): the curve
        ``T_po(f) = T_0 / sqrt(1 + (f / f_c)^2)`` (synchronous drive only; 5640
        steps/s puts it through the datasheet's torque-speed line at f_max).
    gearbox_torque_limit_n_m : float or None
        Largest torque the gearhead's output transmits (wheel side); the drive's
        torque at the wheel is capped there. 15 N m, the top rating of 42 mm
        metal planetary gearheads (:data:`MOTOR_DATASHEET`); None: no cap.
    gearbox_coulomb_n_m, gearbox_viscous_n_m_s : float
        Friction of gearbox and bearings referred to the wheel: constant torque
        against the motion plus a part proportional to the wheel rate
        (estimates, not from a datasheet).
    powered : bool
        False: motors off, rotors free (no torque, friction and inertia stay).
    servo : ServoParams or None
        The servo drive's position loop, torque-speed line and following-error
        limit (default :class:`ServoParams`, the paper's kind of drive); None:
        the synchronous drive above (its holding torque and corner rate then
        apply).

    Notes
    -----
    The servo lets the lag grow at the paper's abrupt (rectangular) start and
    recovers it: no step is lost, as on the paper's robot. The same motor as a
    synchronous drive (:meth:`datasheet`) cannot reach f_max within two steps
    of lag: it loses hundreds of steps at a rectangular start, and with the
    gearhead's 15 N m limit a wheel stalls (a trapezoidal start at 0.5 m/s^2
    loses none). :meth:`synchronous` is the drive the sandbox used before the
    servo became its default, an idealised synchronous motor (2 g cm^2 rotor,
    0.6 N m, ``f_c`` 8000 steps/s, efficiency 0.8, no gearhead cap) that is
    not a real part: kept to compare with results computed on it.
    """

    rotor_inertia_kg_m2: float = 3.4e-6
    wheel_inertia_kg_m2: float = 0.5 * 0.25 * 0.05093 ** 2
    gear_efficiency: float = 0.65
    holding_torque_n_m: float = 0.371
    corner_rate_hz: float = 5640.0
    gearbox_torque_limit_n_m: float | None = 15.0
    gearbox_coulomb_n_m: float = 0.05
    gearbox_viscous_n_m_s: float = 0.02
    powered: bool = True
    servo: ServoParams | None = ServoParams()

    @classmethod
    def datasheet(cls, **overrides) -> DriveParams:
        """The default drive's motor and gearhead as a synchronous drive (``servo=None``).

        Faulhaber 3564 K 024 B brushless DC servomotor (:data:`MOTOR_DATASHEET`):
        rotor inertia 34 g cm^2, stall torque 0.371 N m, the peak-torque curve
        through the datasheet's torque-speed line at f_max (0.212 N m at 4723
        rpm: 11 300 rpm no-load, 31 rpm/mN m, so ``f_c`` = 5640 steps/s); four
        planetary stages of about 0.9 (efficiency 0.65) with the 15 N m output
        limit. Driven open-loop it loses steps at a rectangular start.
        """
        values = dict(servo=None)
        values.update(overrides)
        return cls(**values)

    @classmethod
    def datasheet_servo(cls, **overrides) -> DriveParams:
        """The default drive: :meth:`datasheet`'s motor and gearhead as the servo drive the
        paper's robot has (``DriveParams(**overrides)``).

        The Faulhaber 3564 K 024 B's torque-speed line (0.371 N m stall,
        11 300 rpm no-load), its 34 g cm^2 rotor, the 15 N m gearhead limit and
        a position loop tuned by :class:`ServoParams`' rule.
        """
        return cls(**overrides)

    @classmethod
    def synchronous(cls, **overrides) -> DriveParams:
        """The idealised synchronous drive the sandbox had before the servo (not a real part).

        2 g cm^2 rotor, 0.6 N m holding torque, ``f_c`` 8000 steps/s, efficiency
        0.8, no gearhead cap, ``servo=None``: the drive that follows the
        paper's rectangular profile from standstill without lost steps as a
        synchronous motor (with the 15 N m cap it loses tens of steps per
        start). For comparisons with results computed on it.
        """
        values = dict(rotor_inertia_kg_m2=2.0e-7, gear_efficiency=0.8, holding_torque_n_m=0.6,
                      corner_rate_hz=8000.0, gearbox_torque_limit_n_m=None, servo=None)
        values.update(overrides)
        return cls(**values)

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "rotor_inertia_kg_m2",
          in_range("DriveParams.rotor_inertia_kg_m2", self.rotor_inertia_kg_m2, 0, 1e-3,
                   low_open=True))
        s(self, "wheel_inertia_kg_m2",
          in_range("DriveParams.wheel_inertia_kg_m2", self.wheel_inertia_kg_m2, 0, 1.0,
                   low_open=True))
        s(self, "gear_efficiency",
          in_range("DriveParams.gear_efficiency", self.gear_efficiency, 0.05, 1.0))
        s(self, "holding_torque_n_m",
          in_range("DriveParams.holding_torque_n_m", self.holding_torque_n_m, 0.0, 20.0))
        s(self, "corner_rate_hz",
          in_range("DriveParams.corner_rate_hz", self.corner_rate_hz, 0, 1e6, low_open=True))
        if self.gearbox_torque_limit_n_m is not None:
            s(self, "gearbox_torque_limit_n_m",
              in_range("DriveParams.gearbox_torque_limit_n_m", self.gearbox_torque_limit_n_m,
                       0.0, 1e4, low_open=True))
        s(self, "gearbox_coulomb_n_m",
          in_range("DriveParams.gearbox_coulomb_n_m", self.gearbox_coulomb_n_m, 0.0, 10.0))
        s(self, "gearbox_viscous_n_m_s",
          in_range("DriveParams.gearbox_viscous_n_m_s", self.gearbox_viscous_n_m_s, 0.0, 10.0))
        if not isinstance(self.powered, (bool, np.bool_)):
            raise ValueError(f"DriveParams.powered must be True or False, got {self.powered!r}")
        if self.servo is not None and not isinstance(self.servo, ServoParams):
            raise ValueError("DriveParams.servo must be None (the synchronous drive) or a "
                             f"ServoParams, got {self.servo!r}")

    def pull_out_torque_n_m(self, step_rate_hz) -> np.ndarray | float:
        """Pull-out torque (motor side) at a step rate: ``T_0 / sqrt(1 + (f / f_c)^2)``."""
        out = pull_out_curve(self.holding_torque_n_m, np.asarray(step_rate_hz, dtype=float),
                              self.corner_rate_hz)
        return float(out) if out.ndim == 0 else out

    def wheel_inertia_total_kg_m2(self, params: RobotParams) -> float:
        """Rotor inertia reflected through the gear plus the wheel's own."""
        return self.rotor_inertia_kg_m2 * params.gear_ratio ** 2 + self.wheel_inertia_kg_m2


def pull_out_curve(holding_torque_n_m, step_rate_hz, corner_rate_hz):
    """The stepper's pull-out torque curve ``T_0 / sqrt(1 + (f / f_c)^2)`` (elementwise).

    The holding torque ``T_0`` falls with the step rate ``f`` as the winding's
    inductance limits the current; ``f_c`` is the rate where it has fallen by
    1/sqrt(2). Motor side or wheel side as ``holding_torque_n_m`` is.
    """
    rate = step_rate_hz / corner_rate_hz
    return holding_torque_n_m / sqrt(1.0 + rate * rate)


@dataclass(frozen=True, eq=False)
class ContactModel:
    """The robot's three wheel contacts as the sandbox sees them (robot frame, about the COM).

    Built by :func:`contact_model` from the paper's geometry (eq. 4, through
    :func:`ceilnav.kinematics.wheel_geometry`) and a :class:`BodyParams`.

    Attributes
    ----------
    positions : (3, 2) wheel contact points (robot frame origin)
    directions : (3, 2) drive directions, mounting errors applied
    normals : (3, 2) roller directions (drive direction turned +90 deg)
    r_com : (3, 2) contact points relative to the centre of mass
    k, kn : (3,) moments ``r x d`` and ``r x n`` about the centre of mass
    radius_m : (3,) true wheel radii
    com_robot : (2,) centre of mass
    mass_kg, inertia_kg_m2 : float
    static_loads_n : (3,) normal loads at rest
    load_matrix_inv : (3, 3) maps (m g, m g c_x - m h a_x, m g c_y - m h a_y) to loads
    """

    positions: np.ndarray
    directions: np.ndarray
    normals: np.ndarray
    r_com: np.ndarray
    k: np.ndarray
    kn: np.ndarray
    radius_m: np.ndarray
    com_robot: np.ndarray
    mass_kg: float
    inertia_kg_m2: float
    static_loads_n: np.ndarray
    load_matrix_inv: np.ndarray

    def body_matrix(self) -> np.ndarray:
        """The body's part ``B = D D^T / m + k k^T / I`` of the slip equations (3 x 3).

        An impulse ``lam_j`` along wheel j's drive direction changes the speed of
        contact i along its drive direction by ``B_ij lam_j`` through the
        body's translation and rotation (:func:`ceilnav.sim.contact.traction_matrix`
        adds the wheels' own inertia).
        """
        d, k = self.directions, self.k
        return d @ d.T / self.mass_kg + np.outer(k, k) / self.inertia_kg_m2


def contact_model(params: RobotParams, body: BodyParams) -> ContactModel:
    """The contacts, masses and static loads of a robot (see :class:`ContactModel`).

    Raises
    ------
    ValueError
        If the centre of mass lies outside the wheels' triangle (the robot tips over).

    References
    ----------
    Shih & Ku (2016), eq. (4) (wheel placement and drive directions).
    """
    pos, dirs = wheel_geometry(params)
    err = np.asarray(body.mounting_angle_error_rad)
    c_, s_ = np.cos(err), np.sin(err)
    dirs = np.column_stack([c_ * dirs[:, 0] - s_ * dirs[:, 1], s_ * dirs[:, 0] + c_ * dirs[:, 1]])
    normals = np.column_stack([-dirs[:, 1], dirs[:, 0]])
    com = body.centre_of_mass_robot()
    r = pos - com
    m = body.total_mass_kg
    load_inv = np.linalg.inv(np.vstack([np.ones(3), pos[:, 0], pos[:, 1]]))
    loads = np.array(normal_loads(load_inv, m, com, 0.0, (0.0, 0.0)), dtype=float)  # at rest
    if np.any(loads <= 0):                  # (a wheel that would have to pull: held at 0)
        raise ValueError(
            f"the centre of mass {com.round(3).tolist()} m lies outside the wheels' "
            "triangle: the robot would tip over; move the payload inwards")
    return ContactModel(
        positions=pos, directions=dirs, normals=normals, r_com=r,
        k=r[:, 0] * dirs[:, 1] - r[:, 1] * dirs[:, 0],
        kn=r[:, 0] * normals[:, 1] - r[:, 1] * normals[:, 0],
        radius_m=params.wheel_radius_m * (1.0 + np.asarray(body.wheel_radius_error)),
        com_robot=com, mass_kg=m, inertia_kg_m2=body.inertia_about_com(params),
        static_loads_n=loads, load_matrix_inv=load_inv,
    )
