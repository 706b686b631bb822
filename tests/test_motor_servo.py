"""The servo drive (pulse-type position control): its loop, its limits, its faults, and the
two integrators agreeing on it."""

import dataclasses
import math
import re

import numpy as np
import pytest
from test_batch import pymunk_leg  # one substep-grid driver of a pymunk body for both files

from ceilnav import kinematics as kin
from ceilnav.robot import RobotParams
from ceilnav.sim.batch import CONVERGENCE_TOLERANCE, BatchOmni, convergence
from ceilnav.sim.floor import SURFACES
from ceilnav.sim.motor import (
    ServoDrive,
    Stepper,
    drive_motor,
    following_error_faults,
    servo_step,
    servo_torque_limit,
)
from ceilnav.sim.physics import BodyParams, Floor, OmniBody, PhysicsSimulator
from ceilnav.sim.physics_params import DriveParams, ServoParams
from ceilnav.sim.substep import SUBSTEP_CYCLES

P = RobotParams()
F_IN = 2 * P.max_step_rate_hz
DT = SUBSTEP_CYCLES / F_IN
SERVO = DriveParams.datasheet_servo()
MOTOR = ServoDrive.from_params(SERVO, P)
RNG = np.random.default_rng(5)


def _start(drive, floor, heading, duration_s):
    """A rectangular start in ``heading`` (robot frame): the lag of every wheel at every substep."""
    omni = OmniBody(P, (0.0, 0.0, 0.0), drive=drive, floor=Floor(base=SURFACES[floor]))
    per = np.asarray(kin.heading_wheel_rates(heading, 0.0, P)) * P.steps_per_wheel_rad
    lags = []
    for k in range(1, int(round(duration_s / DT)) + 1):
        omni.advance(list(per * k * DT), DT)
        lags.append(omni.following_error_steps)
    return omni, np.array(lags)


def test_the_datasheet_servo_is_the_faulhaber_motor_behind_the_gearhead():
    assert MOTOR.inertia_kg_m2 == pytest.approx(3.4e-6 * P.gear_ratio ** 2
                                                + SERVO.wheel_inertia_kg_m2)
    assert MOTOR.stall_torque_n_m == pytest.approx(0.65 * P.gear_ratio * 0.371)
    assert MOTOR.torque_limit_n_m == 15.0
    # the tuning rule: a critically damped loop, omega_n = pi f_v, far below the substep
    j, s = MOTOR.inertia_kg_m2, MOTOR.steps_per_rad
    omega_sq = MOTOR.position_gain_n_m_per_step * s / j
    two_zeta_omega = MOTOR.velocity_gain_n_m_s / j
    zeta = two_zeta_omega / (2.0 * math.sqrt(omega_sq))
    assert zeta == pytest.approx(1.0)
    assert math.sqrt(omega_sq) == pytest.approx(math.pi * SERVO.servo.velocity_bandwidth_hz)
    assert math.sqrt(omega_sq) * DT < 0.1
    assert isinstance(drive_motor(SERVO, P), ServoDrive)
    assert isinstance(drive_motor(DriveParams.synchronous(), P), Stepper)
    assert isinstance(drive_motor(DriveParams(), P), ServoDrive)
    assert DriveParams() == SERVO                        # the paper's kind of drive is the default


def test_an_abrupt_start_lags_by_many_steps_and_recovers_them_all():
    # the rotor (0.21 kg m^2 at the wheel) cannot reach f_max at once: the error counter
    # grows far past the two steps a synchronous drive survives, then the loop catches up
    # and every commanded step is done
    for heading in (0.0, 0.7):
        omni, lags = _start(SERVO, "tile", heading, 0.6)
        peak = np.abs(lags).max()
        assert peak > 20.0
        assert np.all(omni.lost_steps == 0)
        at_peak = int(np.abs(lags).max(axis=1).argmax())
        assert at_peak * DT < 0.1                           # at the start, not later
        assert np.abs(lags[-1]).max() < 1.0                 # back within a step
        assert np.abs(lags[int(0.3 / DT):]).max() < 1.0     # and stays there
    # the synchronous drive with the same rotor slips poles at the same start
    stepper = DriveParams.datasheet(gearbox_torque_limit_n_m=None)
    omni, _ = _start(stepper, "tile", 0.0, 0.3)
    assert np.abs(omni.lost_steps).max() > 0


