"""The wheel model's pieces: one robot's floats and N robots' arrays give the same numbers,
the Coulomb-limited traction is a proper friction law, pole slips come in whole periods."""

import dataclasses

import numpy as np
import pytest

from ceilnav.robot import RobotParams
from ceilnav.sim.contact import (
    creep_compliance,
    inverse3,
    traction_impulses,
    traction_matrix,
)
from ceilnav.sim.motor import (
    Stepper,
    gearbox_friction,
    pole_slips,
    pull_out_torque,
    rotor_spring,
    rotor_step,
)
from ceilnav.sim.physics_params import BodyParams, DriveParams, contact_model

P = RobotParams()
MOTOR = Stepper.from_params(DriveParams.synchronous(), P)
RNG = np.random.default_rng(11)


def _systems(n, compliance=(0.0, 0.0, 0.0)):
    """N traction systems of real robots (payloads, mounting errors) and wheel inertias."""
    out = []
    for _ in range(n):
        body = BodyParams(payload_kg=float(RNG.uniform(0, 8)),
                          payload_offset_m=tuple(RNG.uniform(-0.08, 0.08, 2)),
                          mounting_angle_error_rad=tuple(RNG.uniform(-0.05, 0.05, 3)))
        b = contact_model(P, body).body_matrix()
        j_eff = RNG.uniform(0.5, 3.0, 3) * MOTOR.inertia_kg_m2
        out.append(traction_matrix(b.tolist(), [P.wheel_radius_m] * 3, j_eff.tolist(),
                                   compliance))
    return out


@pytest.mark.parametrize("creep", [False, True])
def test_traction_is_the_creep_law_within_the_limits_and_slides_at_them(creep):
    # the impulses of one substep: lam_i = clip(s_i / e_i, -L_i, L_i) of the slip s_i they
    # leave (e = 0: a rigid contact), every wheel either free or at its limit with the
    # law asking for more -- never held at the limit with its slip driven past it
    n = 400
    dt = 31 / (2 * P.max_step_rate_hz)
    e = (tuple(float(creep_compliance(20.0, 20.0, v, dt)) for v in (0.1, 0.05, 0.005))
         if creep else (0.0, 0.0, 0.0))
    systems = _systems(n, e)
    sigma = RNG.normal(0.0, 0.01, (n, 3))                 # slip speeds, m/s
    limit = RNG.uniform(0.0, 0.03, (n, 3))                # mu N dt, N s (tile: 0.023)
    clamped_seen = free_seen = exact_seen = released_seen = 0
    for a, s, lim in zip(systems, sigma, limit, strict=True):
        lam = np.array(traction_impulses(a, inverse3(a), list(s), list(lim)))
        left = s - np.array(a) @ lam                       # past what the creep law leaves
        assert np.all(np.abs(lam) <= lim * (1 + 1e-12))
        unlimited = np.linalg.solve(np.array(a), s)
        if np.all(np.abs(unlimited) <= lim):               # nothing to limit: the exact impulses
            np.testing.assert_allclose(lam, unlimited, rtol=1e-9, atol=1e-15)
            exact_seen += 1
        for i in range(3):
            if abs(lam[i]) < lim[i] * (1 - 1e-9):          # free: the creep law holds
                assert abs(left[i]) < 1e-9
                free_seen += 1
                released_seen += abs(unlimited[i]) > lim[i]  # over alone, freed by the others
            else:                                          # at its limit, asking for more
                assert abs(lam[i]) == pytest.approx(lim[i], rel=1e-12)
                assert lam[i] * left[i] >= -1e-15
                clamped_seen += 1
    assert clamped_seen > 100 and free_seen > 100 and exact_seen > 10   # every regime
    # wheels over their limit without the others' limits that end free: those a solve that
    # never released a clamped wheel got wrong
    assert released_seen > 5


def test_creep_leaves_a_slip_that_grows_with_the_traction_until_it_saturates():
    # one wheel of a robot held still (a huge body): the traction against the slip the
    # substep starts with follows F = C N s / V up to mu N, then stays there
    dt, load, v_roll, stiffness, mu = 1e-3, 20.0, 0.1, 20.0, 0.6
    e = float(creep_compliance(stiffness, load, v_roll, dt))
    heavy = ((1e-9, 0.0, 0.0), (0.0, 1e-9, 0.0), (0.0, 0.0, 1e-9))
    forces, slips = [], []
    for s0 in np.linspace(0.0, 0.02, 41):
        a = traction_matrix(heavy, [P.wheel_radius_m] * 3, [1e9] * 3, (e, e, e))
        lam = traction_impulses(a, inverse3(a), [s0, 0.0, 0.0], [mu * load * dt] * 3)
        forces.append(lam[0] / dt)
        slips.append(s0 - a[0][0] * lam[0] + e * lam[0])   # the slip the contact keeps
    forces, slips = np.array(forces), np.array(slips)
    linear = forces < mu * load * (1 - 1e-9)
    np.testing.assert_allclose(forces[linear], stiffness * load * slips[linear] / v_roll,
                               rtol=1e-6)
    np.testing.assert_allclose(forces[~linear], mu * load, rtol=1e-12)
    assert linear.sum() > 5 and (~linear).sum() > 5
    assert np.all(np.diff(forces) >= -1e-12)


