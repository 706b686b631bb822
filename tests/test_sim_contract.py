"""The simulator contract: every simulator of the package keeps these rules.

Each test runs against every factory in ``SIMULATORS`` (a new simulator is
appended there). A factory is called as ``factory(camera, params, pose_world,
rng)`` and must return a :class:`ceilnav.sim.Simulation`.
"""

import functools
import math

import numpy as np
import pytest

from ceilnav import RobotParams
from ceilnav import kinematics as kin
from ceilnav import motors as mot
from ceilnav.camera import CeilingCamera
from ceilnav.frames import compose_unwrapped, exp_twist
from ceilnav.guidance import Guidance
from ceilnav.routemap import load_paper_map
from ceilnav.sim import FrameClock, KinematicSimulator, Robot, Simulation, SteppedSimulator
from ceilnav.sim.physics import PhysicsSimulator
from ceilnav.sim.sensors import Compass, Gyro

#: Every simulator the package has.
#: The kinematic simulator also with sensors (a gyro stops the body at its samples).
KinematicWithSensors = functools.partial(KinematicSimulator, sensors=(Gyro(), Compass()))
SIMULATORS = [KinematicSimulator, PhysicsSimulator, KinematicWithSensors]

P = RobotParams()
F_IN = mot.input_clock_hz(P)


class CountingCamera:
    """Counts its calls; the image is tiny and carries the call number."""

    def __init__(self):
        self.calls = 0

    def capture(self, pose_world):
        self.calls += 1
        return np.full((2, 2), self.calls, dtype=np.int64)


def make(factory, camera=None, pose=(0.3, -0.2, 0.7), seed=0):
    sim = factory(camera, P, pose, np.random.default_rng(seed))
    assert isinstance(sim, Simulation) and isinstance(sim, Robot)
    return sim


def command_sequence(sim):
    """A mixed sequence of commands; returns all frames taken, with (t_start, t_end) per command."""
    spans, frames = [], []
    rates = kin.heading_wheel_rates(0.4, 0.7, P)
    cmds = [
        lambda: [sim.step_frame(rates)],
        lambda: sim.drive(rates, 0.3),
        lambda: sim.move(kin.move_increments([0.05, -0.02], P)),
        lambda: sim.drive(0.5 * rates, 1.01),
        lambda: sim.move_steps([300, -1200, 17], mot.MotionProfile(accel_m_s2=0.2)),
        lambda: [sim.step_frame([0.0, 0.0, 0.0])],
        lambda: sim.drive(-rates, 0.0),
    ]
    for cmd in cmds:
        t0 = sim.time_s
        got = cmd()
        spans.append((t0, sim.time_s, got))
        frames.extend(got)
    return spans, frames


@pytest.mark.parametrize("factory", SIMULATORS)
def test_frame_k_is_at_k_over_frame_rate_on_the_motor_clock(factory):
    sim = make(factory, CountingCamera())
    _, frames = command_sequence(sim)
    clock = FrameClock(P.frame_rate_hz, F_IN)
    assert [f.index for f in frames] == list(range(1, len(frames) + 1))  # none lost
    for f in frames:
        assert f.time_s == clock.cycle_of(f.index) / F_IN
        assert 0.0 <= f.index / P.frame_rate_hz - f.time_s < 1.0 / F_IN


@pytest.mark.parametrize("factory", SIMULATORS)
def test_frames_in_half_open_command_interval(factory):
    sim = make(factory, CountingCamera())
    spans, _ = command_sequence(sim)
    for t0, t1, got in spans:
        assert all(t0 < f.time_s <= t1 for f in got)
    # a command ending exactly on a frame returns it; the next command starts after it
    sim2 = make(factory)
    f1 = sim2.step_frame([0.0, 0.0, 0.0])
    assert f1.time_s == sim2.time_s
    assert sim2.drive([0.0, 0.0, 0.0], 0.5 / P.frame_rate_hz) == []


