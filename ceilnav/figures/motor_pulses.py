"""Figures of the motors: the Figure 10 divider's pulse trains, one relative move's pulses.

Registered figures ``guidance_divider_pulses`` and ``guidance_move_pulses``
(their names are those of the guidance chapter they illustrate; every name is
also importable from :mod:`ceilnav.figures.guidance`).

References
----------
.. [1] Shih & Ku (2016), section 5.2, Figure 10 and eqs. (11)-(13).
"""

from __future__ import annotations

import math
from functools import lru_cache

import matplotlib.pyplot as plt
import numpy as np

from ..kinematics import move_increments
from ..motors import FrequencyDivider, MotionProfile, StepMove, input_clock_hz, plan_move
from ..plotting import WHEEL_COLORS, get_ax
from ..robot import RobotParams
from . import register

__all__ = [
    "DIVIDER_EXAMPLES",
    "EXAMPLE_MOVE_ROBOT_M",
    "EXAMPLE_TRAPEZOID_ACCEL_M_S2",
    "example_moves",
    "plot_divider_train",
    "plot_move_pulse_levels",
    "plot_move_step_rates",
]

#: (S, N) commands of the Figure 10 divider drawn in the pulse-train figure.
DIVIDER_EXAMPLES = ((1, 8), (3, 10), (5, 16), (7, 16), (8, 16))

#: The relative move of the motor figure: a card centre seen at this robot-frame offset (eq. 11).
EXAMPLE_MOVE_ROBOT_M = (0.030, -0.020)

#: Rim acceleration of the trapezoidal profile in the motor figure, m/s^2.
EXAMPLE_TRAPEZOID_ACCEL_M_S2 = 0.5


@lru_cache(maxsize=1)
def example_moves() -> tuple[StepMove, StepMove]:
    """The motor figure's relative move (:data:`EXAMPLE_MOVE_ROBOT_M`), rectangular and trapezoidal.

    References
    ----------
    Shih & Ku (2016), eqs. (11)-(13) and section 5.2.
    """
    params = RobotParams()
    delta = move_increments(np.asarray(EXAMPLE_MOVE_ROBOT_M), params)  # eq. (12)
    rect = plan_move(delta, params, MotionProfile())
    trap = plan_move(delta, params, MotionProfile(accel_m_s2=EXAMPLE_TRAPEZOID_ACCEL_M_S2))
    return rect, trap



def plot_divider_train(steps: int, cycles: int, ax=None, offset: float = 0.0, color="k"):
    """Draw the Figure 10 divider's output for S pulses in N input cycles (one row).

    The levels come from :class:`ceilnav.motors.FrequencyDivider`, ticked
    cycle by cycle; the row's caption is written just right of the axes.

    Returns
    -------
    matplotlib Axes
    """
    ax = get_ax(ax)
    div = FrequencyDivider()
    div.load(steps, cycles)
    levels = div.run()
    x = np.arange(cycles + 1)
    y = np.append(levels, levels[-1] if len(levels) else 0)
    ax.step(x, offset + 0.8 * y, where="post", color=color, lw=1.4)
    # the caption right of the axes, so the x axis ends where the data end
    ax.text(1.01, offset + 0.4, transform=ax.get_yaxis_transform(), s=
            f"S = {steps}, N = {cycles}: {div.pulses} pulse{'s' if div.pulses != 1 else ''}, "
            f"$f_{{out}}$ = {steps / cycles:.3f} $f_{{in}}$", va="center", fontsize=8,
            clip_on=False)
    return ax


def plot_move_pulse_levels(move: StepMove, ax=None, window_s: float = 0.03):
    """The three wheels' step pulses (rising edges) in the first ``window_s`` of a move.

    Returns
    -------
    matplotlib Axes
    """
    ax = get_ax(ax)
    for i in range(3):
        t_ms = move.pulse_times_s(i) * 1e3
        t_ms = t_ms[t_ms < window_s * 1e3]
        ax.eventplot(t_ms, lineoffsets=2 - i, linelengths=0.7, colors=WHEEL_COLORS[i],
                     linewidths=0.8)
        ax.text(window_s * 1e3 * 1.01, 2 - i, f"wheel {i + 1}\n{move.steps[i]:+d} steps",
                fontsize=7, va="center", color=WHEEL_COLORS[i])
    ax.set_yticks([])
    ax.set_xlim(0, window_s * 1e3 * 1.16)
    ax.set_xlabel("time from the move's start [ms]")
    ax.set_title(f"{move.kind}: step pulses in the first {window_s * 1e3:.0f} ms", fontsize=9)
    return ax