def test_one_robot_and_n_robots_compute_the_same_numbers():
    n = 300
    systems = _systems(n)
    sigma = RNG.normal(0.0, 0.05, (n, 3))
    limit = RNG.uniform(0.0, 2e-3, (n, 3))
    stacked = tuple(tuple(np.array([a[i][j] for a in systems]) for j in range(3))
                    for i in range(3))
    lam_n = traction_impulses(stacked, inverse3(stacked), list(sigma.T), list(limit.T))
    for k, a in enumerate(systems):
        lam_1 = traction_impulses(a, inverse3(a), [float(x) for x in sigma[k]],
                                  [float(x) for x in limit[k]])
        np.testing.assert_allclose(lam_1, [lam_n[i][k] for i in range(3)], rtol=1e-12,
                                   atol=1e-18)
    # the motor, on rates and lags that saturate some rotors and not others
    dt = 31 / (2 * P.max_step_rate_hz)
    w, lag = RNG.normal(0.0, 30.0, n), RNG.normal(0.0, 1.5, n)
    rate = RNG.uniform(-P.max_step_rate_hz, P.max_step_rate_hz, n)
    spring_n = rotor_spring(MOTOR, rate, dt)
    w_n, j_n = rotor_step(MOTOR, spring_n, w, lag, dt)
    g_n = gearbox_friction(MOTOR, w_n, j_n, dt)
    assert 0 < np.count_nonzero(j_n == MOTOR.inertia_kg_m2) < n   # both regimes
    for k in range(n):
        w_1, j_1 = rotor_step(MOTOR, rotor_spring(MOTOR, float(rate[k]), dt), float(w[k]),
                              float(lag[k]), dt)
        assert (w_1, j_1) == (w_n[k], j_n[k])
        assert gearbox_friction(MOTOR, w_1, j_1, dt) == g_n[k]


@pytest.mark.parametrize("lag", [0.0, 1.99, -1.99, 2.01, -2.01, 5.9, 6.1, -9.5, 37.0])
def test_pole_slips_are_whole_periods_that_bring_the_lag_back(lag):
    lost = pole_slips(lag)
    assert lost % 4 == 0
    assert abs(lag - lost) <= 2.0
    assert (lost == 0) == (abs(lag) <= 2.0)
    np.testing.assert_array_equal(pole_slips(np.array([lag])), [lost])


def test_the_drive_torque_peaks_at_one_step_of_lag_and_falls_after():
    # a rotor held still (a huge inertia): the torque it gets over a substep at each lag
    held = dataclasses.replace(MOTOR, inertia_kg_m2=1e6, viscous_n_m_s=0.0)
    dt, rate = 1e-3, 1000.0
    spring = rotor_spring(held, rate, dt)
    lags = np.linspace(0.0, 2.0, 201)
    torque = np.array([rotor_step(held, spring, 0.0, float(e), dt)[0] for e in lags]) * 1e6 / dt
    t_po = pull_out_torque(held, rate)
    peak = int(np.argmax(torque))
    assert lags[peak] == pytest.approx(1.0, abs=0.011)
    assert torque[peak] == pytest.approx(t_po, rel=1e-6)
    assert np.all(np.diff(torque[peak:]) < 0) and torque[-1] < 1e-4 * t_po   # 0 at 2 steps
    beyond = lags > 2 / np.pi                              # past the tangent: the sine
    np.testing.assert_allclose(torque[beyond], t_po * np.sin(np.pi * lags[beyond] / 2),
                               rtol=0, atol=1e-5 * t_po)   # (the rotor creeps a hair)
    near = lags < 0.1                                      # near zero lag: its tangent
    np.testing.assert_allclose(torque[near], t_po * np.pi / 2 * lags[near], rtol=1e-6,
                               atol=1e-12)


def test_the_gearhead_caps_the_torque_at_the_wheel():
    capped = Stepper.from_params(DriveParams.synchronous(gearbox_torque_limit_n_m=5.0), P)
    free = Stepper.from_params(DriveParams.synchronous(), P)   # the idealised drive: no cap
    assert DriveParams().gearbox_torque_limit_n_m == 15.0       # the default's gearhead
    rates = np.array([0.0, 2000.0, P.max_step_rate_hz])
    assert np.all(pull_out_torque(free, rates) > 5.0)      # the drive could give more
    np.testing.assert_allclose(pull_out_torque(capped, rates), 5.0)


def test_on_a_wet_rectangular_start_no_clamped_wheel_is_driven_past_its_slip(monkeypatch):
    # every traction solve of a wet floor's abrupt start, recorded: a wheel at its Coulomb
    # limit must be asking for more (its leftover slip along its impulse), never held there
    # while the others have made it slip backwards
    import ceilnav.sim.substep as substep
    from ceilnav import kinematics as kin
    from ceilnav.sim.physics import SURFACES, Floor, OmniBody

    seen = []
    solve = substep.traction_impulses

    def recorded(a, a_inv, sigma, limit):
        lam = solve(a, a_inv, sigma, limit)
        seen.append((np.array(a), np.array(sigma), np.array(limit), np.array(lam)))
        return lam

    monkeypatch.setattr(substep, "traction_impulses", recorded)
    f_in = 2 * P.max_step_rate_hz
    cycles = substep.SUBSTEP_CYCLES
    for heading in (0.0, 0.7, 2.0, 4.0):
        omni = OmniBody(P, (0.0, 0.0, 0.0), floor=Floor(base=SURFACES["wet"]))
        per = np.asarray(kin.heading_wheel_rates(heading, 0.0, P)) * P.steps_per_wheel_rad
        for k in range(1, int(0.3 * f_in / cycles)):
            omni.advance(list(per * k * cycles / f_in), cycles / f_in)
    clamped = 0
    for a, sigma, limit, lam in seen:
        left = sigma - a @ lam
        at_limit = (limit > 0) & (np.abs(lam) >= limit * (1 - 1e-12))
        clamped += int(at_limit.sum())
        assert np.all(lam[at_limit] * left[at_limit] >= -1e-15)
    assert clamped > 100                                   # the start does slide
