"""The sandbox's motors behind each wheel's gear, resolved once per substep: a synchronous
(stepper-like) drive or a servo drive under pulse-type position control.

Wheel i has angle q and rate w (wheel side of the gear) and is commanded to
the drive's smooth pulse progress c (in steps). The motor follows the pulse
train as a synchronous drive: its torque against a lag of e steps is
``T(e) = T_po(f) sin(pi e / 2)`` -- it peaks at one step of lag (90
electrical degrees) and falls to 0 at two -- with ``T_po`` the peak torque,
falling with the commanded step rate f and capped by the gearhead's output
torque limit. A lag past 2 steps is a pole slip: 4 steps lost. The reflected
inertia is ``J = J_rotor G^2 + J_wheel``. Near zero lag the drive is the
sine's tangent, a spring ``k1 = T_po pi / 2`` per step, integrated with the
gearbox friction (Coulomb + viscous) implicitly (linearised backward Euler),
so the stiff drive is stable at any substep; where that spring's torque
would exceed ``T_po`` (a lag past 2/pi of a step) the rotor gets the sine's
torque at the lag it reaches under ``T_po``, explicitly: so between one and
two steps of lag the torque falls and steps are lost.

The servo drive (:class:`ServoDrive`, a :class:`DriveParams` with ``servo``)
counts the commanded steps against its encoder: with the error ``e`` (steps)
and the commanded wheel rate ``w_c`` its torque at the wheel is ``T = k_p e +
k_v (w_c - w)`` (a position loop of gain ``K_p`` around a velocity loop of
bandwidth ``f_v``, with velocity feed-forward: ``k_v = 2 pi f_v J``, ``k_p =
k_v K_p / s``), linear in the error up to the drive's limit and held there
beyond (no falling branch: the commutation follows the encoder, so no lag
loses a step). The limit is the motor's torque-speed line in the direction of
motion (stall torque falling linearly to 0 at no-load speed), the stall
torque when braking, and the gearhead's output torque limit. The loop is
integrated implicitly like the stepper's spring; where it asks for more than
the limit, the limit is applied explicitly. An error past the drive's
following-error limit is a fault: that drive switches off (:func:`following_error_faults`).

Every function is elementwise (:mod:`ceilnav.sim.elementwise`): one robot's
floats, or numpy arrays of N robots.

References
----------
.. [1] Shih & Ku (2016), section 5.2 (BLDC servo motors under pulse-type position
   control follow a pulse train).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

from ..robot import RobotParams
from .elementwise import any_true, at_most, ceil, clip, rint, sin, where
from .physics_params import DriveParams, pull_out_curve

__all__ = ["Stepper", "pull_out_torque", "RotorSpring", "rotor_spring", "rotor_step",
           "free_rotor_step", "gearbox_friction", "pole_slips", "free_rotor_lost_steps",
           "ServoDrive", "drive_motor", "servo_torque_limit", "servo_step",
           "following_error_faults", "FollowingErrorFault"]

#: A lag beyond this many steps is a pole slip.
POLE_SLIP_LAG_STEPS = 2.0
#: Steps lost at a pole slip (one electrical period of a two-phase stepper).
STEPS_PER_POLE_SLIP = 4.0


@dataclass(frozen=True)
class Stepper:
    """The motor model's constants, wheel side of the gear.

    Attributes
    ----------
    inertia_kg_m2 : float
        Reflected inertia ``J = J_rotor G^2 + J_wheel``.
    steps_per_rad : float
        Motor steps per radian of the wheel.
    holding_torque_n_m : float
        Peak torque at low step rates at the wheel (gear efficiency x G x T_0).
    torque_limit_n_m : float
        The gearhead's output torque limit: the drive's torque at the wheel never exceeds
        it (inf: none).
    corner_rate_hz : float
        Step rate at which the pull-out torque has fallen by 1/sqrt(2).
    coulomb_n_m, viscous_n_m_s : float
        Gearbox friction referred to the wheel.
    powered : bool
        False: rotors free (no torque; friction and inertia stay).
    """

    inertia_kg_m2: float
    steps_per_rad: float
    holding_torque_n_m: float
    torque_limit_n_m: float
    corner_rate_hz: float
    coulomb_n_m: float
    viscous_n_m_s: float
    powered: bool

    @classmethod
    def from_params(cls, drive: DriveParams, params: RobotParams) -> Stepper:
        """The constants of ``drive``'s motors behind ``params``' gears."""
        return cls(
            inertia_kg_m2=float(drive.wheel_inertia_total_kg_m2(params)),
            steps_per_rad=float(params.steps_per_wheel_rad),
            holding_torque_n_m=float(drive.gear_efficiency * params.gear_ratio
                                     * drive.holding_torque_n_m),
            torque_limit_n_m=(math.inf if drive.gearbox_torque_limit_n_m is None
                              else float(drive.gearbox_torque_limit_n_m)),
            corner_rate_hz=float(drive.corner_rate_hz),
            coulomb_n_m=float(drive.gearbox_coulomb_n_m),
            viscous_n_m_s=float(drive.gearbox_viscous_n_m_s),
            powered=bool(drive.powered),
        )


def pull_out_torque(motor: Stepper, step_rate_hz):
    """Peak torque at the wheel at a commanded step rate (the curve of :class:`DriveParams`),
    capped by the gearhead's output torque limit.
    """
    t = pull_out_curve(motor.holding_torque_n_m, step_rate_hz, motor.corner_rate_hz)
    return clip(t, 0.0, motor.torque_limit_n_m)


class RotorSpring(NamedTuple):
    """A powered rotor's spring over one substep at one commanded step rate (elementwise).

    ``t_po`` the pull-out torque, ``k1 = T_po pi / 2`` the stiffness per step of
    lag, and the implicit step's coefficients: ``gain = dt k1 / J``,
    ``denominator = 1 + dt^2 s k1 / J + dt c_v / J``, the stiffened inertia
    ``j_spring = J + dt^2 s k1``, ``dt_j = dt / J`` and ``viscous = 1 + dt c_v / J``.
    """

    t_po: float
    k1: float
    gain: float
    denominator: float
    j_spring: float
    dt_j: float
    viscous: float


def rotor_spring(motor: Stepper, step_rate_hz, dt_s: float) -> RotorSpring:
    """The rotor's spring over a substep of ``dt_s`` at a commanded step rate."""
    j, s = motor.inertia_kg_m2, motor.steps_per_rad
    t_po = pull_out_torque(motor, step_rate_hz)
    k1 = t_po * (math.pi / 2)                           # N m per step of lag
    visc = dt_s * motor.viscous_n_m_s / j
    return RotorSpring(t_po, k1, dt_s / j * k1, 1.0 + dt_s * dt_s * s * k1 / j + visc,
                       j + dt_s * dt_s * s * k1, dt_s / j, 1.0 + visc)


