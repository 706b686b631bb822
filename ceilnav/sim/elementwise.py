"""The few operations the sandbox's models need that Python floats and numpy spell differently.

The wheel models (:mod:`ceilnav.sim.motor`, :mod:`ceilnav.sim.contact`) are
written once, elementwise: every argument is either one robot's value (a
Python float, the pymunk sandbox) or the values of N robots (a numpy array of
shape (N,), :class:`ceilnav.sim.batch.BatchOmni`). Arithmetic, comparisons
and ``abs`` mean the same for both; the helpers here cover the rest (a branch,
a clip, a rounding), taking the float route for a Python float or bool and
the numpy one otherwise. Plain floats keep the
single sandbox fast: numpy costs about half a microsecond per call on arrays
of one robot, Python a few tens of nanoseconds per float operation.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["where", "at_least", "at_most", "clip", "ceil", "rint", "sqrt", "sin", "cos_sin",
           "any_true"]


def where(cond, a, b):
    """``a`` where ``cond`` holds, else ``b`` (a bool, or a bool array with ``np.where``)."""
    if cond is True:
        return a
    if cond is False:
        return b
    return np.where(cond, a, b)


def at_least(x, lo):
    """``x`` where ``x > lo``, else ``lo``: ``where(x > lo, x, lo)`` in one operation.

    ``lo`` must not be zero (the maximum of -0.0 and 0.0 may be either); a nan
    gives ``lo``, as ``where`` does.
    """
    if x.__class__ is float:
        return x if x > lo else lo
    return np.fmax(x, lo)


def at_most(x, hi):
    """``x`` limited to at most ``hi`` (a nan stays nan): ``clip(x, lo, hi)`` of an ``x`` known
    to be at least ``lo``, in one operation (for ``lo = 0``: not -0.0, whose maximum with 0.0
    may be either zero).
    """
    if x.__class__ is float:
        return hi if x > hi else x
    return np.minimum(x, hi)


def clip(x, lo, hi):
    """``x`` limited to ``[lo, hi]`` (``lo <= hi``; the bounds may be arrays too)."""
    if x.__class__ is float:
        return lo if x < lo else (hi if x > hi else x)
    return np.minimum(np.maximum(x, lo), hi)


def ceil(x):
    """The smallest whole number >= ``x`` (a float for a float)."""
    if x.__class__ is float:
        return float(math.ceil(x))
    return np.ceil(x)


def rint(x):
    """``x`` rounded to the nearest whole number, halves to even (a float for a float)."""
    if x.__class__ is float:
        return float(round(x))
    return np.rint(x)


def sqrt(x):
    """The square root of ``x``."""
    if x.__class__ is float:
        return math.sqrt(x)
    return np.sqrt(x)


def sin(angle_rad):
    """The sine of an angle."""
    if angle_rad.__class__ is float:
        return math.sin(angle_rad)
    return np.sin(angle_rad)


def cos_sin(angle_rad):
    """``(cos, sin)`` of an angle."""
    if angle_rad.__class__ is float:
        return math.cos(angle_rad), math.sin(angle_rad)
    return np.cos(angle_rad), np.sin(angle_rad)


def any_true(cond) -> bool:
    """Whether ``cond`` holds for any robot."""
    if cond is True or cond is False:
        return cond
    return bool(cond.any())             # the method: without np.any's dispatch
