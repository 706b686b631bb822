import math

import numpy as np
import pytest

from ceilnav import RobotParams
from ceilnav import kinematics as kin
from ceilnav import motors as mot
from ceilnav.frames import relative_pose, wrap_angle
from ceilnav.sim import (
    Frame,
    KinematicSimulator,
    SimLog,
    Simulation,
    integrate_constant_twist,
    pose_after_wheel_increments,
)

P = RobotParams()
STEP_RIM_M = P.wheel_radius_m / P.steps_per_wheel_rad  # one step of wheel rim, ~13 um


class FakeCamera:
    """Records the poses it is asked to render; the image encodes the call number."""

    def __init__(self):
        self.poses = []

    def capture(self, pose_world):
        self.poses.append(np.array(pose_world, dtype=float))
        return np.full((2, 2), len(self.poses), dtype=np.int64)


def test_implements_the_protocol():
    sim = KinematicSimulator(FakeCamera())
    assert isinstance(sim, Simulation)
    assert not isinstance(object(), Simulation)


def test_pure_spin_matches_eq3():
    sim = KinematicSimulator(None, P, pose_world=(1.0, -2.0, 0.3))
    rate = 0.8 * P.max_wheel_rate_rad_s
    frames = sim.drive([rate, rate, rate], 7.0)
    assert len(frames) == 49
    # eq. (3): equal wheel rates give thetadot = -R rate / W and no translation
    expected = 0.3 - P.wheel_radius_m * rate / P.body_radius_m * sim.time_s
    assert sim.pose_world[:2] == pytest.approx([1.0, -2.0], abs=1e-12)
    half_step_turn = 0.5 * P.wheel_radius_m / P.body_radius_m / P.steps_per_wheel_rad
    assert abs(wrap_angle(sim.pose_world[2] - expected)) <= half_step_turn
    assert np.all(sim.commanded_steps == sim.commanded_steps[0])


@pytest.mark.parametrize("theta_g_deg", [0.0, 65.0, 169.0, 245.0, 349.0])
@pytest.mark.parametrize("theta_deg", [0.0, 37.0, -120.0])
def test_pure_translation_matches_eq10_eq5(theta_g_deg, theta_deg):
    th = math.radians(theta_deg)
    sim = KinematicSimulator(None, P, pose_world=(0.5, 0.25, th))
    rates = kin.heading_wheel_rates(math.radians(theta_g_deg), th, P)
    for _ in range(70):
        sim.step_frame(rates)
    t = sim.time_s
    assert t == pytest.approx(10.0, abs=1 / mot.input_clock_hz(P))
    v = P.max_linear_speed_m_s
    expected = np.array([0.5, 0.25]) + v * t * np.array(
        [math.cos(math.radians(theta_g_deg)), math.sin(math.radians(theta_g_deg))]
    )
    # the free-running dividers keep every wheel within half a step of the commanded angle,
    # also the wheel held exactly at f_max when theta_g - theta points along a drive direction
    assert np.all(np.abs(sim.commanded_steps - rates * P.steps_per_wheel_rad * t) <= 0.5 + 1e-6)
    assert np.linalg.norm(sim.pose_world[:2] - expected) < 3 * STEP_RIM_M
    assert abs(wrap_angle(sim.pose_world[2] - th)) < 3 * STEP_RIM_M / P.body_radius_m


def test_constant_twist_is_a_circle():
    # a constant body twist traces a circle of radius |v| / omega about a fixed centre
    v_robot = np.array([0.05, 0.01, 0.15])
    rates = kin.inverse(v_robot, P)
    assert np.all(np.abs(rates) < P.max_wheel_rate_rad_s)
    sim = KinematicSimulator(None, P, pose_world=(0.0, 0.0, 0.0))
    sim.drive(rates, 20.0)
    log = sim.log
    speed = np.hypot(*v_robot[:2])
    centre = np.array([-v_robot[1], v_robot[0]]) / v_robot[2]
    radii = np.linalg.norm(log.pose_world[:, :2] - centre, axis=1)
    assert np.allclose(radii, speed / v_robot[2], atol=1e-4)
    twist = kin.forward(sim.commanded_steps / P.steps_per_wheel_rad, P)
    end = integrate_constant_twist((0, 0, 0), twist, 1.0)
    assert np.allclose(sim.pose_world[:2], end[:2], atol=1e-9)