def rotor_step(motor: Stepper, spring: RotorSpring, w_rad_s, lag_steps, dt_s: float):
    """One implicit step of a powered rotor: the wheel rate it leaves and its effective inertia.

    The spring ``k1 lag`` (the tangent of ``T_po sin(pi e / 2)`` at zero lag)
    and the viscous friction are integrated by linearised backward Euler;
    where that torque would exceed the peak torque, the rotor gets the sine's
    torque ``T_po sin(pi e / 2)`` at the lag ``e`` (at most 2 steps) it reaches
    under ``T_po`` (explicitly: ``T_po`` up to one step of lag, less beyond)
    and the wheel keeps its bare inertia J; otherwise the spring stiffens it to
    ``J + dt^2 s k1`` (what a traction impulse then has to move).

    Returns
    -------
    (w_rad_s, j_eff_kg_m2)
    """
    t_po, k1, gain, denominator, j_spring, dt_j, viscous = spring
    w_spring = (w_rad_s + gain * lag_steps) / denominator
    torque = k1 * (lag_steps - motor.steps_per_rad * w_spring * dt_s)
    saturated = abs(torque) > t_po
    if not any_true(saturated):
        return w_spring, j_spring
    # past the tangent's reach: the sine's torque where the peak torque would take the rotor
    w_peak = (w_rad_s + dt_j * where(torque > 0.0, t_po, -t_po)) / viscous
    lag_end = clip(lag_steps - motor.steps_per_rad * w_peak * dt_s, -2.0, 2.0)
    w_pulled = (w_rad_s + dt_j * t_po * sin(lag_end * (math.pi / 2))) / viscous
    return where(saturated, w_pulled, w_spring), where(saturated, motor.inertia_kg_m2, j_spring)