@pytest.mark.parametrize("factory", SIMULATORS)
def test_whole_steps_and_frame_fields(factory):
    sim = make(factory, CountingCamera())
    _, frames = command_sequence(sim)
    for f in frames:
        assert f.commanded_steps.dtype == np.int64 and f.commanded_steps.shape == (3,)
        assert set(f.readings) == ({"gyro_rad_s", "gyro_dt_s", "gyro_t_s", "compass_rad"}
                                   if factory is KinematicWithSensors else
                                   {"drive_fault"} if factory is PhysicsSimulator else set())
    before = sim.log.commanded_steps[-1].copy()
    steps = np.array([4000, -2500, 123])
    sim.move_steps(steps)
    np.testing.assert_array_equal(sim.log.commanded_steps[-1] - before, steps)
    sim.move(np.radians([10.0, 0.0, -5.0]))  # 683.3 and -341.65 steps
    np.testing.assert_array_equal(sim.log.commanded_steps[-1] - before, steps + [683, 0, -342])
    with pytest.warns(DeprecationWarning, match="commanded_steps"):
        np.testing.assert_array_equal(frames[-1].encoder_steps, frames[-1].commanded_steps)


@pytest.mark.parametrize("factory", SIMULATORS)
def test_f_max_cap(factory):
    sim = make(factory)
    w = P.max_wheel_rate_rad_s
    with pytest.raises(ValueError, match="exceeds"):
        sim.step_frame([1.01 * w, 0.0, 0.0])
    with pytest.raises(ValueError, match="exceeds"):
        sim.drive([0.0, 0.0, -1.01 * w], 1.0)
    for _ in range(20):
        sim.step_frame([w, -w, 0.5 * w])
    counts = sim.log.commanded_steps
    dt = np.diff(sim.log.time_s)
    assert np.all(np.abs(np.diff(counts, axis=0)) <= P.max_step_rate_hz * dt[:, None] + 1)
    # a point-to-point move never asks more than f_max of any wheel
    sim.move_steps([5000, -5000, 100])
    assert abs(sim.log.commanded_steps[-1, 0] - counts[-1, 0]) == 5000


@pytest.mark.parametrize("factory", SIMULATORS)
def test_capture_false_skips_the_camera_but_not_the_clock(factory):
    cam = CountingCamera()
    sim = make(factory, cam)
    rates = kin.heading_wheel_rates(0.0, 0.7, P)
    assert sim.drive(rates, 2.0, capture=False) == []
    assert sim.move(kin.move_increments([0.1, 0.0], P), capture=False) == []
    assert cam.calls == 0
    n_frames = int(np.sum(sim.log.is_frame))
    assert n_frames >= 14  # the frames happened, unseen
    nxt = sim.step_frame(rates)
    assert nxt.index == n_frames + 1 and cam.calls == 1


@pytest.mark.parametrize("factory", SIMULATORS)
def test_deterministic_for_a_seed(factory):
    runs = []
    for _ in range(2):
        sim = make(factory, CountingCamera(), seed=3)
        _, frames = command_sequence(sim)
        runs.append((sim.log, [f.commanded_steps for f in frames], sim.pose_world))
    (la, fa, pa), (lb, fb, pb) = runs
    np.testing.assert_array_equal(la.pose_world, lb.pose_world)
    np.testing.assert_array_equal(la.time_s, lb.time_s)
    np.testing.assert_array_equal(la.commanded_steps, lb.commanded_steps)
    assert all(np.array_equal(a, b) for a, b in zip(fa, fb, strict=True))
    np.testing.assert_array_equal(pa, pb)


class TruthHidingRobot:
    """Exposes only the :class:`ceilnav.sim.Robot` members of a simulation."""

    def __init__(self, sim):
        self._sim = sim

    @property
    def params(self):
        return self._sim.params

    @property
    def time_s(self):
        return self._sim.time_s

    def step_frame(self, wheel_rates_rad_s):
        return self._sim.step_frame(wheel_rates_rad_s)

    def move(self, delta_wheels_rad, profile=None, *, capture=True):
        return self._sim.move(delta_wheels_rad, profile, capture=capture)


