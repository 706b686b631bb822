"""Stepper pulse generation and point-to-point velocity profiles (section 5.2).

Each of the robot's three BLDC servo motors is under pulse-type position
control: one input pulse turns the motor by 1/100 revolution, so one wheel
revolution is 100 x 246 = 24600 steps (68.33 steps per wheel degree) and the
pulse rate may not exceed f_max = 7872 steps/s. The paper drives the pulses
with a *frequency divider* clocked at ``f_in = 2 f_max`` (its Figure 10): a
train of exactly S pulses of 50 % duty cycle in N input clock cycles, so the
output frequency is ``f_out = S / N * f_in``.

This module models that divider exactly, as a per-cycle state machine
(:class:`FrequencyDivider`) and in closed form (:func:`divider_pulse_train`,
:func:`divider_rising_edges`, :func:`divider_steps_done`), and builds on it the
rectangular velocity profile of a point-to-point move, eq. (13), with a
trapezoidal profile as an option (:class:`MotionProfile`, :func:`plan_move`).
A planned move is a :class:`StepMove`: whole steps per wheel, a whole number of
input clock cycles shared by all three wheels (so they start and finish
together), and the step-count-versus-time function a simulator integrates.

The divider (Figure 10)
-----------------------
An accumulator adds ``2 S`` on every input clock; when it reaches ``N`` it
subtracts ``N`` and toggles the output. In N cycles the accumulator overflows
exactly ``2 S`` times and returns to zero, so the output makes exactly S
rising edges, ends low in the last cycle (consecutive trains concatenate
without losing an edge), and every high or low half lasts ``floor(N / 2S)`` or
``ceil(N / 2S)`` cycles: 50 % duty to within one input cycle, the best whole
cycles allow. ``S = N / 2`` toggles on every cycle, which is f_max; ``S > N/2``
would need more than one toggle per cycle and is rejected.

Trapezoidal profile
-------------------
All three wheels follow one normalised progress curve ``u(t)`` from 0 to 1,
scaled by their step counts, so the body twist keeps its direction and the
robot traces the same path as with the rectangular profile, only with
different timing. The toggles of wheel i are where ``2 S_i u(t)`` crosses an
integer (for the rectangular profile, ``u = t / T``, this is the divider
above, cycle for cycle). The speed and acceleration are those of the fastest
wheel's rim, as in eq. (13), where the fastest wheel's rim moves at V.

References
----------
.. [1] Shih & Ku (2016), section 5.2, Figure 10 and eqs. (12)-(13).

Modules: :mod:`ceilnav.motors.divider` (the divider, exact and free-running)
and :mod:`ceilnav.motors.moves` (profiles and planned moves); every name is
importable from ``ceilnav.motors``.
"""

from .divider import (
    RATE_ACCUMULATOR_MODULUS,
    FrequencyDivider,
    divider_pulse_train,
    divider_rising_edges,
    divider_steps_done,
    free_running_divider,
    input_clock_hz,
    rate_increment,
)
from .moves import (
    MotionProfile,
    StepMove,
    constant_rate_move,
    plan_move,
    plan_steps,
    quantise_wheel_angles,
)

__all__ = [
    "FrequencyDivider",
    "divider_pulse_train",
    "divider_rising_edges",
    "divider_steps_done",
    "input_clock_hz",
    "MotionProfile",
    "StepMove",
    "quantise_wheel_angles",
    "plan_move",
    "plan_steps",
    "constant_rate_move",
    "RATE_ACCUMULATOR_MODULUS",
    "rate_increment",
    "free_running_divider",
]

