"""The analytic open-loop model: lateral miss, quantisation, the longest leg a heading allows.

See :mod:`ceilnav.openloop` for the derivation.

References
----------
.. [1] Shih & Ku (2016), sections 2, 4.1-4.2 (eqs. 9-10) and 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from ..kinematics import forward_matrix
from ..landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from ..motors import input_clock_hz
from ..robot import RobotParams
from ..validate import non_negative, positive

__all__ = [
    "step_rim_m",
    "quantisation_bound_m",
    "lateral_miss_m",
    "endpoint_miss_m",
    "miss_bound_m",
    "card_radius_m",
    "allowable_miss_m",
    "max_leg_length_m",
    "max_heading_error_rad",
    "min_leg_length_m",
]

_DEFAULT_PARAMS = RobotParams()


# -- argument checks ---------------------------------------------------------------------
def _params(params) -> RobotParams:
    if params is None:
        return _DEFAULT_PARAMS
    if not isinstance(params, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {params!r}")
    return params


def _lengths(name: str, value, allow_zero: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a length in metres (or an array of them), "
                         f"got {value!r}") from None
    ok = np.isfinite(arr) & ((arr >= 0) if allow_zero else (arr > 0))
    if not np.all(ok):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite lengths {bound} in metres, got {value!r}")
    return arr


def _heading_errors(value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"heading_error_rad must be an angle in rad, got {value!r}") from None
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) >= math.pi / 2):
        raise ValueError(
            "heading_error_rad must be finite with |heading error| < pi/2 rad (90 deg); "
            f"got {value!r}"
        )
    return arr


def _card_radius(card_radius) -> float:
    """``card_radius`` checked, or :func:`card_radius_m` of all default cards if None."""
    if card_radius is None:
        return card_radius_m()
    return non_negative("card_radius", card_radius, unit="m")


def _scalar(arr: np.ndarray):
    return float(arr) if arr.ndim == 0 else arr


def _speed(params: RobotParams, speed_m_s) -> float:
    """``speed_m_s`` checked against the paper's V (f_max on the busiest wheel); V if None."""
    v_max = params.max_linear_speed_m_s
    if speed_m_s is None:
        return v_max
    return min(positive("speed_m_s", speed_m_s, v_max * (1 + 1e-12), unit="m/s"), v_max)


# -- the analytic model ----------------------------------------------------------------
def step_rim_m(params: RobotParams | None = None) -> float:
    """Rim travel of one motor step, ``R / steps_per_wheel_rad`` (13.0 um for the paper's robot).

    References
    ----------
    Shih & Ku (2016), section 5.2 (24600 steps per wheel revolution, R = 5.093 cm).
    """
    p = _params(params)
    return p.wheel_radius_m / p.steps_per_wheel_rad


def quantisation_bound_m(leg_m, params: RobotParams | None = None, speed_m_s=None):
    """Bound on the position error that whole motor steps add to an eq. (10) leg.

    Each free-running divider's step count stays within one step of the
    integral of its commanded rate, so the wheel angles are within
    ``1 / steps_per_wheel_rad`` of the ideal ones at every instant. Through
    eq. (3) that moves the robot by at most ``sum_i |F_xy[:, i]| / spr`` (the
    translation rows of the forward matrix; 26 um) and turns it by at most
    ``eps = R / (W spr)`` (eq. (10)'s rates sum to zero, so the three step
    errors are all that turn the robot; 57 urad), which over the leg carries
    the robot sideways by at most ``L eps``. The leg's duration is rounded to
    whole input cycles of ``f_in = 2 f_max``, which adds ``V / f_in``.

    Parameters
    ----------
    leg_m : float or array_like
        Leg length L, metres (>= 0).
    params : RobotParams, optional
        The paper's robot by default.
    speed_m_s : float, optional
        Travel speed; the paper's V by default.

    Returns
    -------
    float or numpy.ndarray
        ``q0 + L eps`` in metres.

    Raises
    ------
    ValueError
        For a negative or non-finite length or a speed outside (0, V].

    References
    ----------
    Shih & Ku (2016), eqs. (3), (10) and section 5.2.
    """
    p = _params(params)
    length = _lengths("leg_m", leg_m, allow_zero=True)
    v = _speed(p, speed_m_s)
    spr = p.steps_per_wheel_rad
    fwd = forward_matrix(p)
    q0 = float(np.sum(np.hypot(fwd[0], fwd[1]))) / spr + v / input_clock_hz(p)
    eps = p.wheel_radius_m / (p.body_radius_m * spr)
    return _scalar(q0 + length * eps)