def plot_move_step_rates(move: StepMove, ax=None, bin_s: float = 0.01,
                         params: RobotParams | None = None):
    """Step rate of the three wheels over a move (pulses counted in bins of ``bin_s``).

    Returns
    -------
    matplotlib Axes
    """
    p = params or RobotParams()
    ax = get_ax(ax)
    edges = np.linspace(0.0, move.duration_s, max(1, math.ceil(move.duration_s / bin_s)) + 1)
    for i in range(3):
        counts, _ = np.histogram(move.pulse_times_s(i), bins=edges)
        rate = np.sign(move.steps[i]) * counts / np.diff(edges)
        ax.stairs(rate, edges, color=WHEEL_COLORS[i], lw=1.3, label=f"wheel {i + 1}")
    ax.axhline(p.max_step_rate_hz, color="0.5", ls="--", lw=1)
    ax.axhline(-p.max_step_rate_hz, color="0.5", ls="--", lw=1)
    ax.text(0.0, p.max_step_rate_hz * 1.04, f"$f_{{max}}$ = {p.max_step_rate_hz:.0f} steps/s",
            fontsize=7, color="0.4", va="bottom")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("step rate [steps/s]")
    ax.set_ylim(-1.3 * p.max_step_rate_hz, 1.3 * p.max_step_rate_hz)
    ax.set_title(f"{move.kind}: T = {move.duration_s:.3f} s", fontsize=9)
    ax.legend(loc="lower right", fontsize=7, ncol=3)
    return ax



# -- registered figures -----------------------------------------------------------------
@register("guidance_divider_pulses", caption="Frequency-divider pulse trains (Figure 10)")
def fig_divider_pulses():
    """S pulses at 50 % duty in N input cycles, for the (S, N) of DIVIDER_EXAMPLES."""
    fig, ax = plt.subplots(figsize=(9, 4.2))
    for k, (s, n) in enumerate(DIVIDER_EXAMPLES):
        plot_divider_train(s, n, ax=ax, offset=1.2 * (len(DIVIDER_EXAMPLES) - 1 - k))
    n_max = max(n for _, n in DIVIDER_EXAMPLES)
    ax.set_xlim(0, n_max)
    ax.set_xticks(np.arange(0, n_max + 1, 2))
    ax.set_yticks([])
    ax.set_xlabel(f"input clock cycle ($f_{{in}} = 2 f_{{max}}$ = {input_clock_hz():.0f} Hz)")
    ax.set_title("frequency divider (Figure 10): S pulses in N input cycles")
    return fig


@register("guidance_move_pulses",
          caption="Step pulses of one relative move, rectangular vs trapezoidal profile")
def fig_move_pulses():
    """The three wheels' pulses and step rates for the move EXAMPLE_MOVE_ROBOT_M (eqs. 12-13)."""
    rect, trap = example_moves()
    fig, axes = plt.subplots(2, 2, figsize=(12, 6.5), layout="constrained")
    for col, move in enumerate((rect, trap)):
        plot_move_pulse_levels(move, ax=axes[0, col])
        plot_move_step_rates(move, ax=axes[1, col])
    dx, dy = EXAMPLE_MOVE_ROBOT_M
    fig.suptitle(f"relative move ($\\Delta x_r$, $\\Delta y_r$) = ({1e3 * dx:.0f}, "
                 f"{1e3 * dy:.0f}) mm: rectangular (eq. 13) and trapezoidal "
                 f"({EXAMPLE_TRAPEZOID_ACCEL_M_S2:g} m/s$^2$)", fontsize=10)
    return fig


