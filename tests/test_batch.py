"""The two integrators of the one wheel model: pymunk (one robot) and numpy (N robots)."""

import numpy as np
import pytest

from ceilnav import kinematics as kin
from ceilnav.robot import RobotParams
from ceilnav.sim.batch import BatchOmni
from ceilnav.sim.drive import FrameClock
from ceilnav.sim.physics import SURFACES, BodyParams, Floor, OmniBody, PhysicsSimulator, Surface
from ceilnav.sim.substep import SUBSTEP_CYCLES

P = RobotParams()
CASES = [
    (BodyParams(), SURFACES["tile"]),
    (BodyParams(payload_kg=5.0, payload_offset_m=(0.05, -0.03),
                wheel_radius_error=(0.01, -0.02, 0.0), com_height_m=0.15), SURFACES["wet"]),
    (BodyParams(mounting_angle_error_rad=(0.02, 0.0, -0.01)),
     Surface("pile", mu=0.8, roller_mu=0.03, drift=0.03, drift_direction_rad=1.0)),
]
POSES = np.array([[0.0, 0.0, 0.3], [1.0, 2.0, -1.0], [0.5, -1.0, 2.0]])
HEADINGS = [0.1, 2.0, -2.5]


def pymunk_leg(pose, body, surface, rates, duration_s, drive=None):
    """:meth:`BatchOmni.drive_rates`' commands on its substep grid, given to one pymunk body
    (``drive``: its motors, default ``DriveParams()``; also used by test_motor_servo)."""
    omni = OmniBody(P, pose, body=body, drive=drive, floor=Floor(base=surface))
    f_in = 2 * P.max_step_rate_hz
    clock = FrameClock(P.frame_rate_hz, f_in)
    per_cycle = np.asarray(rates) * P.steps_per_wheel_rad / f_in
    command, cycle, end, k, frames = np.zeros(3), 0, int(round(duration_s * f_in)), 1, []
    while cycle < end:
        stop = min((cycle // SUBSTEP_CYCLES + 1) * SUBSTEP_CYCLES, end, clock.cycle_of(k))
        command = command + per_cycle * (stop - cycle)
        omni.advance(list(command), (stop - cycle) / f_in)
        cycle = stop
        if stop == clock.cycle_of(k):
            frames.append(omni.pose_world)
            k += 1
    return np.array(frames), omni


def test_the_two_integrators_agree_on_the_same_commands_over_a_leg():
    # a 4 m leg from standstill (the rectangular start slips) on tile, wet tile with a payload
    # and load transfer, a drifting pile with mounting errors, and a floor too slick to grip
    cases = [*CASES, (BodyParams(), Surface("slick", mu=0.05, roller_mu=0.01))]
    poses = np.vstack([POSES, [0.0, 0.0, 0.0]])
    rates = np.array([kin.heading_wheel_rates(a, poses[i, 2], P)
                      for i, a in enumerate([*HEADINGS, 1.0])])
    duration = 4.0 / P.max_linear_speed_m_s
    batch = BatchOmni(P, poses, [c[0] for c in cases], [c[1] for c in cases])
    batch.drive_rates(rates, duration)
    for i, (body, surface) in enumerate(cases):
        frames, omni = pymunk_leg(poses[i], body, surface, rates[i], duration)
        assert frames.shape == batch.frames()[:, i].shape
        # the same model on the same numbers; the integrators are the same operations
        # (Chipmunk's position-then-velocity step), so only rounding may differ (the
        # pose read-out's transform, libm's against numpy's sine): 1e-9 m is a millionth of
        # a millimetre, and a thousand times what either has been seen to differ by
        np.testing.assert_allclose(frames, batch.frames()[:, i], rtol=0, atol=1e-9)
        np.testing.assert_allclose(omni.slip_m, batch.slip_m[i], rtol=0, atol=1e-9)
        np.testing.assert_array_equal(omni.lost_steps, batch.lost_steps[i])
        assert np.hypot(*(frames[-1, :2] - poses[i, :2])) > 3.5
        assert omni.slip_m.sum() > 1e-3                  # the comparison includes slip


def test_batch_matches_the_pymunk_sandbox_frame_by_frame():
    rates = np.array([kin.heading_wheel_rates(a, POSES[i, 2], P) for i, a in enumerate(HEADINGS)])
    batch = BatchOmni(P, POSES, [c[0] for c in CASES], [c[1] for c in CASES])
    batch.drive_rates(rates, 3.0)
    frames = batch.frames()
    assert frames.shape == (21, 3, 3)
    for i, (body, surface) in enumerate(CASES):
        sim = PhysicsSimulator(None, P, POSES[i], body=body, floor=Floor(base=surface))
        sim.drive(rates[i], 3.0, capture=False)
        log = sim.log
        truth = log.pose_world[log.is_frame]
        np.testing.assert_allclose(log.time_s[log.is_frame], batch.frame_times_s)
        # the sandbox follows whole pulses, the batch the exact rates: < 1 step of difference
        assert np.abs(truth[:, :2] - frames[:, i, :2]).max() < 2e-4
        assert np.abs(truth[:, 2] - frames[:, i, 2]).max() < 3e-4
        np.testing.assert_allclose(sim.slip_m, batch.slip_m[i], atol=1e-4)
        assert sim.slip_m.sum() > 1e-4                    # the comparison includes slip


def test_batch_bounds():
    with pytest.raises(ValueError, match="one body and one surface each"):
        BatchOmni(P, POSES, [BodyParams()], [SURFACES["tile"]] * 3)
    batch = BatchOmni(P, POSES[:1], [BodyParams()], [SURFACES["tile"]])
    with pytest.raises(ValueError, match="f_max"):
        batch.drive_rates([[10.0, 0.0, 0.0]], 1.0)
    with pytest.raises(ValueError, match="duration_s"):
        batch.drive_rates([[0.0, 0.0, 0.0]], float("inf"))
    with pytest.raises(ValueError, match="substep_cycles"):
        BatchOmni(P, POSES[:1], [BodyParams()], [SURFACES["tile"]], substep_cycles=100)


def test_the_steady_shortcut_matches_full_integration():
    rng = np.random.default_rng(0)
    n = 12
    bodies = [BodyParams(wheel_radius_error=tuple(rng.uniform(-0.01, 0.01, 3)),
                         mounting_angle_error_rad=tuple(rng.uniform(-0.01, 0.01, 3)),
                         payload_kg=float(rng.uniform(0, 5)),
                         payload_offset_m=tuple(rng.uniform(-0.07, 0.07, 2)))
              for _ in range(n)]
    surfaces = [SURFACES[("tile", "wet")[k % 2]] for k in range(n)]
    poses = np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(-3, 3, n)])
    rates = np.array([kin.heading_wheel_rates(rng.uniform(-3, 3), poses[i, 2], P)
                      for i in range(n)])
    full, fast = (BatchOmni(P, poses, bodies, surfaces) for _ in range(2))
    full.drive_rates(rates, 20.0)
    fast.drive_rates(rates, 20.0, steady=True)
    assert fast.frame_times_s == full.frame_times_s
    np.testing.assert_allclose(fast.frames(), full.frames(), rtol=0, atol=5e-5)
    np.testing.assert_allclose(fast.slip_m, full.slip_m, rtol=0, atol=1e-6)
    assert fast.cycle == full.cycle
    assert np.hypot(*(full.pose_world[:, :2].T)).min() > 1.7   # robots really drove 2 m


def test_a_batch_on_a_drifting_floor_is_integrated_in_full():
    # the carpet's push turns with a turning robot: its speeds can settle below the
    # shortcut's bounds while its path is no arc, so such a batch never coasts
    rng = np.random.default_rng(1)
    n = 4
    bodies = [BodyParams(wheel_radius_error=tuple(rng.uniform(-0.01, 0.01, 3))) for _ in range(n)]
    poses = np.column_stack([np.zeros(n), np.zeros(n), rng.uniform(-3, 3, n)])
    rates = np.array([kin.heading_wheel_rates(rng.uniform(-3, 3), poses[i, 2], P)
                      for i in range(n)])
    surfaces = [SURFACES["carpet"]] + [SURFACES["tile"]] * (n - 1)   # one drifting robot
    full, fast = (BatchOmni(P, poses, bodies, surfaces) for _ in range(2))
    full.drive_rates(rates, 3.0)
    fast.drive_rates(rates, 3.0, steady=True)
    np.testing.assert_array_equal(fast.frames(), full.frames())
    np.testing.assert_array_equal(fast.slip_m, full.slip_m)