def test_integrate_constant_twist_closed_forms():
    assert np.allclose(integrate_constant_twist((1, 2, 0), (0.1, 0, 0), 3.0), [1.3, 2, 0])
    quarter = integrate_constant_twist((0, 0, 0), (1.0, 0, math.pi / 2), 1.0)
    assert np.allclose(quarter, [2 / math.pi, 2 / math.pi, math.pi / 2])
    # the small-angle series (|turn| < 1e-6 rad) joins the exact arc continuously
    a = integrate_constant_twist((0, 0, 0.4), (0.2, -0.1, 0.9999e-6), 1.0)
    b = integrate_constant_twist((0, 0, 0.4), (0.2, -0.1, 1.0001e-6), 1.0)
    assert np.allclose(a[:2], b[:2], rtol=0, atol=1e-10)
    straight = integrate_constant_twist((0, 0, 0.4), (0.2, -0.1, 0.0), 1.0)
    assert np.allclose(straight[:2], [0.2 * math.cos(0.4) + 0.1 * math.sin(0.4),
                                      0.2 * math.sin(0.4) - 0.1 * math.cos(0.4)])
    with pytest.raises(ValueError, match="v_robot"):
        integrate_constant_twist((0, 0, 0), (1, 2), 1.0)
    with pytest.raises(ValueError, match="duration_s"):
        integrate_constant_twist((0, 0, 0), (1, 2, 3), -1.0)


@pytest.mark.parametrize("accel", [None, 0.1])
def test_relative_move_forward_of_inverse_within_one_step(accel):
    rng = np.random.default_rng(11)
    profile = mot.MotionProfile(accel_m_s2=accel)
    for _ in range(15):
        start = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
        delta = rng.uniform(-0.35, 0.35, size=2)
        sim = KinematicSimulator(None, P, pose_world=start, profile=profile)
        sim.step_frame([0.0, 0.0, 0.0])  # the move starts on a frame, not at t=0
        sim.move(kin.move_increments(delta, P))
        rel = relative_pose(start, sim.pose_world)
        assert np.linalg.norm(rel[:2] - delta) < STEP_RIM_M
        assert abs(rel[2]) < STEP_RIM_M / P.body_radius_m


def test_move_duration_and_encoders_exact():
    sim = KinematicSimulator(None, P)
    steps = np.array([4000, -2500, 123])
    t0 = sim.time_s
    sim.move_steps(steps)
    np.testing.assert_array_equal(sim.commanded_steps, steps)
    plan = mot.plan_steps(steps, P)
    assert sim.time_s - t0 == pytest.approx(plan.duration_s, abs=1e-12)
    sim.move_steps(-steps, mot.MotionProfile(accel_m_s2=0.3))
    np.testing.assert_array_equal(sim.commanded_steps, 0)
    assert np.allclose(sim.pose_world, 0, atol=1e-12)
    sim.move(np.radians([10.0, 0.0, -5.0]))  # 683.3 and -341.65 steps
    np.testing.assert_array_equal(sim.commanded_steps, [683, 0, -342])


def test_encoders_in_frames_count_the_divider_pulses():
    sim = KinematicSimulator(FakeCamera(), P)
    steps = [7000, -3000, 1]
    frames = sim.move_steps(steps)
    plan = mot.plan_steps(steps, P)
    for fr in frames:
        n = round(fr.time_s * plan.f_in_hz)
        np.testing.assert_array_equal(fr.commanded_steps, plan.steps_after_cycles(n))
    # pose at each frame lies on the move's arc, in proportion to progress
    log = sim.log
    rows = log.is_frame
    u = log.time_s[rows] / plan.duration_s
    inc = np.asarray(steps) / P.steps_per_wheel_rad
    for ui, pose in zip(u, log.pose_world[rows], strict=True):
        assert np.allclose(pose, pose_after_wheel_increments((0, 0, 0), ui * inc, P), atol=1e-12)