def test_the_torque_never_exceeds_the_motor_line_or_the_gearhead():
    n = 4000
    w = RNG.uniform(-1.5, 1.5, n) * MOTOR.no_load_rate_rad_s
    lag = RNG.normal(0.0, 30.0, n) * RNG.choice([0.01, 1.0, 10.0], n)
    w_c = RNG.uniform(-P.max_wheel_rate_rad_s, P.max_wheel_rate_rad_s, n)
    w_end, j_eff, torque = servo_step(MOTOR, w, lag, w_c, DT)
    limit = servo_torque_limit(MOTOR, w, torque)
    assert np.all(np.abs(torque) <= limit * (1 + 1e-12))
    assert np.all(np.abs(torque) <= MOTOR.torque_limit_n_m * (1 + 1e-12))
    motoring = torque * w > 0
    line = MOTOR.stall_torque_n_m * np.clip(1 - np.abs(w) / MOTOR.no_load_rate_rad_s, 0, 1)
    assert np.all(np.abs(torque[motoring]) <= line[motoring] * (1 + 1e-12))
    past_no_load = np.abs(w) >= MOTOR.no_load_rate_rad_s     # only braking is left there
    assert past_no_load.sum() > 100 and np.all(torque[past_no_load] * w[past_no_load] <= 0.0)
    saturated = j_eff == MOTOR.inertia_kg_m2 + DT * MOTOR.viscous_n_m_s
    assert 100 < saturated.sum() < n - 100                 # both regimes tested
    # the rate it leaves is what that torque and the viscous friction do to the inertia
    j, c_v = MOTOR.inertia_kg_m2, MOTOR.viscous_n_m_s
    np.testing.assert_allclose(j * (w_end - w) / DT, torque - c_v * w_end, rtol=1e-9, atol=1e-9)
    # without the gearhead's cap the motor's own line is the limit (59 N m at stall)
    uncapped = ServoDrive.from_params(dataclasses.replace(SERVO, gearbox_torque_limit_n_m=None), P)
    assert servo_torque_limit(uncapped, 0.0, 1.0) == pytest.approx(uncapped.stall_torque_n_m)
    assert servo_torque_limit(MOTOR, 0.0, 1.0) == 15.0


def test_the_torque_is_linear_in_the_error_and_held_at_the_limit_beyond():
    # a rotor held still (a huge inertia): no falling branch, unlike the synchronous drive
    held = dataclasses.replace(MOTOR, inertia_kg_m2=1e6, viscous_n_m_s=0.0)
    errors = np.linspace(-60.0, 60.0, 241)
    torque = np.array([servo_step(held, 0.0, float(e), 0.0, DT)[2] for e in errors])
    linear = np.abs(errors * held.position_gain_n_m_per_step) < held.torque_limit_n_m
    np.testing.assert_allclose(torque[linear], held.position_gain_n_m_per_step * errors[linear],
                               rtol=1e-6)
    np.testing.assert_allclose(np.abs(torque[~linear]), held.torque_limit_n_m)
    assert linear.sum() > 20
    assert np.all(np.diff(torque) >= 0.0) and (~linear).sum() > 20


def test_one_robot_and_n_robots_compute_the_same_servo_numbers():
    n = 300
    w = RNG.normal(0.0, 3.0, n)
    lag = RNG.normal(0.0, 40.0, n)
    w_c = RNG.uniform(-P.max_wheel_rate_rad_s, P.max_wheel_rate_rad_s, n)
    faulted = RNG.uniform(size=n) < 0.1
    out_n = servo_step(MOTOR, w, lag, w_c, DT, faulted)
    for k in range(n):
        out_1 = servo_step(MOTOR, float(w[k]), float(lag[k]), float(w_c[k]), DT, bool(faulted[k]))
        assert out_1 == tuple(float(x[k]) for x in out_n)
    assert np.all(out_n[2][faulted] == 0.0)                # a tripped drive gives no torque
    np.testing.assert_array_equal(following_error_faults(MOTOR, lag),
                                  np.abs(lag) > MOTOR.following_error_limit_steps)


