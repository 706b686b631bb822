"""The stepper drive and the frame clock: the part every simulator shares.

The paper's FPGA turns wheel commands into whole motor step pulses
(section 5.2) and its camera runs free at 7 frames/s (section 5.1). Both are
the same whatever body the pulses drive, so they live here once:

:class:`StepperDrive`
    Wheel-rate commands (eq. 10) and point-to-point moves (eqs. 12-13, a
    :class:`ceilnav.motors.StepMove`) become :class:`DriveSegment` objects:
    whole input cycles of the motor clock ``f_in = 2 f_max`` in which every
    wheel emits whole step pulses, with the exact cumulative count after any
    cycle (``steps_after``) and the smooth progress curve ``u`` shared by the
    three wheels (``progress``). Rate commands run 32-bit phase-accumulator
    dividers (:func:`ceilnav.motors.rate_increment`,
    :func:`ceilnav.motors.free_running_divider`) that keep their phase from one
    command to the next, so over any sequence of rate commands the pulse count
    follows the integral of the commanded step rate to within one step, and a
    wheel held at f_max toggles on every input cycle. A point-to-point move
    loads the dividers afresh (the paper's S pulses in N cycles, starting and
    ending low). Rates above f_max are refused.
:class:`FrameClock`
    Frame k (k = 1, 2, ...) at ``floor(k f_in / frame_rate)`` input cycles,
    i.e. ``k / frame_rate`` snapped to the motor clock; a segment ending at
    cycle ``e`` owns the frames with cycles in ``(start, e]``.
:class:`SteppedSimulator`
    The commands of :class:`ceilnav.sim.Simulation` (``step_frame``,
    ``drive``, ``move``, ``move_steps``, ``run_move``), the camera, the
    ground-truth log, built on the two parts above. A simulator subclasses it
    and integrates only the body: ``_begin_segment(segment)`` and
    ``_advance_body(segment, local_cycle)`` (move the body to ``local_cycle``
    cycles into the segment, reading ``segment.steps_after`` or
    ``segment.progress``); the kinematic simulator does it in closed form, a
    physics simulator by substeps.

References
----------
.. [1] Shih & Ku (2016), eqs. (10), (12)-(13), sections 5.1-5.2.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from ..frames import as_pose, wrap_angle
from ..motors import (
    MotionProfile,
    StepMove,
    free_running_divider,
    input_clock_hz,
    plan_move,
    plan_steps,
    rate_increment,
)
from ..robot import RobotParams
from .base import _NO_READINGS, Frame, SimLog
from .sensors import Compass, CompassSampler, Gyro, GyroSampler, check_sensors

__all__ = ["DriveSegment", "StepperDrive", "FrameClock", "SteppedSimulator"]


@dataclass(frozen=True, eq=False)
class DriveSegment:
    """Whole input cycles of the motor clock with known step pulses per wheel.

    Attributes
    ----------
    start_cycle : int
        Motor-clock cycle at which the segment starts.
    cycles : int
        Its length in input cycles.
    start_steps : tuple of int
        Cumulative commanded steps at the start.
    total_steps : tuple of int
        Signed steps each wheel makes over the segment.
    progress : callable
        ``progress(local_cycle) -> u`` in [0, 1], the shared progress of the
        three wheels (a constant-rate ramp, or the move's trapezoid).
    steps_after : callable
        ``steps_after(local_cycle) -> [s1, s2, s3]``: exact signed pulses
        emitted in the first ``local_cycle`` cycles.
    """

    start_cycle: int
    cycles: int
    start_steps: tuple[int, int, int]
    total_steps: tuple[int, int, int]
    progress: Callable[[int], float]
    steps_after: Callable[[int], list[int]]

    @property
    def end_cycle(self) -> int:
        """Cycle at which the segment ends."""
        return self.start_cycle + self.cycles


class StepperDrive:
    """The FPGA's frequency dividers: commands in, whole step pulses out (section 5.2).

    Parameters
    ----------
    params : RobotParams
        ``max_step_rate_hz`` (f_max, which sets ``f_in = 2 f_max``) and
        ``steps_per_wheel_rad``.

    References
    ----------
    Shih & Ku (2016), eqs. (10), (12)-(13) and section 5.2.
    """

    def __init__(self, params: RobotParams) -> None:
        if not isinstance(params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {params!r}")
        self.params = params
        self.f_in_hz = input_clock_hz(params)
        self._steps_per_rad = params.steps_per_wheel_rad
        self._max_rate = params.max_wheel_rate_rad_s
        self.cycle = 0
        self.steps = (0, 0, 0)
        self._acc = [0, 0, 0]  # free-running (rate) dividers: accumulators and levels
        self._level = [0, 0, 0]

    def check_rates(self, wheel_rates_rad_s) -> tuple[float, float, float]:
        """Validate wheel rates (rad/s): three finite numbers within f_max.

        Raises
        ------
        ValueError
            For malformed rates or a rate above ``params.max_wheel_rate_rad_s``.
        """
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
                    f"{self._max_rate:.6g} rad/s (f_max = {self.params.max_step_rate_hz} steps/s)"
                )
        return float(r[0]), float(r[1]), float(r[2])

    def rate_segment(self, wheel_rates_rad_s, n_cycles: int) -> DriveSegment:
        """Hold wheel rates for ``n_cycles`` on the free-running dividers (eq. 10).

        The dividers' phase advances to the end of the segment now; the drive's
        position (:attr:`cycle`, :attr:`steps`) advances through :meth:`advance`.

        References
        ----------
        Shih & Ku (2016), eq. (10).
        """
        rates = self.check_rates(wheel_rates_rad_s)
        n = int(n_cycles)
        incs, signs = [], []
        for rate in rates:
            incs.append(rate_increment(rate * self._steps_per_rad, self.f_in_hz))
            signs.append(1 if rate >= 0 else -1)
        acc0, lvl0 = list(self._acc), list(self._level)

        def count(local: int) -> list[int]:
            return [
                signs[i] * free_running_divider(acc0[i], lvl0[i], incs[i], local)[0]
                for i in range(3)
            ]

        total = []
        for i in range(3):
            rise, self._acc[i], self._level[i] = free_running_divider(acc0[i], lvl0[i], incs[i], n)
            total.append(signs[i] * rise)
        return DriveSegment(self.cycle, n, self.steps, tuple(total),
                            lambda local: local / n, count)

    def move_segment(self, move: StepMove) -> DriveSegment:
        """A planned point-to-point move (eq. 13); the dividers are loaded afresh and end low.

        Raises
        ------
        ValueError
            If ``move`` is not a StepMove on this drive's input clock.

        References
        ----------
        Shih & Ku (2016), eq. (13).
        """
        if not isinstance(move, StepMove):
            raise ValueError(f"move must be a StepMove, got {move!r}")
        if move.f_in_hz != self.f_in_hz:
            raise ValueError(
                f"move is clocked at {move.f_in_hz} Hz, this robot's divider at {self.f_in_hz} Hz"
            )
        n = move.cycles
        if n:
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
            f_in = self.f_in_hz

            def progress(local: int) -> float:
                return float(move.progress(local / f_in))

            def count(local: int) -> list[int]:
                return [int(v) for v in move.steps_after_cycles(local)]

        return DriveSegment(self.cycle, n, self.steps, tuple(int(s) for s in move.steps),
                            progress, count)

    def plan(self, delta_wheels_rad, profile: MotionProfile) -> StepMove:
        """Whole-step plan of a relative move by wheel angles (eqs. 12-13).

        References
        ----------
        Shih & Ku (2016), eqs. (12) and (13).
        """
        return plan_move(delta_wheels_rad, self.params, profile)

    def plan_steps(self, steps, profile: MotionProfile) -> StepMove:
        """Plan of a relative move by whole signed steps (eq. 13).

        References
        ----------
        Shih & Ku (2016), eq. (13).
        """
        return plan_steps(steps, self.params, profile)

    def advance(self, segment: DriveSegment, local_cycle: int) -> None:
        """Set the drive's clock and step counts to ``local_cycle`` cycles into ``segment``."""
        if local_cycle == segment.cycles:
            done = segment.total_steps
        else:
            done = segment.steps_after(local_cycle)
        s0 = segment.start_steps
        self.steps = (s0[0] + done[0], s0[1] + done[1], s0[2] + done[2])
        self.cycle = segment.start_cycle + local_cycle


class FrameClock:
    """The free-running camera: frame k at ``k / frame_rate_hz`` on the motor clock.

    Parameters
    ----------
    frame_rate_hz : float
        Camera frame rate (the paper's 7 frames/s).
    f_in_hz : float
        The motor's input clock.
    """

    def __init__(self, frame_rate_hz: float, f_in_hz: float) -> None:
        ratio = Fraction(f_in_hz) / Fraction(frame_rate_hz)
        self._num, self._den = ratio.numerator, ratio.denominator
        self.next_index = 1

    def cycle_of(self, k: int) -> int:
        """Input cycle of frame k: ``floor(k f_in / frame_rate)``."""
        return k * self._num // self._den

    @property
    def next_cycle(self) -> int:
        """Input cycle of the next frame to be taken."""
        return self.cycle_of(self.next_index)

    def take_until(self, end_cycle: int) -> list[tuple[int, int]]:
        """The frames ``(k, cycle)`` not yet taken with cycles ``<= end_cycle``; takes them."""
        out = []
        while (fc := self.cycle_of(self.next_index)) <= end_cycle:
            out.append((self.next_index, fc))
            self.next_index += 1
        return out


class SteppedSimulator:
    """Commands, camera and truth log over a :class:`StepperDrive` and a :class:`FrameClock`.

    Implements :class:`ceilnav.sim.Simulation` except for the body: a
    subclass provides ``_begin_segment(segment)``, ``_advance_body(segment,
    local_cycle)`` and ``_body_pose()`` (the unwrapped true pose, floats).

    Parameters
    ----------
    camera : object with ``capture(pose_world) -> image``, or None
        None gives frames without images.
    params : RobotParams, optional
        The paper's by default.
    profile : MotionProfile, optional
        Default profile of :meth:`move` (the paper's rectangular one at V).
    sensors : sequence of Gyro / Compass, optional
        Sensor models (:mod:`ceilnav.sim.sensors`) whose readings fill every
        frame's ``readings``; none by default.
    rng : numpy.random.Generator, optional
        The run's simulator stream; the sensors' noise is drawn from it
        (required when ``sensors`` are given).

    Notes
    -----
    With a gyro, the body is advanced to every gyro sample instant (on the
    motor clock) and the sampler is given the true heading there, so the
    samples integrate the true rate; a subclass needs nothing for that
    beyond ``_advance_body`` accepting any increasing ``local_cycle``.
    """

    def __init__(self, camera, params: RobotParams | None = None,
                 profile: MotionProfile | None = None, *, sensors=None,
                 rng: np.random.Generator | None = None) -> None:
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator or None, got {rng!r}")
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
        self._drive = StepperDrive(self._params)
        self._clock = FrameClock(self._params.frame_rate_hz, self._drive.f_in_hz)
        self._log_rows: list[tuple] = []
        self._log_cache: SimLog | None = None
        self._gyro: GyroSampler | None = None
        self._compass: CompassSampler | None = None
        items = check_sensors(sensors)
        if items and not isinstance(rng, np.random.Generator):
            raise ValueError("sensors draw their noise from the run's rng: pass "
                             f"rng=numpy.random.Generator, got {rng!r}")
        for model in items:
            if isinstance(model, Gyro):
                self._gyro = model.sampler(rng, self._drive.f_in_hz)
            elif isinstance(model, Compass):
                self._compass = model.sampler(rng)
        self.sensors = items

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
        return self._drive.cycle / self._drive.f_in_hz

    @property
    def cycle(self) -> int:
        """Simulated time in motor input clock cycles (``f_in = 2 f_max``)."""
        return self._drive.cycle

    @property
    def commanded_steps(self) -> np.ndarray:
        """Signed step pulses sent to each motor since the start, int64 (3,)."""
        return np.array(self._drive.steps, dtype=np.int64)

    @property
    def encoder_steps(self) -> np.ndarray:
        """Deprecated alias of :attr:`commanded_steps`, kept for one release."""
        warnings.warn("encoder_steps is deprecated: use commanded_steps",
                      DeprecationWarning, stacklevel=2)
        return self.commanded_steps

    @property
    def next_frame_time_s(self) -> float:
        """Time of the next camera frame."""
        return self._clock.next_cycle / self._drive.f_in_hz

    @property
    def pose_world(self) -> np.ndarray:
        """Ground-truth pose (x, y, theta wrapped to [-pi, pi)); for scoring only."""
        x, y, th = self._body_pose()
        return np.array([x, y, wrap_angle(th)])

    @property
    def log(self) -> SimLog:
        """The run so far as arrays (see :class:`ceilnav.sim.SimLog`)."""
        if self._log_cache is None or len(self._log_cache) != len(self._log_rows):
            rows = self._log_rows
            self._log_cache = SimLog(
                time_s=np.array([r[0] for r in rows], dtype=float) / self._drive.f_in_hz,
                pose_world=np.array([r[1] for r in rows], dtype=float).reshape(-1, 3),
                commanded_steps=np.array([r[2] for r in rows], dtype=np.int64).reshape(-1, 3),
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
        n = self._clock.next_cycle - self._drive.cycle
        return self._run(self._drive.rate_segment(wheel_rates_rad_s, n), True)[-1]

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
        self._drive.check_rates(wheel_rates_rad_s)
        if (
            isinstance(duration_s, bool)
            or not isinstance(duration_s, (int, float, np.number))
            or not (math.isfinite(duration_s) and duration_s >= 0)
        ):
            raise ValueError(f"duration_s must be a finite time >= 0 in s, got {duration_s!r}")
        n = int(round(float(duration_s) * self._drive.f_in_hz))
        return self._run(self._drive.rate_segment(wheel_rates_rad_s, n), capture)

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
        return self.run_move(self._drive.plan(delta_wheels_rad, self._prof(profile)),
                             capture=capture)

    def move_steps(
        self, steps, profile: MotionProfile | None = None, *, capture: bool = True
    ) -> list[Frame]:
        """Point-to-point move by whole signed steps per wheel, eq. (13).

        References
        ----------
        Shih & Ku (2016), eq. (13) and section 5.2.
        """
        return self.run_move(self._drive.plan_steps(steps, self._prof(profile)), capture=capture)

    def run_move(self, move: StepMove, *, capture: bool = True) -> list[Frame]:
        """Execute an already planned :class:`ceilnav.motors.StepMove`.

        Raises
        ------
        ValueError
            If ``move`` is not a StepMove or its input clock is not this robot's ``2 f_max``.
        """
        segment = self._drive.move_segment(move)
        if segment.cycles == 0:
            return []
        return self._run(segment, capture)

    # -- hooks for the body ----------------------------------------------------------
    def _begin_segment(self, segment: DriveSegment) -> None:  # pragma: no cover - abstract
        raise TypeError(f"{type(self).__name__} must implement _begin_segment")

    def _advance_body(self, segment: DriveSegment, local_cycle: int) -> None:  # pragma: no cover
        raise TypeError(f"{type(self).__name__} must implement _advance_body")

    def _body_pose(self) -> tuple[float, float, float]:  # pragma: no cover - abstract
        raise TypeError(f"{type(self).__name__} must implement _body_pose")

    def _frame_readings(self) -> Mapping[str, np.ndarray]:
        """Sensor readings for the frame being taken (none without sensors)."""
        if self._gyro is None and self._compass is None:
            return _NO_READINGS
        out: dict[str, np.ndarray] = {}
        if self._gyro is not None:
            out.update(self._gyro.flush())
        if self._compass is not None:
            out.update(self._compass.read(self._body_pose()))
        return out

    def _sample_gyro(self, segment: DriveSegment, upto_cycle: int) -> None:
        """Advance the body to every gyro sample instant up to ``upto_cycle`` and sample it."""
        g = self._gyro
        if g is None:
            return
        cycles = g.cycles_until(upto_cycle)
        headings = []
        for c in cycles:
            self._advance_body(segment, c - segment.start_cycle)
            headings.append(self._body_pose()[2])
        g.sample_many(cycles, headings)

    # -- internals -------------------------------------------------------------------
    def _prof(self, profile) -> MotionProfile:
        if profile is None:
            return self._profile
        if not isinstance(profile, MotionProfile):
            raise ValueError(f"profile must be a MotionProfile, got {profile!r}")
        return profile

    def _record(self, frame_index: int) -> None:
        self._log_rows.append((self._drive.cycle, self._body_pose(), self._drive.steps,
                               frame_index))

    def _start_log(self) -> None:
        """Log the start row (call once the body's start pose is set)."""
        if self._gyro is not None:
            self._gyro.start(self._body_pose()[2])
        self._record(-1)

    def _run(self, segment: DriveSegment, capture: bool) -> list[Frame]:
        """Advance through a segment, taking the frames inside it (cycles in (start, end])."""
        self._begin_segment(segment)
        start, end = segment.start_cycle, segment.end_cycle
        frames: list[Frame] = []
        f_in = self._drive.f_in_hz
        for k, fc in self._clock.take_until(end):
            local = fc - start
            self._sample_gyro(segment, fc)
            self._advance_body(segment, local)
            self._drive.advance(segment, local)
            self._record(k)
            if capture:
                image = None if self._camera is None else self._camera.capture(self.pose_world)
                frames.append(Frame(k, fc / f_in, image, self.commanded_steps,
                                    self._frame_readings()))
        if segment.cycles:
            self._sample_gyro(segment, end)
            self._advance_body(segment, segment.cycles)
        self._drive.advance(segment, segment.cycles)
        if self._log_rows[-1][0] != end:
            self._record(-1)
        return frames

    @staticmethod
    def _start_pose(pose_world) -> tuple[float, float, float]:
        x, y, th = (float(v) for v in as_pose(pose_world))
        return x, y, th
