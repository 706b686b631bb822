"""Kinematic (no-slip) simulator of the robot, its stepper motors and its camera.

The simulator is driven the way the paper's FPGA drives the robot: wheel
commands become whole motor step pulses (:mod:`ceilnav.motors`, section 5.2),
the pulses turn the wheels by ``1 / steps_per_wheel_rad`` rad each, and the
body moves by eqs. (3) and (5). The camera runs free at
``params.frame_rate_hz`` (7 frames/s): frame k is taken at time ``k / 7`` s,
``k = 1, 2, ...``, snapped to the motor's input clock, and it is the only thing
a guidance loop gets to see.

Interface
---------
:class:`RobotSimulator` is the interface (a :class:`typing.Protocol`) that this
kinematic simulator and the later physics sandbox both implement, so guidance
code runs unchanged on either:

- ``step_frame(wheel_rates_rad_s)`` -- hold constant wheel rates (eq. 10) until
  the next camera frame and return it: the basic guidance tick;
- ``drive(wheel_rates_rad_s, duration_s)`` -- constant rates for a duration;
- ``move(delta_wheels_rad, profile)`` / ``move_steps(steps, profile)`` -- a
  point-to-point relative move, eqs. (12)-(13), rectangular or trapezoidal;
- ``time_s``, ``encoder_steps`` (what the motor controller knows),
  ``pose_world`` (ground truth, for evaluation only) and ``log``.

Commands return the :class:`Frame` objects captured while they ran (frames
with times in ``(t_start, t_end]``); each image is 1.15 MB, so long commands
whose frames are not needed should pass ``capture=False`` (the camera is then
not called at all, and the frame clock runs on).

Integration
-----------
Every command is a segment of whole input cycles in which each wheel emits
whole step pulses (a :class:`ceilnav.motors.StepMove` for a point-to-point
move; the free-running dividers below for a rate command), with one progress
curve ``u(t)`` shared by the three wheels. The body twist over the segment is
therefore constant in direction, and the pose is the exact SE(2) arc
``pose(u) = pose_0 (+) exp(u xi)`` with ``xi = eq3(steps / steps_per_wheel_rad)``,
evaluated analytically at the frame times inside the segment: no loop over
pulses, tens of microseconds per frame. Encoder counts are the exact pulse
counts of the dividers at each instant; the pose follows the smooth
constant-rate arc, which the stair-stepped wheels never leave by more than one
step (13 um of rim); at the end of every segment both are exact.

Rate commands (``step_frame``, ``drive``) run the dividers free: a 32-bit
phase accumulator per wheel (:func:`ceilnav.motors.rate_increment`,
:func:`ceilnav.motors.free_running_divider`) keeps its phase from one command
to the next, so over any sequence of rate commands the pulse count follows the
integral of the commanded step rate to within one step, and a wheel held at
f_max toggles on every input cycle whatever the frame boundaries. A
point-to-point move loads the dividers afresh (the paper's S pulses in N
cycles, starting and ending low).

References
----------
.. [1] Shih & Ku (2016), eqs. (3), (5), (10), (12)-(13), sections 5.1-5.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Protocol, runtime_checkable

import numpy as np

from .frames import as_pose, wrap_angle
from .kinematics import forward_matrix
from .motors import (
    MotionProfile,
    StepMove,
    free_running_divider,
    input_clock_hz,
    plan_move,
    plan_steps,
    rate_increment,
)
from .robot import RobotParams

__all__ = [
    "Frame",
    "SimLog",
    "RobotSimulator",
    "KinematicSimulator",
    "integrate_constant_twist",
    "pose_after_wheel_increments",
]


def _exp_se2(a: float, b: float, c: float) -> tuple[float, float, float]:
    """Displacement (in the start frame) after unit time at constant body twist (a, b, c)."""
    if abs(c) < 1e-6:
        c2 = c * c
        sc = 1.0 - c2 / 6.0  # sin(c)/c
        cc = c / 2.0 - c * c2 / 24.0  # (1 - cos c)/c
    else:
        sc = math.sin(c) / c
        h = math.sin(0.5 * c)
        cc = 2.0 * h * h / c  # (1 - cos c)/c without cancellation
    return a * sc - b * cc, a * cc + b * sc, c


def _compose(pose: tuple[float, float, float], d: tuple[float, float, float]):
    """``pose (+) d`` in plain floats, theta not wrapped (cf. :func:`ceilnav.frames.compose_poses`).

    The per-frame hot path: no validation or numpy, and theta keeps its turns
    for the unwrapped log.
    """
    x, y, th = pose
    ct, st = math.cos(th), math.sin(th)
    return (x + ct * d[0] - st * d[1], y + st * d[0] + ct * d[1], th + d[2])


def integrate_constant_twist(pose_world, v_robot, duration_s: float) -> np.ndarray:
    """Exact world pose after moving at a constant robot-frame velocity, eqs. (3)/(5).

    Integrates eq. (5), ``d/dt (x, y, theta) = Rot(theta) (xdot_r, ydot_r) ,
    thetadot`` with the robot-frame velocity held constant: a circular arc
    (a straight line when ``thetadot = 0``).

    Parameters
    ----------
    pose_world : array_like, shape (3,)
        Start pose (x, y, theta).
    v_robot : array_like, shape (3,)
        Robot-frame velocity (xdot_r, ydot_r, thetadot), e.g. eq. (3) of the wheel rates.
    duration_s : float
        Time to integrate over.

    Returns
    -------
    numpy.ndarray, shape (3,)
        End pose; theta is not wrapped (it accumulates turns).

    References
    ----------
    Shih & Ku (2016), eqs. (3) and (5).
    """
    p = as_pose(pose_world)
    v = np.asarray(v_robot, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"v_robot must be 3 finite velocities (m/s, m/s, rad/s), got {v_robot!r}")
    if not (math.isfinite(duration_s) and duration_s >= 0):
        raise ValueError(f"duration_s must be a finite time >= 0, got {duration_s!r}")
    d = _exp_se2(*(float(c) * duration_s for c in v))
    return np.array(_compose(tuple(float(c) for c in p), d))


def pose_after_wheel_increments(pose_world, delta_wheels_rad, params=None) -> np.ndarray:
    """World pose after turning the wheels by given angles at constant, proportional rates.

    ``integrate_constant_twist(pose_world, eq3(delta_wheels_rad), 1)``.

    References
    ----------
    Shih & Ku (2016), eqs. (3) and (5).
    """
    d = np.asarray(delta_wheels_rad, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise ValueError(
            f"delta_wheels_rad must be 3 finite angles (rad), got {delta_wheels_rad!r}"
        )
    return integrate_constant_twist(pose_world, forward_matrix(params) @ d, 1.0)


@dataclass(frozen=True)
class Frame:
    """One camera frame as guidance receives it.

    Attributes
    ----------
    index : int
        Frame number k (1, 2, ...); frame k is taken at about ``k / frame_rate_hz``.
    time_s : float
        Simulated time of the capture (on the motor's input clock).
    image : numpy.ndarray or None
        The camera's image (``camera.capture(pose_world)``), None without a camera.
    encoder_steps : numpy.ndarray of int64, shape (3,)
        The motor controller's step counts at the capture.
    """

    index: int
    time_s: float
    image: np.ndarray | None
    encoder_steps: np.ndarray


@dataclass(frozen=True)
class SimLog:
    """A simulated run as arrays, one row per logged instant.

    Rows are logged at the start, at every camera frame and at the end of every
    command, in time order.

    Attributes
    ----------
    time_s : numpy.ndarray, shape (n,)
    pose_world : numpy.ndarray, shape (n, 3)
        Ground-truth pose (x, y, theta); theta unwrapped (continuous).
    encoder_steps : numpy.ndarray of int64, shape (n, 3)
    frame_index : numpy.ndarray of int64, shape (n,)
        Camera frame number of the row, -1 for rows that are not frames.
    """

    time_s: np.ndarray
    pose_world: np.ndarray
    encoder_steps: np.ndarray
    frame_index: np.ndarray

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    @property
    def is_frame(self) -> np.ndarray:
        """Boolean mask of the rows that are camera frames."""
        return self.frame_index >= 0

    def path_length_m(self) -> float:
        """Length of the logged path (sum of straight chords between rows), metres.

        Rows are at least one camera period apart while moving, so for the
        gentle arcs of guidance the chord sum is the path length to well below a
        millimetre.
        """
        if len(self) < 2:
            return 0.0
        return float(np.sum(np.hypot(*np.diff(self.pose_world[:, :2], axis=0).T)))


@runtime_checkable
class RobotSimulator(Protocol):
    """What guidance may use of a simulated robot (kinematic or physical).

    Guidance sees the world only through the :class:`Frame` objects these
    commands return; ``pose_world`` and ``log`` are ground truth for
    evaluation. All commands are quantised to whole motor steps and capped at
    f_max.
    """

    @property
    def params(self) -> RobotParams:
        """The robot and camera parameters."""
        ...

    @property
    def time_s(self) -> float:
        """Simulated time since power-up, s."""
        ...

    @property
    def pose_world(self) -> np.ndarray:
        """Ground-truth pose (x, y, theta), for evaluation only."""
        ...

    @property
    def encoder_steps(self) -> np.ndarray:
        """Signed step pulses sent to each motor since power-up, int64 (3,)."""
        ...

    @property
    def log(self) -> SimLog:
        """The run so far as arrays."""
        ...

    def step_frame(self, wheel_rates_rad_s) -> Frame:
        """Hold wheel rates (rad/s) until the next camera frame; return that frame."""
        ...

    def drive(self, wheel_rates_rad_s, duration_s: float, *, capture: bool = True) -> list[Frame]:
        """Hold wheel rates for a duration; return the frames taken meanwhile."""
        ...

    def move(
        self, delta_wheels_rad, profile: MotionProfile | None = None, *, capture: bool = True
    ) -> list[Frame]:
        """Point-to-point move of the wheels by given angles (eqs. 12-13)."""
        ...

    def move_steps(
        self, steps, profile: MotionProfile | None = None, *, capture: bool = True
    ) -> list[Frame]:
        """Point-to-point move by whole steps per wheel (eq. 13)."""
        ...


class KinematicSimulator:
    """No-slip simulator: step pulses through eqs. (3) and (5), camera at 7 frames/s.

    Implements :class:`RobotSimulator`.

    Parameters
    ----------
    camera : object with ``capture(pose_world) -> image``, or None
        The camera, e.g. :class:`ceilnav.camera.CeilingCamera`; None gives
        frames without images (for tests and studies that need no vision).
    params : RobotParams, optional
        Robot and camera; the paper's by default.
    pose_world : array_like, shape (3,)
        Ground-truth start pose (x, y, theta).
    profile : MotionProfile, optional
        Default profile of :meth:`move` (the paper's rectangular one at V).

    Examples
    --------
    >>> sim = KinematicSimulator(None)
    >>> frame = sim.step_frame([1.0, 1.0, 1.0])  # spin in place for one frame
    >>> frame.index, round(frame.time_s, 3)
    (1, 0.143)

    References
    ----------
    Shih & Ku (2016), eqs. (3), (5), (10), (12)-(13), sections 5.1-5.2.
    """

    def __init__(
        self,
        camera,
        params: RobotParams | None = None,
        pose_world=(0.0, 0.0, 0.0),
        profile: MotionProfile | None = None,
    ) -> None:
        if camera is not None and not callable(getattr(camera, "capture", None)):
            raise ValueError(
                f"camera must have a capture(pose_world) method (or be None), got {camera!r}"
            )
        if params is not None and not isinstance(params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {params!r}")
        if profile is not None and not isinstance(profile, MotionProfile):
            raise ValueError(f"profile must be a MotionProfile, got {profile!r}")
        self._camera = camera
        self._params = params or RobotParams()
        self._profile = profile or MotionProfile()
        self._profile.speed_for(self._params)  # reject a profile above f_max now
        p = self._params
        self._f_in = input_clock_hz(p)
        ratio = Fraction(self._f_in) / Fraction(p.frame_rate_hz)
        self._frame_num, self._frame_den = ratio.numerator, ratio.denominator
        self._steps_per_rad = p.steps_per_wheel_rad
        self._max_rate = p.max_wheel_rate_rad_s
        self._fwd = tuple(tuple(float(v) for v in row) for row in forward_matrix(p))
        self._pose = tuple(float(v) for v in as_pose(pose_world))
        self._cycle = 0
        self._steps = [0, 0, 0]
        self._acc = [0, 0, 0]  # free-running (rate) dividers: accumulators and levels
        self._level = [0, 0, 0]
        self._next_frame = 1
        self._log_rows: list[tuple] = []
        self._log_cache: SimLog | None = None
        self._record(-1)

    # -- state ---------------------------------------------------------------------
    @property
    def params(self) -> RobotParams:
        """The robot and camera parameters."""
        return self._params

    @property
    def camera(self):
        """The camera object (or None)."""
        return self._camera

    @property
    def time_s(self) -> float:
        """Simulated time, ``cycles / f_in``."""
        return self._cycle / self._f_in

    @property
    def cycle(self) -> int:
        """Simulated time in motor input clock cycles (``f_in = 2 f_max``)."""
        return self._cycle

    @property
    def pose_world(self) -> np.ndarray:
        """Ground-truth pose (x, y, theta wrapped to [-pi, pi)); for evaluation only."""
        x, y, th = self._pose
        return np.array([x, y, wrap_angle(th)])

    @property
    def encoder_steps(self) -> np.ndarray:
        """Signed step pulses sent to each motor since the start, int64 (3,)."""
        return np.array(self._steps, dtype=np.int64)

    @property
    def next_frame_time_s(self) -> float:
        """Time of the next camera frame."""
        return self._frame_cycle(self._next_frame) / self._f_in

    @property
    def log(self) -> SimLog:
        """The run so far as arrays (see :class:`SimLog`)."""
        if self._log_cache is None or len(self._log_cache) != len(self._log_rows):
            rows = self._log_rows
            self._log_cache = SimLog(
                time_s=np.array([r[0] for r in rows], dtype=float) / self._f_in,
                pose_world=np.array([r[1] for r in rows], dtype=float).reshape(-1, 3),
                encoder_steps=np.array([r[2] for r in rows], dtype=np.int64).reshape(-1, 3),
                frame_index=np.array([r[3] for r in rows], dtype=np.int64),
            )
        return self._log_cache

    # -- commands ------------------------------------------------------------------
    def step_frame(self, wheel_rates_rad_s) -> Frame:
        """Hold wheel rates until the next camera frame and return that frame.

        The rates (e.g. eq. 10) are turned into step pulses by the free-running
        frequency dividers, whose phase carries over from command to command.

        Parameters
        ----------
        wheel_rates_rad_s : array_like, shape (3,)
            Wheel rates, each within ``+-params.max_wheel_rate_rad_s`` (f_max).

        Returns
        -------
        Frame

        Raises
        ------
        ValueError
            For malformed rates or a rate above f_max.

        References
        ----------
        Shih & Ku (2016), eqs. (3), (5), (10) and section 5.2.
        """
        rates = self._check_rates(wheel_rates_rad_s)
        n = self._frame_cycle(self._next_frame) - self._cycle
        frames = self._run_rates(rates, n, capture=True)
        return frames[-1]

    def drive(self, wheel_rates_rad_s, duration_s: float, *, capture: bool = True) -> list[Frame]:
        """Hold wheel rates for ``duration_s`` (rounded to input cycles).

        Parameters
        ----------
        wheel_rates_rad_s : array_like, shape (3,)
            Wheel rates (rad/s), within f_max.
        duration_s : float
            Time to drive, >= 0.
        capture : bool
            Render the frames taken meanwhile; if False the camera is not
            called and no frames are returned (the frame clock still runs).

        Returns
        -------
        list of Frame
            The frames with times in ``(t_start, t_end]``.

        References
        ----------
        Shih & Ku (2016), eqs. (3), (5), (10) and section 5.2.
        """
        rates = self._check_rates(wheel_rates_rad_s)
        if (
            isinstance(duration_s, bool)
            or not isinstance(duration_s, (int, float, np.number))
            or not (math.isfinite(duration_s) and duration_s >= 0)
        ):
            raise ValueError(f"duration_s must be a finite time >= 0 in s, got {duration_s!r}")
        n = int(round(float(duration_s) * self._f_in))
        return self._run_rates(rates, n, capture)

    def move(
        self, delta_wheels_rad, profile: MotionProfile | None = None, *, capture: bool = True
    ) -> list[Frame]:
        """Point-to-point move: turn the wheels by given angles, eqs. (12)-(13).

        The angles are rounded to whole steps and timed by
        :func:`ceilnav.motors.plan_move` (all wheels finish together).

        Parameters
        ----------
        delta_wheels_rad : array_like, shape (3,)
            Wheel increments, e.g. ``kinematics.move_increments(delta_robot)`` (eq. 12).
        profile : MotionProfile, optional
            This simulator's default profile if omitted.
        capture : bool
            As in :meth:`drive`.

        Returns
        -------
        list of Frame

        References
        ----------
        Shih & Ku (2016), eqs. (12)-(13) and section 5.2.
        """
        return self._run(plan_move(delta_wheels_rad, self._params, self._prof(profile)), capture)

    def move_steps(
        self, steps, profile: MotionProfile | None = None, *, capture: bool = True
    ) -> list[Frame]:
        """Point-to-point move by whole signed steps per wheel, eq. (13).

        References
        ----------
        Shih & Ku (2016), eq. (13) and section 5.2.
        """
        return self._run(plan_steps(steps, self._params, self._prof(profile)), capture)

    def run_move(self, move: StepMove, *, capture: bool = True) -> list[Frame]:
        """Execute an already planned :class:`ceilnav.motors.StepMove`.

        Raises
        ------
        ValueError
            If the move's input clock is not this robot's ``2 f_max``.
        """
        if not isinstance(move, StepMove):
            raise ValueError(f"move must be a StepMove, got {move!r}")
        if move.f_in_hz != self._f_in:
            raise ValueError(
                f"move is clocked at {move.f_in_hz} Hz, this robot's divider at {self._f_in} Hz"
            )
        return self._run(move, capture)

    # -- internals -----------------------------------------------------------------
    def _prof(self, profile) -> MotionProfile:
        if profile is None:
            return self._profile
        if not isinstance(profile, MotionProfile):
            raise ValueError(f"profile must be a MotionProfile, got {profile!r}")
        return profile

    def _frame_cycle(self, k: int) -> int:
        return k * self._frame_num // self._frame_den

    def _check_rates(self, wheel_rates_rad_s) -> tuple[float, float, float]:
        r = np.asarray(wheel_rates_rad_s, dtype=float)
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise ValueError(
                "wheel_rates_rad_s must be 3 finite wheel rates in rad/s, "
                f"got {wheel_rates_rad_s!r}"
            )
        limit = self._max_rate * (1.0 + 1e-9)
        for i, v in enumerate(r):
            if abs(v) > limit:
                raise ValueError(
                    f"wheel {i + 1} rate {v:.6g} rad/s exceeds the motors' limit "
                    f"{self._max_rate:.6g} rad/s (f_max = {self._params.max_step_rate_hz} steps/s)"
                )
        return float(r[0]), float(r[1]), float(r[2])

    def _record(self, frame_index: int) -> None:
        self._log_rows.append((self._cycle, self._pose, tuple(self._steps), frame_index))

    def _rate_segment(self, rates, n: int):
        """Constant rates for n cycles on the free-running dividers; returns the frames."""
        incs, signs = [], []
        for rate in rates:
            incs.append(rate_increment(rate * self._steps_per_rad, self._f_in))
            signs.append(1 if rate >= 0 else -1)
        acc0, lvl0 = list(self._acc), list(self._level)

        def count(local: int) -> list[int]:
            return [
                signs[i] * free_running_divider(acc0[i], lvl0[i], incs[i], local)[0]
                for i in range(3)
            ]

        total = []
        for i in range(3):
            rise, self._acc[i], self._level[i] = free_running_divider(
                acc0[i], lvl0[i], incs[i], n
            )
            total.append(signs[i] * rise)
        return total, count

    def _run_rates(self, rates, n: int, capture: bool) -> list[Frame]:
        total, count = self._rate_segment(rates, n)
        return self._advance(n, total, lambda local: local / n, count, capture)

    def _run(self, move: StepMove, capture: bool) -> list[Frame]:
        """Execute a point-to-point move: the dividers are loaded afresh and end low."""
        n = move.cycles
        if n == 0:
            return []
        self._acc, self._level = [0, 0, 0], [0, 0, 0]
        if move.ramp_s == 0.0:

            def progress(local: int) -> float:
                return local / n

            def count(local: int) -> list[int]:  # the divider's closed-form count
                return [
                    (1 if s > 0 else -1) * ((2 * abs(s) * local + n) // (2 * n))
                    for s in move.steps
                ]
        else:

            def progress(local: int) -> float:
                return float(move.progress(local / self._f_in))

            def count(local: int) -> list[int]:
                return [int(v) for v in move.steps_after_cycles(local)]

        return self._advance(n, list(move.steps), progress, count, capture)

    def _advance(self, n: int, total_steps, progress, count, capture: bool) -> list[Frame]:
        """Advance n cycles along the exact arc of the segment's twist (eqs. 3, 5)."""
        start = self._cycle
        end = start + n
        pose0 = self._pose
        steps0 = list(self._steps)
        dth = [s / self._steps_per_rad for s in total_steps]
        f = self._fwd
        xi = tuple(f[j][0] * dth[0] + f[j][1] * dth[1] + f[j][2] * dth[2] for j in range(3))
        frames: list[Frame] = []
        while (fc := self._frame_cycle(self._next_frame)) <= end:
            local = fc - start
            u = progress(local)
            self._pose = _compose(pose0, _exp_se2(u * xi[0], u * xi[1], u * xi[2]))
            done = count(local)
            self._steps = [steps0[i] + done[i] for i in range(3)]
            self._cycle = fc
            k = self._next_frame
            self._next_frame += 1
            self._record(k)
            if capture:
                pose = np.array([self._pose[0], self._pose[1], wrap_angle(self._pose[2])])
                image = None if self._camera is None else self._camera.capture(pose)
                frames.append(Frame(k, fc / self._f_in, image, self.encoder_steps))
        if n:
            self._pose = _compose(pose0, _exp_se2(*xi))
        self._steps = [steps0[i] + total_steps[i] for i in range(3)]
        self._cycle = end
        if self._log_rows[-1][0] != end:
            self._record(-1)
        return frames