def test_frame_timing_at_7_fps_and_camera_poses():
    cam = FakeCamera()
    sim = KinematicSimulator(cam, P, pose_world=(0.1, 0.2, 0.3))
    rates = kin.heading_wheel_rates(0.5, 0.3, P)
    frames = [sim.step_frame(rates) for _ in range(30)]
    frames += sim.drive(rates, 2.0)  # 14 more frames
    frames += sim.move(kin.move_increments([0.2, 0.1], P))
    frames += sim.drive([0, 0, 0], 1.0, capture=False)  # 7 frames not rendered
    frames.append(sim.step_frame([0, 0, 0]))
    idx = np.array([f.index for f in frames])
    times = np.array([f.time_s for f in frames])
    n_move = len(frames) - 45
    assert np.all(np.diff(idx[:-1]) == 1) and idx[-1] - idx[-2] == 8
    assert np.all(np.abs(times - idx / P.frame_rate_hz) < 1 / mot.input_clock_hz(P))
    assert idx[43] == 44 and abs(times[43] - 44 / 7) < 1e-3 and n_move > 0
    # the camera saw exactly the logged ground truth, at every rendered frame
    assert len(cam.poses) == len(frames)
    log = sim.log
    logged = {int(k): pose for k, pose in zip(log.frame_index, log.pose_world, strict=True)}
    for i, (f, pose) in enumerate(zip(frames, cam.poses, strict=True)):
        assert f.image[0, 0] == i + 1  # each frame carries its own render
        assert np.allclose(pose[:2], logged[f.index][:2])
        assert abs(wrap_angle(pose[2] - logged[f.index][2])) < 1e-12
    assert np.all(np.diff(log.time_s) > 0)
    assert set(log.frame_index[log.is_frame]) == set(range(1, idx[-1] + 1))


def test_log_arrays_and_path_length():
    sim = KinematicSimulator(None, P)
    rates = kin.heading_wheel_rates(0.0, 0.0, P)
    sim.drive(rates, 5.0)
    sim.drive(-rates, 2.5)
    log = sim.log
    assert isinstance(log, SimLog)
    assert log.pose_world.shape == (len(log), 3) and log.commanded_steps.dtype == np.int64
    assert log.time_s[0] == 0 and log.frame_index[0] == -1
    v = P.max_linear_speed_m_s
    assert log.path_length_m() == pytest.approx(7.5 * v, abs=1e-4)
    assert sim.pose_world[0] == pytest.approx(2.5 * v, abs=1e-4)


