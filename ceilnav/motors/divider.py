"""The frequency divider of the paper's Figure 10, exact, and its free-running rate form.

The package docstring (:mod:`ceilnav.motors`) explains the divider and its
guarantees; :mod:`ceilnav.motors.moves` builds point-to-point moves on it.

References
----------
.. [1] Shih & Ku (2016), section 5.2, Figure 10 and eq. (10).
"""

from __future__ import annotations

import math
import operator

import numpy as np

from ..robot import RobotParams

__all__ = [
    "FrequencyDivider",
    "divider_pulse_train",
    "divider_rising_edges",
    "divider_steps_done",
    "input_clock_hz",
    "RATE_ACCUMULATOR_MODULUS",
    "rate_increment",
    "free_running_divider",
]

RATE_ACCUMULATOR_MODULUS = 1 << 32

_DEFAULT_PARAMS = RobotParams()


def _count(name: str, value) -> int:
    """A non-negative whole number (Python or numpy int, not bool), else ValueError."""
    if isinstance(value, bool):
        raise ValueError(f"{name} must be a whole number >= 0, got {value!r}")
    try:
        v = operator.index(value)
    except TypeError:
        raise ValueError(f"{name} must be a whole number >= 0, got {value!r}") from None
    if v < 0:
        raise ValueError(f"{name} must be a whole number >= 0, got {value!r}")
    return v


def _check_divider(steps, cycles) -> tuple[int, int]:
    s = _count("steps (S)", steps)
    n = _count("cycles (N)", cycles)
    if 2 * s > n:
        raise ValueError(
            f"S = {s} pulses in N = {n} input cycles exceeds f_max: the frequency divider "
            f"(f_in = 2 f_max) can emit at most N // 2 = {n // 2} pulses in N cycles"
        )
    return s, n


def _step_triple(steps) -> tuple[int, int, int]:
    """Signed steps per wheel as 3 Python ints (an integer array of shape (3,)), else ValueError."""
    arr = np.asarray(steps)
    if arr.shape != (3,) or not np.issubdtype(arr.dtype, np.integer):
        raise ValueError(f"steps must be 3 whole numbers (signed steps per wheel), got {steps!r}")
    return tuple(int(v) for v in arr)


def input_clock_hz(params: RobotParams | None = None) -> float:
    """The divider's input clock ``f_in = 2 f_max`` (15744 Hz for the paper's motors).

    References
    ----------
    Shih & Ku (2016), section 5.2.
    """
    p = params or _DEFAULT_PARAMS
    return 2.0 * p.max_step_rate_hz


class FrequencyDivider:
    """The frequency-divider pulse generator of the paper's Figure 10, cycle by cycle.

    States: ``"idle"`` (nothing loaded, output low), ``"run"`` (emitting a
    train) and ``"done"`` (the N cycles are over, output held low). Loading a
    command ``(S, N)`` resets the accumulator to 0 and the output to low;
    each :meth:`tick` is one input clock cycle ``1 / f_in``: the accumulator
    adds ``2 S`` and, if it reaches ``N``, subtracts ``N`` and toggles the
    output. A rising edge is one motor step.

    Attributes
    ----------
    state : str
        ``"idle"``, ``"run"`` or ``"done"``.
    steps, cycles : int
        The loaded command S and N.
    accumulator : int
        The divider's accumulator, in ``[0, N)``.
    level : int
        Output level during the last cycle, 0 or 1.
    cycle : int
        Input cycles elapsed since the command was loaded.
    pulses : int
        Rising edges emitted so far.

    Examples
    --------
    >>> div = FrequencyDivider()
    >>> div.load(3, 10)
    >>> div.run().tolist()
    [0, 1, 1, 0, 1, 1, 0, 0, 1, 0]
    >>> div.pulses, div.state
    (3, 'done')

    References
    ----------
    Shih & Ku (2016), section 5.2 and Figure 10.
    """

    def __init__(self) -> None:
        self.state = "idle"
        self.steps = 0
        self.cycles = 0
        self.accumulator = 0
        self.level = 0
        self.cycle = 0
        self.pulses = 0

    def load(self, steps, cycles) -> None:
        """Load a command: S pulses in N input cycles.

        Raises
        ------
        ValueError
            If S or N is not a whole number >= 0, or ``S > N / 2`` (faster than f_max).
        """
        self.steps, self.cycles = _check_divider(steps, cycles)
        self.accumulator = 0
        self.level = 0
        self.cycle = 0
        self.pulses = 0
        self.state = "run" if self.cycles > 0 else "done"

    def tick(self) -> int:
        """Advance one input clock cycle and return the output level during it."""
        if self.state != "run":
            self.level = 0
            return 0
        self.accumulator += 2 * self.steps
        if self.accumulator >= self.cycles:
            self.accumulator -= self.cycles
            self.level ^= 1
            if self.level:
                self.pulses += 1
        self.cycle += 1
        if self.cycle == self.cycles:
            self.state = "done"
        return self.level

    def run(self) -> np.ndarray:
        """Tick until the loaded train is done; the levels of the remaining cycles (uint8)."""
        out = []
        while self.state == "run":
            out.append(self.tick())
        return np.asarray(out, dtype=np.uint8)


