"""Checks of user-supplied values, with messages that name the parameter and its range.

Every function takes the parameter's name first (as the user wrote it:
``"Degradation.gain"``, ``"--seed"``, ``"x_m"``), returns the value converted
(a ``float`` or an ``int``) and raises :class:`ValueError` saying what was
wrong and what was expected. Callers with their own error type (the route
map's ``MapError``, the CLI's usage error) catch ``ValueError`` and re-raise.

>>> finite("gain", 2)
2.0
>>> in_range("Degradation.gain", 1e9, 0.0, 10.0, low_open=True)
Traceback (most recent call last):
...
ValueError: Degradation.gain must be in (0, 10], got 1000000000.0
"""

from __future__ import annotations

import math
import numbers

__all__ = ["finite", "positive", "non_negative", "in_range", "count", "seed", "flag", "rng",
           "study_size", "shown", "SEED_LIMIT"]

#: Seeds are non-negative integers below 2**63 (what every numpy generator and an
#: int64 JSON field hold; ``np.random.default_rng`` itself refuses negatives).
SEED_LIMIT = 2**63


def shown(value, n: int = 60) -> str:
    """``repr(value)`` cut to ``n`` characters, for an error message.

    A long list, a big array or a 400-digit number must not flood the message
    that names it.

    >>> shown(10**100, 12)
    '100000000...'
    """
    if not (isinstance(n, int) and n >= 4):
        raise ValueError(f"n must be an int >= 4, got {n!r}")
    text = repr(value)
    return text if len(text) <= n else text[: n - 3] + "..."


def _fmt(v: float) -> str:
    return f"{v:g}"


def finite(name: str, value) -> float:
    """``value`` as a finite float (bools are refused: ``True`` is not a number)."""
    if isinstance(value, (bool, str, bytes)):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {shown(value)}")
    return v


def in_range(name: str, value, low: float | None = None, high: float | None = None, *,
             low_open: bool = False, high_open: bool = False, unit: str = "") -> float:
    """``value`` as a finite float within ``[low, high]`` (ends open on request, None = none)."""
    v = finite(name, value)
    bad_low = low is not None and (v <= low if low_open else v < low)
    bad_high = high is not None and (v >= high if high_open else v > high)
    if bad_low or bad_high:
        u = f" {unit}" if unit else ""
        if high is None:
            expect = f"{'>' if low_open else '>='} {_fmt(low)}{u}"
        elif low is None:
            expect = f"{'<' if high_open else '<='} {_fmt(high)}{u}"
        else:
            expect = (f"in {'(' if low_open else '['}{_fmt(low)}, {_fmt(high)}"
                      f"{')' if high_open else ']'}{u}")
        raise ValueError(f"{name} must be {expect}, got {shown(value)}")
    return v


def positive(name: str, value, high: float | None = None, *, unit: str = "") -> float:
    """A finite float > 0 (and <= ``high`` if given)."""
    return in_range(name, value, 0.0, high, low_open=True, unit=unit)


def non_negative(name: str, value, high: float | None = None, *, unit: str = "") -> float:
    """A finite float >= 0 (and <= ``high`` if given)."""
    return in_range(name, value, 0.0, high, unit=unit)


def count(name: str, value, low: int = 1, high: int | None = None, *, text: bool = True) -> int:
    """A whole number in ``[low, high]`` (an int, or a str that is exactly one).

    ``text=False`` refuses strings too (a parameter class's field is a number, not
    the text of one as on a command line or in a file).
    """
    expect = f"a whole number >= {low}" if high is None else f"a whole number in [{low}, {high}]"
    if isinstance(value, bool) or (not text and isinstance(value, str)):
        raise ValueError(f"{name} must be {expect}, got {shown(value)}")
    if isinstance(value, numbers.Integral):
        n = int(value)
    else:
        try:
            n = int(str(value).strip()) if isinstance(value, str) else None
        except ValueError:
            n = None
        if n is None:
            raise ValueError(f"{name} must be {expect}, got {shown(value)}")
    if n < low or (high is not None and n > high):
        raise ValueError(f"{name} must be {expect}, got {shown(n)}")
    return n


def seed(name: str, value) -> int:
    """A seed: a whole number in ``[0, 2**63)`` (:data:`SEED_LIMIT`)."""
    try:
        return count(name, value, 0, SEED_LIMIT - 1)
    except ValueError:
        raise ValueError(
            f"{name} must be a non-negative whole number below 2**63, got {shown(value)}"
        ) from None


def rng(name: str, value):
    """A :class:`numpy.random.Generator` (a seed or the legacy ``RandomState`` is refused:
    randomness is passed in explicitly, one generator per stream).
    """
    import numpy as np

    if not isinstance(value, np.random.Generator):
        raise ValueError(f"{name} must be a numpy.random.Generator (np.random.default_rng(seed)),"
                         f" got {shown(value)}")
    return value


def flag(name: str, value) -> bool:
    """``True`` or ``False`` (numpy bools too); anything else is refused."""
    if isinstance(value, bool) or type(value).__name__ == "bool_":
        return bool(value)
    raise ValueError(f"{name} must be True or False, got {shown(value)}")


def study_size(sizes, size: str):
    """The parameters of a study's ``size`` from its ``sizes`` mapping (``"full"``, ``"ci"``, ...).

    Parameters
    ----------
    sizes : Mapping
        The study's sizes by name, each a mapping of its parameters.
    size : str
        The size asked for.

    Raises
    ------
    ValueError
        If ``size`` is not one of ``sizes``' names (the message lists them).

    >>> study_size({"ci": {"n": 2}, "full": {"n": 9}}, "ci")
    {'n': 2}
    >>> study_size({"ci": {}, "full": {}}, "huge")
    Traceback (most recent call last):
    ...
    ValueError: size must be one of ['ci', 'full'], got 'huge'
    """
    if size not in sizes:
        raise ValueError(f"size must be one of {sorted(sizes)}, got {size!r}")
    return sizes[size]