def test_the_two_integrators_agree_on_the_servo():
    # as for the synchronous drive (tests/test_batch.py), on a 0.6 m leg from standstill (the
    # servo's run-up takes 30 ms; a longer leg only repeats the cruise) on tile,
    # wet tile with a payload and load transfer, and a drifting carpet with mounting errors
    cases = [(BodyParams(), SURFACES["tile"]),
             (BodyParams(payload_kg=5.0, payload_offset_m=(0.05, -0.03), com_height_m=0.15),
              SURFACES["wet"]),
             (BodyParams(mounting_angle_error_rad=(0.02, 0.0, -0.01)), SURFACES["carpet"])]
    poses = np.array([[0.0, 0.0, 0.3], [1.0, 2.0, -1.0], [0.5, -1.0, 2.0]])
    rates = np.array([kin.heading_wheel_rates(a, poses[i, 2], P)
                      for i, a in enumerate([0.1, 2.0, -2.5])])
    duration = 0.6 / P.max_linear_speed_m_s
    batch = BatchOmni(P, poses, [c[0] for c in cases], [c[1] for c in cases], SERVO)
    batch.drive_rates(rates, duration)
    for i, (body, surface) in enumerate(cases):
        frames, omni = pymunk_leg(poses[i], body, surface, rates[i], duration, SERVO)
        np.testing.assert_allclose(frames, batch.frames()[:, i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(omni.slip_m, batch.slip_m[i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(omni.following_error_steps, batch.following_error_steps[i],
                                   rtol=0, atol=1e-6)
        np.testing.assert_array_equal(batch.lost_steps[i], 0)
        assert not batch.drive_faults[i].any()
        assert omni.slip_m.sum() > 1e-4                   # the comparison includes slip


def test_the_steady_shortcut_matches_full_integration_for_the_servo(monkeypatch):
    # at constant speed the servo's error settles (a fraction of a step against friction)
    coasts = []
    coast = BatchOmni._coast
    monkeypatch.setattr(BatchOmni, "_coast", lambda self, *a: coasts.append(1) or coast(self, *a))
    rates = np.array([kin.heading_wheel_rates(a, 0.0, P) for a in (0.3, 1.5, 2.6)])
    runs = []
    for steady in (False, True):
        batch = BatchOmni(P, np.zeros((3, 3)), [BodyParams()] * 3, [SURFACES["tile"]] * 3,
                          SERVO)
        batch.drive_rates(rates, 3.0, steady=steady)
        runs.append(batch)
    full, shortcut = runs
    assert coasts == [1]                                   # the shortcut was taken
    np.testing.assert_allclose(shortcut.frames(), full.frames(), rtol=0, atol=2e-5)
    # the error counter is frozen where the coast begins, still settling by a few hundredths
    # of a step (0.05 step is 13 urad of wheel, 0.6 um of rim)
    np.testing.assert_allclose(shortcut.following_error_steps, full.following_error_steps,
                               rtol=0, atol=0.05)
    assert np.abs(full.following_error_steps).max() < 1.0


@pytest.mark.parametrize("floor", ["tile", "carpet"])
def test_the_servo_start_is_stable_and_near_converged_at_the_default_substep(floor):
    # the servo's 30 ms torque-limited run-up: at the default substep the start yaw and the
    # sideways offset (0.25 mm on tile) are within the tolerance of a 4x finer substep (the
    # load transfer follows the acceleration extrapolated to the substep; from the previous
    # substep's acceleration as it was, the tile offset changed by 2.6 %)
    coarse, default, finer = convergence(
        (4 * SUBSTEP_CYCLES, SUBSTEP_CYCLES, SUBSTEP_CYCLES // 4), surface=SURFACES[floor],
        directions=3, drive=SERVO)
    assert default.yaw_change < CONVERGENCE_TOLERANCE
    assert default.lateral_change < CONVERGENCE_TOLERANCE
    assert coarse.yaw_change > default.yaw_change               # and it does converge
    assert default.yaw_rad > math.radians(0.02) and default.lateral_m > 1e-4


def test_a_following_error_past_the_limit_trips_the_drive():
    tight = DriveParams.datasheet_servo(servo=ServoParams(following_error_limit_steps=20.0))
    sim = PhysicsSimulator(None, drive=tight)
    sim.move(kin.move_increments(np.array([0.5, 0.0])), capture=False)   # an outcome, logged
    assert sim.drive_fault.any() and sim.physics_log.drive_fault[-1].any()
    assert re.search(r"following error .* exceeds the drive's limit of 20 steps",
                     sim.drive_fault_detail)
    # the batch reports it per robot and keeps the others: a slow robot stays within the limit
    slow = 0.05 * np.asarray(kin.heading_wheel_rates(0.0, 0.0, P))
    fast = np.asarray(kin.heading_wheel_rates(0.0, 0.0, P))
    batch = BatchOmni(P, np.zeros((2, 3)), [BodyParams()] * 2, [SURFACES["tile"]] * 2, tight)
    batch.drive_rates(np.array([fast, slow]), 0.5)
    faults = batch.drive_faults
    assert faults[0].any() and not faults[1].any()
    tripped = faults[0]
    assert np.all(np.abs(batch.lost_steps[0][tripped]) > 20)   # a tripped wheel holds nothing
    np.testing.assert_array_equal(batch.lost_steps[1], 0)
    assert np.abs(batch.following_error_steps[1]).max() < 1.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(stall_torque_n_m=0.0), "stall_torque_n_m must be in"),
    (dict(no_load_speed_rpm=-1.0), "no_load_speed_rpm must be in"),
    (dict(velocity_bandwidth_hz=float("nan")), "velocity_bandwidth_hz"),
    (dict(position_gain_1_s=0.0), "position_gain_1_s must be in"),
    (dict(following_error_limit_steps=0.0), "following_error_limit_steps must be in"),
])
def test_servo_parameter_errors_say_what_was_expected(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ServoParams(**kwargs)


def test_a_drive_without_servo_parameters_is_refused_as_a_servo():
    with pytest.raises(ValueError, match="servo must be None .* or a ServoParams"):
        DriveParams(servo={"stall_torque_n_m": 0.3})
    with pytest.raises(ValueError, match="needs a DriveParams with servo="):
        ServoDrive.from_params(DriveParams.synchronous(), P)