@pytest.mark.parametrize("factory", SIMULATORS)
def test_guidance_completes_a_mission_on_a_robot_without_truth(factory):
    rm = load_paper_map()
    lm = rm.landmark("2")
    sim = make(factory, CeilingCamera(list(rm.landmarks), P), pose=(lm.x_m, lm.y_m, 2.0))
    robot = TruthHidingRobot(sim)
    assert isinstance(robot, Robot) and not isinstance(robot, Simulation)
    assert not hasattr(robot, "pose_world") and not hasattr(robot, "log")
    res = Guidance(rm, robot).run("6")
    assert res.reached and res.visited == ("2", "1", "6")
    end = rm.landmark("6")
    assert math.hypot(sim.pose_world[0] - end.x_m, sim.pose_world[1] - end.y_m) < 0.005
    # the estimate the guidance logged is where the robot truly is
    assert math.hypot(*(res.pose_est_world[:2] - sim.pose_world[:2])) < 0.005


def test_guidance_refuses_an_object_that_is_not_a_robot():
    class NoMove:
        params = P
        time_s = 0.0

        def step_frame(self, rates):
            raise AssertionError("never called")

    with pytest.raises(ValueError, match="move"):
        Guidance(load_paper_map(), NoMove())


class SubstepBody(SteppedSimulator):
    """A body integrated in substeps from the drive's step counts (the physics sandbox's shape).

    Only the body is written here: the drive, the frame clock, the commands and
    the log come from :class:`ceilnav.sim.SteppedSimulator`.
    """

    def __init__(self, camera, params=None, pose_world=(0.0, 0.0, 0.0), rng=None,
                 substep_cycles=37):
        super().__init__(camera, params)
        self._pose = self._start_pose(pose_world)
        self._fwd = kin.forward_matrix(self.params)
        self._sub = substep_cycles
        self._done = 0
        self._start_log()

    def _body_pose(self):
        return self._pose

    def _begin_segment(self, segment):
        self._done = 0
        self._counted = np.zeros(3)

    def _advance_body(self, segment, local_cycle):
        while self._done < local_cycle:
            nxt = min(self._done + self._sub, local_cycle)
            steps = np.array(segment.total_steps if nxt == segment.cycles
                             else segment.steps_after(nxt), dtype=float)
            d = self._fwd @ ((steps - self._counted) / self.params.steps_per_wheel_rad)
            self._pose = compose_unwrapped(self._pose, exp_twist(*d))
            self._counted, self._done = steps, nxt


def test_a_body_only_simulator_reuses_the_drive_and_clock():
    a = make(KinematicSimulator, CountingCamera())
    b = make(SubstepBody, CountingCamera())
    _, fa = command_sequence(a)
    _, fb = command_sequence(b)
    assert [(f.index, f.time_s) for f in fa] == [(f.index, f.time_s) for f in fb]
    assert all(np.array_equal(x.commanded_steps, y.commanded_steps) for x, y in zip(fa, fb,
                                                                                    strict=True))
    # the same pulses through eqs. (3) and (5): the bodies agree to within a step of rim
    step_rim_m = P.wheel_radius_m / P.steps_per_wheel_rad
    assert np.hypot(*(a.pose_world[:2] - b.pose_world[:2])) < 2 * step_rim_m
    test_capture_false_skips_the_camera_but_not_the_clock(SubstepBody)
    test_f_max_cap(SubstepBody)


@pytest.mark.parametrize("factory", [KinematicSimulator, PhysicsSimulator, SteppedSimulator])
def test_every_simulator_refuses_an_rng_that_is_not_a_generator(factory):
    # the check lives in the shared SteppedSimulator, so a new simulator gets it too
    for bad in (7, np.random.RandomState(0), "seed"):
        with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
            if factory is SteppedSimulator:
                factory(None, P, rng=bad)
            else:
                factory(None, P, (0.0, 0.0, 0.0), bad)