def free_rotor_step(motor: Stepper, w_rad_s, dt_s: float):
    """One implicit step of an unpowered rotor (viscous friction only): ``(w_rad_s, J)``."""
    return w_rad_s / (1.0 + dt_s * motor.viscous_n_m_s / motor.inertia_kg_m2), motor.inertia_kg_m2


def gearbox_friction(motor: Stepper, w_rad_s, j_eff_kg_m2, dt_s: float):
    """The wheel rate after the gearbox's Coulomb friction (it stops a wheel, never reverses it)."""
    dw = motor.coulomb_n_m * dt_s / j_eff_kg_m2
    return w_rad_s - clip(w_rad_s, -dw, dw)


def pole_slips(lag_steps):
    """Steps lost now by a rotor lagging ``lag_steps`` (signed like the lag; 0 within 2 steps).

    A lag past 2 steps drops the rotor into the next stable position of the
    same phase: whole electrical periods of 4 steps, as many as bring the
    lag back within 2 steps.
    """
    if not any_true(abs(lag_steps) > POLE_SLIP_LAG_STEPS):
        return 0.0 * lag_steps
    n, p = STEPS_PER_POLE_SLIP, POLE_SLIP_LAG_STEPS
    ahead = where(lag_steps > p, n * ceil((lag_steps - p) / n), 0.0)
    behind = where(lag_steps < -p, n * ceil((-lag_steps - p) / n), 0.0)
    return ahead - behind


def free_rotor_lost_steps(command_steps, wheel_angle_rad, motor: Stepper):
    """Lost steps of an unpowered motor: a free rotor holds no position, all lag is lost."""
    return rint(command_steps) - rint(wheel_angle_rad * motor.steps_per_rad)


@dataclass(frozen=True)
class ServoDrive:
    """A servo drive's constants, wheel side of the gear (see the module docstring).

    Attributes
    ----------
    inertia_kg_m2, steps_per_rad, torque_limit_n_m, coulomb_n_m, viscous_n_m_s, powered
        As :class:`Stepper`'s.
    stall_torque_n_m : float
        The motor's stall torque at the wheel (gear efficiency x G x T_stall).
    no_load_rate_rad_s : float
        The motor's no-load speed at the wheel.
    position_gain_n_m_per_step : float
        ``k_p = k_v K_p / s``: torque per step of following error.
    velocity_gain_n_m_s : float
        ``k_v = 2 pi f_v J``: torque per rad/s of rate error.
    following_error_limit_steps : float
        A larger error is a fault.
    """

    inertia_kg_m2: float
    steps_per_rad: float
    stall_torque_n_m: float
    no_load_rate_rad_s: float
    torque_limit_n_m: float
    position_gain_n_m_per_step: float
    velocity_gain_n_m_s: float
    following_error_limit_steps: float
    coulomb_n_m: float
    viscous_n_m_s: float
    powered: bool

    @classmethod
    def from_params(cls, drive: DriveParams, params: RobotParams) -> ServoDrive:
        """The constants of ``drive``'s servos (``drive.servo`` must be set) behind the gears."""
        servo = drive.servo
        if servo is None:
            raise ValueError("ServoDrive needs a DriveParams with servo=ServoParams(...); "
                             "this one is the synchronous drive (use Stepper)")
        j = float(drive.wheel_inertia_total_kg_m2(params))
        s = float(params.steps_per_wheel_rad)
        k_v = 2.0 * math.pi * servo.velocity_bandwidth_hz * j
        return cls(
            inertia_kg_m2=j, steps_per_rad=s,
            stall_torque_n_m=float(drive.gear_efficiency * params.gear_ratio
                                   * servo.stall_torque_n_m),
            no_load_rate_rad_s=float(servo.no_load_speed_rpm * 2.0 * math.pi / 60.0
                                     / params.gear_ratio),
            torque_limit_n_m=(math.inf if drive.gearbox_torque_limit_n_m is None
                              else float(drive.gearbox_torque_limit_n_m)),
            position_gain_n_m_per_step=k_v * servo.position_gain / s,
            velocity_gain_n_m_s=k_v,
            following_error_limit_steps=float(servo.following_error_limit_steps),
            coulomb_n_m=float(drive.gearbox_coulomb_n_m),
            viscous_n_m_s=float(drive.gearbox_viscous_n_m_s),
            powered=bool(drive.powered),
        )