def test_rates_capped_at_fmax():
    sim = KinematicSimulator(FakeCamera(), P)
    w = P.max_wheel_rate_rad_s
    with pytest.raises(ValueError, match="wheel 2 rate .* exceeds"):
        sim.step_frame([0.0, 1.01 * w, 0.0])
    with pytest.raises(ValueError, match="f_max"):
        sim.drive([w * 1.5, 0, 0], 1.0)
    with pytest.raises(ValueError, match="f_max"):
        sim.move([1.0, 0, 0], mot.MotionProfile(speed_m_s=0.2))
    assert sim.time_s == 0.0  # rejected commands do nothing
    # exactly at f_max the divider toggles every cycle: one step per two cycles
    for _ in range(14):
        before = sim.commanded_steps.copy()
        c0 = sim.cycle
        sim.step_frame([w, -w, w])
        n = sim.cycle - c0
        assert np.all(np.abs(sim.commanded_steps - before) <= (n + 1) // 2)
    # and over many frames of odd and even cycle counts, exactly f_max on average
    assert abs(sim.commanded_steps[0] - P.max_step_rate_hz * sim.time_s) <= 0.5


def test_zero_rate_never_steps_and_zero_duration_is_noop():
    sim = KinematicSimulator(None, P)
    sim.drive([0.3, 0.0, -0.3], 0.1234)
    before = sim.commanded_steps.copy()
    sim.drive([0.0, 0.0, 0.0], 3.0)
    np.testing.assert_array_equal(sim.commanded_steps, before)
    t = sim.time_s
    assert sim.drive([0.1, 0.1, 0.1], 0.0) == []
    assert sim.time_s == t
    assert sim.move([0.0, 0.0, 0.0]) == [] and sim.time_s == t


def test_pose_after_wheel_increments_matches_simulator():
    inc = np.array([0.3, -0.7, 0.2])
    sim = KinematicSimulator(None, P, pose_world=(0.2, 0.1, -1.0))
    sim.move(inc)
    q = sim.commanded_steps / P.steps_per_wheel_rad
    expected = pose_after_wheel_increments((0.2, 0.1, -1.0), q, P)
    assert np.allclose(sim.pose_world[:2], expected[:2], atol=1e-12)


def test_bad_construction_and_commands():
    with pytest.raises(ValueError, match="capture"):
        KinematicSimulator(object())
    with pytest.raises(ValueError, match="params"):
        KinematicSimulator(None, params="paper")
    with pytest.raises(ValueError, match="pose_world"):
        KinematicSimulator(None, pose_world=(0, 0))
    with pytest.raises(ValueError, match="profile"):
        KinematicSimulator(None, profile="rect")
    sim = KinematicSimulator(None)
    for bad in ([1.0, 2.0], [0.0, float("nan"), 0.0], None):
        with pytest.raises(ValueError, match="wheel_rates_rad_s"):
            sim.step_frame(bad)
    for bad in (-1.0, float("inf"), "1", True):
        with pytest.raises(ValueError, match="duration_s"):
            sim.drive([0, 0, 0], bad)
    with pytest.raises(ValueError, match="profile"):
        sim.move([0.1, 0, 0], profile="trapezoid")
    with pytest.raises(ValueError, match="StepMove"):
        sim.run_move("move")
    with pytest.raises(ValueError, match="clocked"):
        sim.run_move(mot.StepMove((1, 0, 0), 10, 100.0))


def test_frame_is_what_guidance_gets():
    sim = KinematicSimulator(FakeCamera())
    f = sim.step_frame([0, 0, 0])
    assert isinstance(f, Frame) and f.index == 1 and f.image.shape == (2, 2)
    assert f.commanded_steps.tolist() == [0, 0, 0]
    assert sim.next_frame_time_s == pytest.approx(2 / 7, abs=1e-4)


def test_with_ceiling_camera_the_card_is_centred_after_a_move():
    from ceilnav.camera import CeilingCamera
    from ceilnav.frames import robot_to_pixel, world_to_robot
    from ceilnav.landmarks import Landmark

    lm = Landmark("7", 1.0, 0.5, math.radians(293))
    cam = CeilingCamera([lm], P)
    start = (0.8, 0.35, 0.4)
    sim = KinematicSimulator(cam, P, pose_world=start)
    first = sim.step_frame([0, 0, 0])
    assert first.image.shape == (480, 800, 3) and first.image.dtype == np.uint8
    # eq. (11)-(12): the landmark origin in the robot frame is the relative move to make
    delta = world_to_robot(lm.origin, sim.pose_world)
    sim.move(kin.move_increments(delta, P))
    frame = sim.step_frame([0, 0, 0])
    img = frame.image.astype(int)
    blue = (img[..., 0] > 150) & (img[..., 2] < 100)
    yellow = (img[..., 2] > 180) & (img[..., 0] < 120)
    assert blue.sum() > 500 and yellow.sum() > 2000

    def centroid(mask):
        r, c = np.nonzero(mask)
        return np.array([c.mean(), r.mean()])

    f_px, b_px = centroid(blue), centroid(yellow)
    # F and B where the ground-truth pose puts them, and their midpoint at the image centre
    pose = sim.pose_world
    assert np.allclose(f_px, robot_to_pixel(world_to_robot(lm.F_world, pose), P), atol=1.5)
    assert np.allclose(b_px, robot_to_pixel(world_to_robot(lm.B_world, pose), P), atol=1.5)
    assert np.allclose((f_px + b_px) / 2, [P.origin_col_px, P.origin_row_px], atol=1.5)
    # alpha of eq. (7) seen in the image gives the heading back: theta = phi - alpha
    d = b_px - f_px
    alpha = math.atan2(-d[1], d[0])  # pixel rows grow against y_r (eq. 2)
    assert abs(wrap_angle(lm.phi_rad - alpha - pose[2])) < math.radians(1.0)
