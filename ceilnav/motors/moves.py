"""Point-to-point moves: the rectangular profile of eq. (13), the trapezoidal option, step plans.

A planned move is a :class:`StepMove`: whole steps per wheel, a whole number of
input clock cycles of the divider (:mod:`ceilnav.motors.divider`) shared by all
three wheels, and the step-count-versus-time function a simulator integrates.
The package docstring (:mod:`ceilnav.motors`) explains the profiles.

References
----------
.. [1] Shih & Ku (2016), section 5.2 and eqs. (12)-(13).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..robot import RobotParams
from .divider import (
    _DEFAULT_PARAMS,
    _count,
    _step_triple,
    divider_steps_done,
    input_clock_hz,
)

__all__ = [
    "MotionProfile",
    "StepMove",
    "quantise_wheel_angles",
    "plan_move",
    "plan_steps",
    "constant_rate_move",
]


@dataclass(frozen=True)
class MotionProfile:
    """Velocity profile of a point-to-point move, eq. (13).

    The speed and acceleration are those of the fastest wheel's rim, which in
    eq. (13) moves at V; the other wheels scale with their step counts, so all
    three finish together.

    Parameters
    ----------
    speed_m_s : float or None
        Cruise rim speed V of the fastest wheel. ``None`` means the paper's
        ``RobotParams.max_linear_speed_m_s`` (10.24 cm/s, f_max on that wheel).
    accel_m_s2 : float or None
        Rim acceleration of the fastest wheel. ``None`` (the paper) is the
        rectangular profile: full speed from the first cycle. A finite value
        gives a trapezoidal profile (a triangle when the move is too short to
        reach V).

    Raises
    ------
    ValueError
        If a given speed or acceleration is not a finite number > 0.

    References
    ----------
    Shih & Ku (2016), eq. (13) and section 5.2.
    """

    speed_m_s: float | None = None
    accel_m_s2: float | None = None

    def __post_init__(self) -> None:
        for name in ("speed_m_s", "accel_m_s2"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ValueError(
                    f"MotionProfile.{name} must be a number > 0 or None, got {value!r}"
                )
            if not (math.isfinite(value) and value > 0):
                raise ValueError(
                    f"MotionProfile.{name} must be a finite number > 0, got {value!r}"
                )
            object.__setattr__(self, name, float(value))

    @property
    def kind(self) -> str:
        """``"rectangular"`` or ``"trapezoidal"``."""
        return "rectangular" if self.accel_m_s2 is None else "trapezoidal"

    def speed_for(self, params: RobotParams | None = None) -> float:
        """The cruise rim speed for a robot, checked against f_max.

        Raises
        ------
        ValueError
            If the speed would drive a wheel faster than f_max.
        """
        p = params or _DEFAULT_PARAMS
        v_max = p.max_linear_speed_m_s
        v = v_max if self.speed_m_s is None else self.speed_m_s
        if v > v_max * (1.0 + 1e-12):
            raise ValueError(
                f"speed_m_s = {v} m/s would drive the fastest wheel above f_max = "
                f"{p.max_step_rate_hz} steps/s; at most {v_max:.6g} m/s is possible"
            )
        return min(v, v_max)


@dataclass(frozen=True)
class StepMove:
    """A planned motion segment: whole steps per wheel in a whole number of input cycles.

    All three wheels start at cycle 0 and finish at cycle N. Between, wheel i
    has emitted ``floor(|S_i| u + 1/2)`` steps (in the direction of ``sign S_i``)
    where ``u`` is the common progress, ``n / N`` for the rectangular profile.

    Parameters
    ----------
    steps : tuple of 3 int
        Signed step counts S_i of the three wheels.
    cycles : int
        Duration N in input clock cycles (``f_in = 2 f_max``).
    f_in_hz : float
        Input clock frequency.
    ramp_s : float
        Duration of the acceleration (and of the deceleration) phase; 0 for
        the rectangular profile, at most half the duration.

    Raises
    ------
    ValueError
        For malformed numbers, or a move that would exceed f_max on some wheel.

    References
    ----------
    Shih & Ku (2016), eq. (13), section 5.2 and Figure 10.
    """

    steps: tuple[int, int, int]
    cycles: int
    f_in_hz: float
    ramp_s: float = 0.0

    def __post_init__(self) -> None:
        try:
            raw = tuple(self.steps)
        except TypeError:
            raise ValueError(
                f"StepMove.steps must be 3 whole numbers, got {self.steps!r}"
            ) from None
        if len(raw) != 3:
            raise ValueError(f"StepMove.steps must be 3 whole numbers, got {self.steps!r}")
        steps = []
        for i, s in enumerate(raw):
            if isinstance(s, bool):
                raise ValueError(f"StepMove.steps[{i}] must be a whole number, got {s!r}")
            try:
                steps.append(operator.index(s))
            except TypeError:
                raise ValueError(f"StepMove.steps[{i}] must be a whole number, got {s!r}") from None
        object.__setattr__(self, "steps", tuple(steps))
        n = _count("StepMove.cycles", self.cycles)
        object.__setattr__(self, "cycles", n)
        if not (math.isfinite(self.f_in_hz) and self.f_in_hz > 0):
            raise ValueError(f"StepMove.f_in_hz must be a finite frequency > 0, got {self.f_in_hz}")
        object.__setattr__(self, "f_in_hz", float(self.f_in_hz))
        if not (math.isfinite(self.ramp_s) and 0.0 <= self.ramp_s <= self.duration_s / 2 + 1e-15):
            raise ValueError(
                f"StepMove.ramp_s must be in [0, duration/2 = {self.duration_s / 2}], "
                f"got {self.ramp_s}"
            )
        object.__setattr__(self, "ramp_s", min(float(self.ramp_s), self.duration_s / 2))
        s_max = max(abs(s) for s in steps)
        if 2 * s_max > n:
            raise ValueError(
                f"{s_max} steps in {n} input cycles exceeds f_max (at most {n // 2} steps)"
            )
        if self.ramp_s > 0 and s_max > 0:
            peak_hz = s_max / (self.duration_s - self.ramp_s)
            if peak_hz > self.f_in_hz / 2 * (1 + 1e-9):
                raise ValueError(
                    f"trapezoidal move peaks at {peak_hz:.6g} steps/s, above f_max = "
                    f"{self.f_in_hz / 2:.6g} steps/s"
                )

    # -- timing --------------------------------------------------------------------
    @property
    def duration_s(self) -> float:
        """Duration T = N / f_in."""
        return self.cycles / self.f_in_hz

    @property
    def kind(self) -> str:
        """``"rectangular"`` (ramp 0) or ``"trapezoidal"``."""
        return "rectangular" if self.ramp_s == 0.0 else "trapezoidal"

    @property
    def peak_step_rate_hz(self) -> np.ndarray:
        """Peak step rate of each wheel, steps/s (at most f_max = f_in / 2)."""
        if self.cycles == 0:
            return np.zeros(3)
        return np.abs(np.asarray(self.steps, dtype=float)) / (self.duration_s - self.ramp_s)

    def progress(self, t_s) -> np.ndarray | float:
        """Common normalised progress u(t) in [0, 1] (0 before the start, 1 after the end).

        Rectangular: ``u = t / T``. Trapezoidal with ramp ``a`` and peak rate
        ``w = 1 / (T - a)``: ``w t^2 / 2a`` on the ramp up, ``w (t - a/2)`` at
        cruise, ``1 - w (T - t)^2 / 2a`` on the ramp down.
        """
        t = np.asarray(t_s, dtype=float)
        big_t = self.duration_s
        if big_t == 0.0:
            u = np.ones_like(t)
        elif self.ramp_s == 0.0:
            u = np.clip(t / big_t, 0.0, 1.0)
        else:
            a = self.ramp_s
            w = 1.0 / (big_t - a)
            tc = np.clip(t, 0.0, big_t)
            u = np.where(
                tc < a,
                w * tc**2 / (2 * a),
                np.where(tc <= big_t - a, w * (tc - a / 2), 1.0 - w * (big_t - tc) ** 2 / (2 * a)),
            )
            u = np.clip(u, 0.0, 1.0)
        return float(u) if u.ndim == 0 else u

    def _time_at_progress(self, u) -> np.ndarray:
        """Inverse of :meth:`progress` on [0, 1] (trapezoidal and rectangular)."""
        u = np.asarray(u, dtype=float)
        big_t = self.duration_s
        if self.ramp_s == 0.0:
            return u * big_t
        a = self.ramp_s
        w = 1.0 / (big_t - a)
        u_a = w * a / 2
        return np.where(
            u < u_a,
            np.sqrt(np.maximum(2 * a * u / w, 0.0)),
            np.where(
                u <= 1.0 - u_a,
                u / w + a / 2,
                big_t - np.sqrt(np.maximum(2 * a * (1.0 - u) / w, 0.0)),
            ),
        )

    @cached_property
    def _toggle_cycles(self) -> tuple[np.ndarray, ...]:
        """Per wheel, the input cycle of each of its 2|S_i| output toggles."""
        out = []
        for s in self.steps:
            s = abs(s)
            if self.ramp_s == 0.0:
                k = np.arange(1, 2 * s + 1, dtype=np.int64)
                # toggle k in the first cycle i with 2 S (i + 1) >= k N
                c = (k * self.cycles + 2 * s - 1) // (2 * s) - 1 if s else k
            else:
                k = np.arange(1, 2 * s + 1, dtype=float)
                t = self._time_at_progress(k / (2 * s)) if s else k
                c = np.ceil(t * self.f_in_hz - 1e-9).astype(np.int64) - 1
                c = np.clip(c, 0, self.cycles - 1)
                # at most one toggle per cycle (f_max), robust to rounding at the peak rate
                idx = np.arange(c.size, dtype=np.int64)
                c = np.maximum.accumulate(c - idx) + idx
                if c.size and c[-1] > self.cycles - 1:
                    raise ValueError("trapezoidal pulse train does not fit its cycles")
            out.append(np.asarray(c, dtype=np.int64))
        return tuple(out)

    def rising_edge_cycles(self, wheel: int) -> np.ndarray:
        """Input cycles of wheel ``wheel``'s steps (rising edges), shape (|S_i|,)."""
        return self._toggle_cycles[self._wheel(wheel)][0::2]

    def pulse_times_s(self, wheel: int) -> np.ndarray:
        """Times (s from the move's start) of wheel ``wheel``'s steps, rising edges."""
        return self.rising_edge_cycles(wheel) / self.f_in_hz

    def pulse_train(self, wheel: int) -> np.ndarray:
        """Output level of wheel ``wheel``'s pulse line in each input cycle, uint8 (N,).

        For the rectangular profile this equals :func:`divider_pulse_train`.
        """
        toggles = self._toggle_cycles[self._wheel(wheel)]
        count = np.zeros(self.cycles + 1, dtype=np.int64)
        np.add.at(count, toggles, 1)
        return (np.cumsum(count[:-1]) % 2).astype(np.uint8)

    def steps_after_cycles(self, n_cycles) -> np.ndarray:
        """Signed steps emitted by each wheel in the first ``n_cycles`` cycles.

        Parameters
        ----------
        n_cycles : int or array_like of int
            Elapsed input cycles (clipped to [0, N]).

        Returns
        -------
        numpy.ndarray of int64, shape (3,) or (M, 3)
            Exact: 0 at 0 and ``steps`` at N.
        """
        k = np.asarray(n_cycles)
        if not np.issubdtype(k.dtype, np.integer):
            raise ValueError(f"n_cycles must be whole numbers of input cycles, got {n_cycles!r}")
        k = np.clip(k.astype(np.int64), 0, self.cycles)
        cols = []
        for i, s in enumerate(self.steps):
            if self.ramp_s == 0.0:
                done = divider_steps_done(abs(s), self.cycles, k)
            else:
                done = np.searchsorted(self.rising_edge_cycles(i), k, side="left")
            cols.append(np.sign(s) * np.asarray(done, dtype=np.int64))
        return np.stack(cols, axis=-1)

    def steps_at(self, t_s) -> np.ndarray:
        """Signed steps emitted by each wheel strictly before time ``t_s`` (s from the start)."""
        t = np.asarray(t_s, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ValueError(f"t_s must be finite, got {t_s!r}")
        return self.steps_after_cycles(np.ceil(t * self.f_in_hz - 1e-9).astype(np.int64))

    def wheel_increments_rad(self, params: RobotParams | None = None) -> np.ndarray:
        """The move's wheel angle increments, ``steps / steps_per_wheel_rad``."""
        p = params or _DEFAULT_PARAMS
        return np.asarray(self.steps, dtype=float) / p.steps_per_wheel_rad

    @staticmethod
    def _wheel(wheel) -> int:
        if isinstance(wheel, bool) or not isinstance(wheel, (int, np.integer)) or not (
            0 <= wheel < 3
        ):
            raise ValueError(f"wheel must be 0, 1 or 2, got {wheel!r}")
        return int(wheel)


def quantise_wheel_angles(delta_wheels_rad, params: RobotParams | None = None) -> np.ndarray:
    """Wheel angle increments rounded to whole motor steps (68.33 steps per wheel degree).

    Parameters
    ----------
    delta_wheels_rad : array_like, shape (3,)
        Wheel increments of eq. (12), rad.

    Returns
    -------
    numpy.ndarray of int64, shape (3,)
        Signed step counts, each within half a step of the request.

    References
    ----------
    Shih & Ku (2016), eq. (12) and section 5.2.
    """
    p = params or _DEFAULT_PARAMS
    d = np.asarray(delta_wheels_rad, dtype=float)
    if d.shape != (3,) or not np.all(np.isfinite(d)):
        raise ValueError(
            f"delta_wheels_rad must be 3 finite angles in rad, got {delta_wheels_rad!r}"
        )
    return np.floor(d * p.steps_per_wheel_rad + 0.5).astype(np.int64)


def plan_steps(
    steps, params: RobotParams | None = None, profile: MotionProfile | None = None
) -> StepMove:
    """Plan a point-to-point move of whole steps per wheel, eq. (13).

    The fastest wheel's rim covers ``D = R max|S_i| / steps_per_wheel_rad`` at
    the profile's speed V; the duration ``T = D / V`` (plus the ramp time
    ``V / A`` for a trapezoid, or ``2 sqrt(D / A)`` for a triangle when
    ``D < V^2 / A``) is rounded up to whole input cycles ``N``, never fewer
    than ``2 max|S_i|`` (f_max). Every wheel then emits its S_i pulses in the
    same N cycles.

    Parameters
    ----------
    steps : array_like of 3 int
        Signed steps per wheel.
    params : RobotParams, optional
        Robot; the paper's by default.
    profile : MotionProfile, optional
        Rectangular at the paper's V by default.

    Returns
    -------
    StepMove

    Raises
    ------
    ValueError
        For steps that are not 3 whole numbers, or a profile faster than f_max.

    References
    ----------
    Shih & Ku (2016), eq. (13) and section 5.2.
    """
    p = params or _DEFAULT_PARAMS
    prof = profile or MotionProfile()
    if not isinstance(prof, MotionProfile):
        raise ValueError(f"profile must be a MotionProfile, got {profile!r}")
    s = _step_triple(steps)
    f_in = input_clock_hz(p)
    s_max = max(abs(v) for v in s)
    v = prof.speed_for(p)
    if s_max == 0:
        return StepMove(s, 0, f_in, 0.0)
    dist_m = p.wheel_radius_m * s_max / p.steps_per_wheel_rad
    if prof.accel_m_s2 is None:
        big_t, ramp = dist_m / v, 0.0
    else:
        acc = prof.accel_m_s2
        if dist_m >= v * v / acc:
            ramp = v / acc
            big_t = dist_m / v + ramp
        else:
            ramp = math.sqrt(dist_m / acc)
            big_t = 2.0 * ramp
    n = max(int(math.ceil(big_t * f_in - 1e-9)), 2 * s_max)
    if ramp > 0.0:
        ramp = min(ramp, n / f_in / 2)
    return StepMove(s, n, f_in, ramp)


def plan_move(
    delta_wheels_rad, params: RobotParams | None = None, profile: MotionProfile | None = None
) -> StepMove:
    """Plan the point-to-point move of eqs. (12)-(13) from wheel angle increments.

    The increments (e.g. :func:`ceilnav.kinematics.move_increments` of the
    landmark-centre offset, eq. 12) are rounded to whole steps
    (:func:`quantise_wheel_angles`) and timed by :func:`plan_steps`.

    References
    ----------
    Shih & Ku (2016), eqs. (12)-(13) and section 5.2.
    """
    return plan_steps(quantise_wheel_angles(delta_wheels_rad, params), params, profile)


def constant_rate_move(steps, cycles, params: RobotParams | None = None) -> StepMove:
    """A rectangular segment of given steps in given input cycles (a rate command, eq. 10).

    Raises
    ------
    ValueError
        If a wheel would need more than ``cycles // 2`` steps (above f_max).

    References
    ----------
    Shih & Ku (2016), eq. (10) and section 5.2.
    """
    return StepMove(_step_triple(steps), cycles, input_clock_hz(params), 0.0)