def lateral_miss_m(leg_m, heading_error_rad):
    """Perpendicular distance by which a leg driven with a heading error passes its landmark.

    The robot travels along ``theta_g - delta`` instead of ``theta_g`` (eq. 10
    evaluated at the wrong heading), so after a leg of length L the target is
    ``L |sin(delta)|`` off its straight path. Broadcasts over both arguments.

    Raises
    ------
    ValueError
        For a leg length that is not finite and > 0, or ``|delta| >= pi/2``.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), section 4.1.
    """
    length = _lengths("leg_m", leg_m)
    delta = _heading_errors(heading_error_rad)
    return _scalar(length * np.abs(np.sin(delta)))


def endpoint_miss_m(leg_m, heading_error_rad):
    """Distance from the target after driving a leg's nominal duration L/V, ``2 L |sin(delta/2)|``.

    Raises
    ------
    ValueError
        As :func:`lateral_miss_m`.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), section 4.1.
    """
    length = _lengths("leg_m", leg_m)
    delta = _heading_errors(heading_error_rad)
    return _scalar(2.0 * length * np.abs(np.sin(delta / 2.0)))


def miss_bound_m(leg_m, heading_error_rad, params: RobotParams | None = None, speed_m_s=None):
    """Upper bound of the lateral miss: ``L |sin(delta)|`` plus :func:`quantisation_bound_m`.

    References
    ----------
    Shih & Ku (2016), eqs. (3), (9)-(10) and section 5.2.
    """
    return lateral_miss_m(leg_m, heading_error_rad) + quantisation_bound_m(
        leg_m, params, speed_m_s
    )


def card_radius_m(symbols: Iterable[str] | str | None = None,
                  design: CardDesign | None = None) -> float:
    """Largest distance from a landmark's origin (F-B midpoint) to a corner of its card.

    Parameters
    ----------
    symbols : iterable of str, optional
        The symbols to consider (e.g. a route map's); all of ``SYMBOLS`` by default.
    design : CardDesign, optional
        ``DEFAULT_DESIGN`` by default.

    Returns
    -------
    float
        Metres; a little more than the card's half-diagonal because the
        landmark origin is not the card's centre.

    Raises
    ------
    ValueError
        If ``symbols`` is empty or names a symbol that is not a card.
    """
    design = design if design is not None else DEFAULT_DESIGN
    syms = tuple(SYMBOLS if symbols is None else symbols)
    if not syms:
        raise ValueError("symbols must name at least one card symbol")
    radius = 0.0
    for s in syms:
        if s not in SYMBOLS:
            raise ValueError(f"unknown card symbol {s!r}; expected one of {SYMBOLS}")
        corners = np.asarray(Landmark(s, 0.0, 0.0, 0.0, design=design).corners_world())
        radius = max(radius, float(np.max(np.hypot(corners[:, 0], corners[:, 1]))))
    return radius


def allowable_miss_m(params: RobotParams | None = None, card_radius: float | None = None,
                     travel_dir_robot_rad: float | None = None) -> float:
    """Largest lateral miss with which the next card still comes whole into view.

    The card (a disc of radius ``card_radius`` about the landmark origin, i.e.
    any orientation) is whole in the image when its origin is inside the view
    shrunk by that radius, the rectangle of half-sides ``a = W/2 - r`` and
    ``b = H/2 - r``. A straight path in the robot-frame direction ``psi``
    passes through that rectangle if its offset from the landmark is at most
    ``a |sin psi| + b |cos psi|``; the worst direction (``None``, the default)
    is along the image's long axis: ``H/2 - r``.

    Parameters
    ----------
    params : RobotParams, optional
        Camera; the paper's 0.98 m x 0.588 m view by default.
    card_radius : float, optional
        :func:`card_radius_m` of all symbols of ``DEFAULT_DESIGN`` by default.
    travel_dir_robot_rad : float, optional
        The travel direction in the robot frame, ``theta_g - theta``; the worst
        case if None.

    Returns
    -------
    float
        Metres (about 0.15 m for the paper's camera and the default cards).

    Raises
    ------
    ValueError
        If the card cannot fit in the view at all, or for a bad argument.

    References
    ----------
    Shih & Ku (2016), sections 2 (eq. 2, the view) and 4.2.
    """
    p = _params(params)
    r = _card_radius(card_radius)
    width_m, height_m = p.field_of_view_m
    a, b = width_m / 2 - r, height_m / 2 - r
    if min(a, b) <= 0:
        raise ValueError(
            f"a card of radius {r:.3f} m cannot fit whole in the {width_m:.3f} m x "
            f"{height_m:.3f} m view"
        )
    if travel_dir_robot_rad is None:
        return min(a, b)
    psi = float(travel_dir_robot_rad)
    if not math.isfinite(psi):
        raise ValueError(
            f"travel_dir_robot_rad must be a finite angle, got {travel_dir_robot_rad!r}"
        )
    return a * abs(math.sin(psi)) + b * abs(math.cos(psi))