def drive_motor(drive: DriveParams, params: RobotParams) -> Stepper | ServoDrive:
    """The motor model of ``drive``: a :class:`ServoDrive` if it has ``servo``, else a
    :class:`Stepper`.
    """
    if drive.servo is not None:
        return ServoDrive.from_params(drive, params)
    return Stepper.from_params(drive, params)


def servo_torque_limit(motor: ServoDrive, w_rad_s, torque_n_m):
    """The largest torque (at the wheel, >= 0) the servo gives in the sense of ``torque_n_m``
    at the wheel rate ``w_rad_s``.

    In the direction of motion the motor's torque-speed line, ``T_stall (1 -
    |w| / w_0)`` (0 past no-load speed ``w_0``); against it (braking) the stall
    torque, the drive's current limit; both capped by the gearhead's limit.
    """
    line = motor.stall_torque_n_m * clip(1.0 - abs(w_rad_s) / motor.no_load_rate_rad_s, 0.0, 1.0)
    limit = where(torque_n_m * w_rad_s > 0.0, line, motor.stall_torque_n_m)
    return at_most(limit, motor.torque_limit_n_m)        # both torques are >= 0


def servo_step(motor: ServoDrive, w_rad_s, error_steps, command_rate_rad_s, dt_s: float,
               faulted=False):
    """One step of a servo-driven wheel: its rate, its effective inertia and the drive's torque.

    The loop torque ``k_p e + k_v (w_c - w)`` at the substep's end (``e``
    falls by ``s w dt`` over it) and the viscous friction are integrated by
    backward Euler, which stiffens the wheel to ``J + dt (dt s k_p + k_v +
    c_v)`` (what a traction impulse then has to move); where that torque
    exceeds :func:`servo_torque_limit` at the substep's starting rate, the
    limit is applied explicitly and the wheel keeps ``J + dt c_v``. A faulted
    drive gives no torque (:func:`free_rotor_step`).

    Parameters
    ----------
    w_rad_s : float or array
        Wheel rate at the substep's start.
    error_steps : float or array
        The error counter against the command at the substep's end: commanded
        steps minus the encoder's at the start.
    command_rate_rad_s : float or array
        The commanded wheel rate over the substep (velocity feed-forward).
    faulted : bool or bool array
        Drives that have tripped.

    Returns
    -------
    (w_rad_s, j_eff_kg_m2, torque_n_m)

    References
    ----------
    Shih & Ku (2016), section 5.2 (servo motors under pulse-type position control).
    """
    j, s, c_v = motor.inertia_kg_m2, motor.steps_per_rad, motor.viscous_n_m_s
    k_p, k_v = motor.position_gain_n_m_per_step, motor.velocity_gain_n_m_s
    j_loop = j + dt_s * (dt_s * s * k_p + k_v + c_v)
    w_loop = (j * w_rad_s + dt_s * (k_p * error_steps + k_v * command_rate_rad_s)) / j_loop
    torque = k_p * (error_steps - s * w_loop * dt_s) + k_v * (command_rate_rad_s - w_loop)
    limit = servo_torque_limit(motor, w_rad_s, torque)
    over = abs(torque) > limit
    if not (any_true(over) or any_true(faulted)):
        return w_loop, j_loop, torque
    held = where(torque > 0.0, limit, -limit)
    j_bare = j + dt_s * c_v
    w_held = (j * w_rad_s + dt_s * held) / j_bare
    w = where(over, w_held, w_loop)
    j_eff = where(over, j_bare, j_loop)
    torque = where(over, held, torque)
    if not any_true(faulted):
        return w, j_eff, torque
    w_off, j_off = free_rotor_step(motor, w_rad_s, dt_s)
    return where(faulted, w_off, w), where(faulted, j_off, j_eff), where(faulted, 0.0, torque)


def following_error_faults(motor: ServoDrive, error_steps):
    """Whether a following error trips the drive: ``|e|`` past its limit (elementwise bool)."""
    return abs(error_steps) > motor.following_error_limit_steps


class FollowingErrorFault(RuntimeError):
    """A servo drive's error counter passed its following-error limit: the drive switched off.

    Raised by :class:`ceilnav.sim.physics.OmniBody` (and so the pymunk sandbox);
    :class:`ceilnav.sim.batch.BatchOmni` reports it per robot instead
    (:attr:`ceilnav.sim.batch.BatchOmni.drive_faults`).
    """