def divider_pulse_train(steps, cycles) -> np.ndarray:
    """Output levels of the frequency divider for S pulses in N cycles, vectorised.

    Equal, cycle for cycle, to :class:`FrequencyDivider`: the number of toggles
    up to and including cycle ``i`` is ``floor(2 S (i + 1) / N)`` and the level
    is its parity.

    Parameters
    ----------
    steps : int
        Number of pulses S, ``0 <= S <= N // 2``.
    cycles : int
        Number of input clock cycles N.

    Returns
    -------
    numpy.ndarray of uint8, shape (N,)
        Output level (0 or 1) during each input cycle.

    Raises
    ------
    ValueError
        If S or N is not a whole number >= 0 or ``S > N / 2`` (faster than f_max).

    References
    ----------
    Shih & Ku (2016), section 5.2 and Figure 10.
    """
    s, n = _check_divider(steps, cycles)
    if n == 0:
        return np.zeros(0, dtype=np.uint8)
    i = np.arange(1, n + 1, dtype=np.int64)
    return ((2 * s * i // n) % 2).astype(np.uint8)


def divider_rising_edges(steps, cycles) -> np.ndarray:
    """Input cycles at which the divider's S rising edges (motor steps) occur.

    Edge ``m = 1..S`` is in cycle ``ceil((2m - 1) N / 2S) - 1``.

    Returns
    -------
    numpy.ndarray of int64, shape (S,)
        Strictly increasing cycle indices in ``[0, N)``.

    References
    ----------
    Shih & Ku (2016), section 5.2 and Figure 10.
    """
    s, n = _check_divider(steps, cycles)
    if s == 0:
        return np.zeros(0, dtype=np.int64)
    m = np.arange(1, s + 1, dtype=np.int64)
    return ((2 * m - 1) * n + 2 * s - 1) // (2 * s) - 1


def divider_steps_done(steps, cycles, n_cycles) -> np.ndarray | int:
    """Rising edges the divider has emitted in its first ``n_cycles`` input cycles.

    Closed form ``floor((2 S n + N) / 2N)`` for ``0 <= n <= N`` (clipped outside),
    so the count is exact in integers: 0 at ``n = 0`` and S at ``n = N``.

    Parameters
    ----------
    steps, cycles : int
        The divider command S, N.
    n_cycles : int or array_like of int
        Elapsed input cycles.

    References
    ----------
    Shih & Ku (2016), section 5.2 and Figure 10.
    """
    s, n = _check_divider(steps, cycles)
    k = np.asarray(n_cycles)
    if not np.issubdtype(k.dtype, np.integer):
        raise ValueError(f"n_cycles must be whole numbers of input cycles, got {n_cycles!r}")
    if n == 0:
        out = np.zeros_like(k, dtype=np.int64)
    else:
        k = np.clip(k.astype(np.int64), 0, n)
        out = (2 * s * k + n) // (2 * n)
    return int(out) if out.ndim == 0 else out




def rate_increment(step_rate_hz: float, f_in_hz: float) -> int:
    """Accumulator increment per input cycle of the free-running divider for a step rate.

    A rate command (eq. 10) runs the divider of Figure 10 free, without a
    fixed N: a phase accumulator of modulus ``M = 2**32`` adds
    ``round(2 |f| / f_in * M)`` per input cycle and toggles the output at each
    overflow, so the pulse rate is ``|f|`` to within ``f_in / 2**33`` (2 uHz);
    at ``|f| = f_max`` it toggles on every cycle.

    Raises
    ------
    ValueError
        If ``|step_rate_hz|`` exceeds ``f_in / 2`` (f_max) or is not finite.

    References
    ----------
    Shih & Ku (2016), section 5.2 and Figure 10.
    """
    if not (math.isfinite(step_rate_hz) and math.isfinite(f_in_hz) and f_in_hz > 0):
        raise ValueError(f"step rate and f_in must be finite, got {step_rate_hz!r}, {f_in_hz!r}")
    inc = round(2.0 * abs(step_rate_hz) / f_in_hz * RATE_ACCUMULATOR_MODULUS)
    if inc > RATE_ACCUMULATOR_MODULUS:
        if inc > RATE_ACCUMULATOR_MODULUS * (1 + 1e-9):
            raise ValueError(
                f"step rate {abs(step_rate_hz):.6g} steps/s exceeds f_max = {f_in_hz / 2:.6g}"
            )
        inc = RATE_ACCUMULATOR_MODULUS
    return int(inc)


def free_running_divider(
    accumulator: int, level: int, increment: int, n_cycles: int
) -> tuple[int, int, int]:
    """Advance the free-running divider by ``n_cycles`` input cycles, in closed form.

    Parameters
    ----------
    accumulator : int
        Accumulator in ``[0, M)``, ``M = RATE_ACCUMULATOR_MODULUS``.
    level : int
        Output level (0 or 1) before the first cycle.
    increment : int
        Per-cycle increment in ``[0, M]`` (:func:`rate_increment`).
    n_cycles : int
        Cycles to advance, >= 0.

    Returns
    -------
    rising_edges : int
        Steps (0 -> 1 transitions) emitted in those cycles.
    accumulator : int
        The new accumulator.
    level : int
        The new output level.

    References
    ----------
    Shih & Ku (2016), section 5.2 and Figure 10.
    """
    m = RATE_ACCUMULATOR_MODULUS
    if not (0 <= accumulator < m and level in (0, 1) and 0 <= increment <= m and n_cycles >= 0):
        raise ValueError(
            "free_running_divider needs 0 <= accumulator < M, level 0/1, 0 <= increment <= M "
            f"and n_cycles >= 0, got {accumulator}, {level}, {increment}, {n_cycles}"
        )
    total = accumulator + n_cycles * increment
    toggles = total // m
    return (toggles + 1 - level) // 2, total - toggles * m, level ^ (toggles & 1)