def max_leg_length_m(heading_error_rad, params: RobotParams | None = None,
                     card_radius: float | None = None, speed_m_s=None):
    """Longest open-loop leg whose card still comes whole into view, for a heading error.

    Solves ``L |sin(delta)| + q0 + L eps = m_allow`` (:func:`miss_bound_m`
    against :func:`allowable_miss_m`, worst travel direction):
    ``L_max = (m_allow - q0) / (|sin(delta)| + eps)``. Decreasing in ``|delta|``;
    finite at 0, where only the motor quantisation limits the leg.

    Parameters
    ----------
    heading_error_rad : float or array_like
        ``|delta| < pi/2``.
    params, card_radius, speed_m_s
        As :func:`allowable_miss_m` and :func:`quantisation_bound_m`.

    Returns
    -------
    float or numpy.ndarray
        Metres.

    Raises
    ------
    ValueError
        For ``|delta| >= pi/2`` or a non-finite angle, or bad parameters.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2 and 5.2.
    """
    p = _params(params)
    delta = _heading_errors(heading_error_rad)
    m_allow = allowable_miss_m(p, card_radius)
    q0 = quantisation_bound_m(0.0, p, speed_m_s)
    eps = quantisation_bound_m(1.0, p, speed_m_s) - q0
    return _scalar((m_allow - q0) / (np.abs(np.sin(delta)) + eps))


def max_heading_error_rad(leg_m, params: RobotParams | None = None,
                          card_radius: float | None = None, speed_m_s=None):
    """Largest heading error with which a leg of length L still brings its card whole into view.

    ``asin((m_allow - q(L)) / L)``, clipped to ``pi/2`` for legs shorter than
    the allowable miss (any heading error below 90 deg will do).

    Raises
    ------
    ValueError
        For a leg length that is not finite and > 0, or a leg so long that the
        motor quantisation alone exceeds the allowable miss.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2 and 5.2.
    """
    p = _params(params)
    length = _lengths("leg_m", leg_m)
    m_allow = allowable_miss_m(p, card_radius)
    room = m_allow - np.asarray(quantisation_bound_m(length, p, speed_m_s))
    if np.any(room <= 0):
        raise ValueError(
            f"leg_m = {leg_m!r} is too long: motor quantisation alone exceeds the allowable "
            f"miss of {m_allow:.3f} m"
        )
    return _scalar(np.arcsin(np.clip(room / length, 0.0, 1.0)))


def min_leg_length_m(params: RobotParams | None = None, card_radius: float | None = None) -> float:
    """Shortest leg on which the current card leaves the view before the next one enters.

    Section 4.1 detects *leaving* (the card gone) and section 4.2 *arriving*
    (new feature points) as two steps. For them to happen in that order in any
    travel direction, the leg must exceed the view's extent in the worst
    direction (its diagonal) plus a card on each side: ``diag + 2 r``
    (about 1.4 m for the paper's camera and cards). :mod:`ceilnav.guidance` copes
    with shorter legs too (it follows both cards); this is the paper's
    sequence.

    References
    ----------
    Shih & Ku (2016), sections 2, 4.1 and 4.2.
    """
    p = _params(params)
    r = _card_radius(card_radius)
    width_m, height_m = p.field_of_view_m
    return math.hypot(width_m, height_m) + 2.0 * r
