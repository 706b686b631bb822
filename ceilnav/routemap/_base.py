"""Errors, constants and small helpers of the route map (see :mod:`ceilnav.routemap`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import validate
from ..landmarks import SYMBOLS

#: Two landmarks closer than this (metres) are rejected as "at the same place".
_MIN_SEPARATION_M = 1e-3
#: Largest |x_m|, |y_m| (metres). One map is one building's ceiling and its legs are
#: a few metres (the open-loop limits of ``RouteMap._check_geometry``); 10 km is past
#: any building and still leaves float64 a resolution of 2e-12 m, so a larger value
#: is a typing error (1e300 made the simulated robot drive for ever).
MAX_COORDINATE_M = 1e4

_LANDMARK_KEYS = ("symbol", "x_m", "y_m", "phi_deg")
_ROUTE_KEYS = ("current", "targets", "next", "theta_g_deg")


class MapError(ValueError):
    """A route map that cannot be used: malformed, inconsistent or incomplete."""


class NoRouteError(MapError):
    """The route map has no row for a (current, target) pair."""


class MapWarning(UserWarning):
    """A route map that can be driven, but whose legs fail often enough to say so (the
    message gives the rate; :class:`ceilnav.routemap.LegLimits`); silenced by the map key
    ``"accept_marginal_legs": true``.
    """


# -- helpers ---------------------------------------------------------------------------
def _json_kind(value) -> str:
    """What a parsed value is, in JSON's words (for messages)."""
    if isinstance(value, dict):
        return "a JSON object"
    if isinstance(value, (list, tuple)):
        return "a JSON array"
    if isinstance(value, str):
        return "a JSON string"
    if isinstance(value, bool):
        return f"JSON {str(value).lower()}"
    if value is None:
        return "JSON null"
    if isinstance(value, (int, float)):
        return f"the JSON number {value!r}"
    return type(value).__name__
def _at(source: str, obj, what: str) -> str:
    line = getattr(obj, "line", None)
    return f"{source}, line {line} ({what})" if line is not None else f"{source} ({what})"


def _number(value, where: str, key: str, limit: float | None = None, unit: str = "") -> float:
    """A finite number from a map file (``|value| <= limit`` if given), else MapError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise MapError(f"{where}: {key!r} must be a number, got {validate.shown(value)}")
    try:
        if limit is None:
            return validate.finite(repr(key), value)
        return validate.in_range(repr(key), value, -limit, limit, unit=unit)
    except ValueError as exc:
        raise MapError(f"{where}: {exc}") from None


def _deg_to_rad(angle_deg: float) -> float:
    """Degrees to radians, reduced modulo 360 first (exactly: ``math.fmod``), so that
    3.6e18 deg is 0 rad, not the rounding error of a huge radian value.
    """
    return math.radians(math.fmod(angle_deg, 360.0))


def _symbol(value, where: str, key: str) -> str:
    if not isinstance(value, str):
        raise MapError(f"{where}: {key!r} must be a landmark symbol (a string), got {value!r}")
    if len(value) != 1 or value not in SYMBOLS:
        raise MapError(
            f"{where}: unknown symbol {value!r} in {key!r}; symbols are one character "
            f"of {SYMBOLS!r}"
        )
    return value


def _deg(angle_rad: float) -> float:
    """Degrees in [0, 360), rounded to 1e-9 so that file values round-trip."""
    d = round(math.degrees(angle_rad) % 360.0, 9)
    return 0.0 if d == 360.0 else d


def _fmt_deg(angle_deg: float) -> str:
    r = round(angle_deg)
    return f"{r:d}" if abs(angle_deg - r) < 1e-6 else f"{angle_deg:.1f}"


def _symbol_order(symbol: str) -> int:
    return SYMBOLS.index(symbol)


@dataclass(frozen=True)
class RouteRow:
    """One row of the paper's Table 2(a).

    Attributes
    ----------
    current : str
        Landmark the robot is under.
    targets : tuple of str
        Target landmarks this row serves.
    next : str
        Neighbouring landmark to drive to.
    theta_g_rad : float
        World motion direction theta_g of eq. (9), in [0, 2 pi).
    line : int or None
        Line of the row in its source file (None if computed).
    """

    current: str
    targets: tuple[str, ...]
    next: str
    theta_g_rad: float
    line: int | None = None

    @property
    def theta_g_deg(self) -> float:
        """theta_g in degrees, [0, 360)."""
        return _deg(self.theta_g_rad)

    def to_dict(self) -> dict:
        """The row as the file format's ``routes`` entry."""
        return {
            "current": self.current,
            "targets": list(self.targets),
            "next": self.next,
            "theta_g_deg": self.theta_g_deg,
        }
