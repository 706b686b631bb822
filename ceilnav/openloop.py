"""The open-loop leg: how far a heading error carries the robot off the next landmark.

Between two landmarks the robot drives blind (section 4.1): it estimates its
heading once, ``theta = phi_i - alpha``, under landmark i, and then holds the
wheel rates of eq. (10) until the next card shows up. If that estimate is off
by ``delta = theta_est - theta_true``, every wheel rate is computed for the
wrong heading, and the robot travels in the world direction ``theta_g - delta``
instead of ``theta_g``. After a leg of length L it passes the next landmark at
the perpendicular distance (the *lateral miss*)

    m(L, delta) = L |sin(delta)|,

and would stop ``2 L |sin(delta / 2)|`` from it if it drove for the leg's
nominal duration ``L / V``. The motors add a little: the wheels turn in whole
steps (68.33 per wheel degree, 13 um of rim each), and each free-running step
divider stays within one step of the integral of its commanded rate, which
bounds the position by :func:`quantisation_bound_m` (a few hundredths of a
millimetre plus ``L * R / (W * steps_per_rad)``, 0.14 mm on a 2.4 m leg).

The next card is only detected once it is *whole* in the 0.98 m x 0.588 m
view (section 4.2). With the worst travel direction (along the image's long
axis, so that the lateral window is the short one) and the worst card
orientation, the card fits when its origin passes within

    m_allow = H / 2 - r_card

of the robot, where H = 0.588 m is the smaller view extent and ``r_card`` the
largest distance from the landmark origin (the midpoint of F and B, which is
where the robot aims) to a card corner: roughly the card's half-diagonal,
0.128 m for a 0.16 m x 0.20 m card, slightly more because F-B's midpoint is not
the card's centre. Setting ``m(L, delta) + quantisation = m_allow`` gives the
longest leg a heading error allows (:func:`max_leg_length_m`) and the largest
heading error a leg allows (:func:`max_heading_error_rad`).

:func:`simulate_leg` checks the model with :class:`ceilnav.sim.KinematicSimulator`
(no camera: eq. (10) at the wrong heading, through the step dividers and
eqs. (3), (5)), and, for a card placed at the target, counts the camera frames
in which the whole card is inside the image (the same test as
:meth:`ceilnav.camera.CeilingCamera.landmarks_in_view`, done here in numpy).
:func:`simulated_max_heading_error_rad` finds, by bisection, the largest
heading error with which a leg of a route map still brings its card whole
into view, with the card's real shape and orientation.

References
----------
.. [1] Shih & Ku (2016), sections 2, 4.1-4.2 (eqs. 9-10) and 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .camera import card_whole_in_view
from .kinematics import forward_matrix, heading_wheel_rates
from .landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from .motors import input_clock_hz
from .robot import RobotParams
from .sim.base import SimulatorFactory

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
    "card_whole_in_view",
    "LegSimulation",
    "simulate_leg",
    "MapLeg",
    "map_legs",
    "simulate_map_leg",
    "simulated_max_heading_error_rad",
    "LegStudy",
    "leg_study",
    "MapLegLimit",
    "map_leg_limits",
    "format_leg_limits",
    "with_orientation_error",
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
    try:
        r = float(card_radius)
    except (TypeError, ValueError):
        r = math.nan
    if not (math.isfinite(r) and r >= 0):
        raise ValueError(f"card_radius must be a finite length >= 0 in metres, got {card_radius!r}")
    return r


def _scalar(arr: np.ndarray):
    return float(arr) if arr.ndim == 0 else arr


def _speed(params: RobotParams, speed_m_s) -> float:
    v_max = params.max_linear_speed_m_s
    if speed_m_s is None:
        return v_max
    if isinstance(speed_m_s, bool) or not isinstance(speed_m_s, (int, float, np.number)):
        raise ValueError(f"speed_m_s must be a speed in m/s, got {speed_m_s!r}")
    v = float(speed_m_s)
    if not (math.isfinite(v) and 0 < v <= v_max * (1 + 1e-12)):
        raise ValueError(
            f"speed_m_s must be in (0, {v_max:.6g}] m/s (the paper's V, f_max on the busiest "
            f"wheel), got {speed_m_s!r}"
        )
    return min(v, v_max)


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


# -- simulation ------------------------------------------------------------------------
def _longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for v in mask:
        run = run + 1 if v else 0
        best = max(best, run)
    return best


@dataclass(frozen=True, eq=False)
class LegSimulation:
    """One open-loop leg driven by the kinematic simulator (:func:`simulate_leg`).

    Attributes
    ----------
    leg_m, heading_error_rad, theta_g_rad, travel_dir_robot_rad : float
        The leg, the heading error ``delta = theta_est - theta_true``, the
        route map's direction and the commanded direction in the robot frame.
    start_world, target_world : numpy.ndarray, (2,)
    duration_s : float
        Time driven (``L / V``, plus ``overshoot_m / V``).
    nominal_pose_world : numpy.ndarray, (3,)
        True pose at ``t = L / V``.
    cross_track_m : float
        Signed offset of that pose from the intended line, positive to the
        left of ``theta_g``; the model says ``-L sin(delta)``.
    along_track_m : float
        Its signed distance past the target along ``theta_g``; the model
        says ``-L (1 - cos(delta))``.
    lateral_miss_m : float
        ``|cross_track_m|``.
    endpoint_miss_m : float
        Distance of that pose from the target.
    frame_poses_world : numpy.ndarray, (n, 3)
        True pose at each camera frame (7 frames/s).
    card_whole : numpy.ndarray of bool, (n,) or None
        Per frame, whether the target card is whole in the image (None
        without a landmark).
    frames_card_whole : int
        Longest run of consecutive frames with the card whole (0 without a landmark).
    """

    leg_m: float
    heading_error_rad: float
    theta_g_rad: float
    travel_dir_robot_rad: float
    start_world: np.ndarray
    target_world: np.ndarray
    duration_s: float
    nominal_pose_world: np.ndarray
    cross_track_m: float
    along_track_m: float
    lateral_miss_m: float
    endpoint_miss_m: float
    frame_poses_world: np.ndarray
    card_whole: np.ndarray | None
    frames_card_whole: int


def simulate_leg(
    leg_m: float,
    heading_error_rad: float,
    *,
    theta_g_rad: float = 0.0,
    travel_dir_robot_rad: float = 0.0,
    landmark: Landmark | None = None,
    overshoot_m: float = 0.0,
    params: RobotParams | None = None,
    speed_m_s: float | None = None,
    simulator: SimulatorFactory | None = None,
    rng: np.random.Generator | None = None,
) -> LegSimulation:
    """Drive one open-loop leg with a wrong heading estimate through a simulator.

    The robot believes its heading is ``theta_est = theta_g - psi`` (so that it
    commands the robot-frame direction ``psi``); its true heading is
    ``theta_est - delta``. It holds the eq. (10) wheel rates for
    ``(L + overshoot) / V`` s; the pose at ``t = L / V`` is compared with the
    target ``start + L (cos theta_g, sin theta_g)``. No camera is rendered:
    the simulator's frame clock gives the poses of the 7 frames/s, at which
    the target card (if ``landmark`` is given) is tested for being whole in
    the image (:func:`ceilnav.camera.card_whole_in_view`).

    Parameters
    ----------
    leg_m : float
        Leg length L > 0 (metres).
    heading_error_rad : float
        ``delta = theta_est - theta_true``, ``|delta| < pi/2``.
    theta_g_rad : float
        Route-map direction of the leg (world frame).
    travel_dir_robot_rad : float
        Commanded direction in the robot frame, ``theta_g - theta_est``; 0
        (along the image's long axis) is the worst case for the view.
    landmark : Landmark, optional
        The target card. If given, the leg starts at ``landmark``'s position
        minus ``L (cos theta_g, sin theta_g)``; otherwise at the origin.
    overshoot_m : float
        Extra distance driven past L (so that the whole pass by the card is
        seen); 0 by default.
    params : RobotParams, optional
    speed_m_s : float, optional
        The paper's V by default.
    simulator : SimulatorFactory, optional
        ``simulator(camera, params, pose_world, rng) -> Simulation`` (called
        with ``camera=None``); :class:`ceilnav.sim.KinematicSimulator` by
        default, the physics sandbox plugs in here. It must provide
        ``drive(rates, duration_s, capture=False)``.
    rng : numpy.random.Generator, optional
        Passed to the factory (the kinematic simulator draws nothing);
        ``np.random.default_rng(0)`` if None, so that a leg is reproducible.

    Returns
    -------
    LegSimulation

    Raises
    ------
    ValueError
        For a leg length that is not > 0, ``|delta| >= pi/2``, a negative
        overshoot, a non-finite angle or a speed outside (0, V].

    References
    ----------
    Shih & Ku (2016), eqs. (3), (5), (9)-(10), sections 4.1 and 5.2.
    """
    p = _params(params)
    if simulator is None:
        from .sim import KinematicSimulator

        simulator = KinematicSimulator
    if not callable(simulator):
        raise ValueError(f"simulator must be a factory (camera, params, pose_world, rng), "
                         f"got {simulator!r}")
    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or None, got {rng!r}")
    length = float(_lengths("leg_m", leg_m))
    delta = float(_heading_errors(heading_error_rad))
    extra = float(_lengths("overshoot_m", overshoot_m, allow_zero=True))
    for name, value in (("theta_g_rad", theta_g_rad), ("travel_dir_robot_rad",
                                                       travel_dir_robot_rad)):
        if isinstance(value, bool) or not math.isfinite(float(value)):
            raise ValueError(f"{name} must be a finite angle in rad, got {value!r}")
    if landmark is not None and not isinstance(landmark, Landmark):
        raise ValueError(f"landmark must be a Landmark or None, got {landmark!r}")
    v = _speed(p, speed_m_s)
    theta_g, psi = float(theta_g_rad), float(travel_dir_robot_rad)
    u = np.array([math.cos(theta_g), math.sin(theta_g)])
    n = np.array([-u[1], u[0]])
    if landmark is None:
        start = np.zeros(2)
    else:
        start = np.array([landmark.x_m, landmark.y_m]) - length * u
    target = start + length * u
    theta_est = theta_g - psi
    theta_true = theta_est - delta
    sim = simulator(None, p, (start[0], start[1], theta_true), rng)
    rates = heading_wheel_rates(theta_g, theta_est, p, v)  # eq. (10) at the believed heading
    sim.drive(rates, length / v, capture=False)
    nominal = sim.pose_world
    if extra > 0:
        sim.drive(rates, extra / v, capture=False)
    log = sim.log
    frame_poses = log.pose_world[log.is_frame]
    err = nominal[:2] - target
    cross = float(err @ n)
    if landmark is None:
        whole, run = None, 0
    else:
        whole = card_whole_in_view(landmark, frame_poses, p) if len(frame_poses) else np.zeros(
            0, dtype=bool)
        run = _longest_run(whole)
    return LegSimulation(
        leg_m=length,
        heading_error_rad=delta,
        theta_g_rad=theta_g,
        travel_dir_robot_rad=psi,
        start_world=start,
        target_world=target,
        duration_s=float(sim.time_s),
        nominal_pose_world=nominal,
        cross_track_m=cross,
        along_track_m=float(err @ u),
        lateral_miss_m=abs(cross),
        endpoint_miss_m=float(np.hypot(*err)),
        frame_poses_world=frame_poses,
        card_whole=whole,
        frames_card_whole=run,
    )


@dataclass(frozen=True)
class MapLeg:
    """A link of a route map driven as an open-loop leg ``a -> b``.

    Attributes
    ----------
    a, b : str
        From and to landmark.
    leg_m : float
        Map distance.
    theta_g_rad : float
        The route table's direction from ``a`` to ``b``.
    """

    a: str
    b: str
    leg_m: float
    theta_g_rad: float

    @property
    def name(self) -> str:
        """``"a-b"``."""
        return f"{self.a}-{self.b}"


def map_legs(route_map, both_directions: bool = False) -> list[MapLeg]:
    """The links of a :class:`ceilnav.routemap.RouteMap` as legs, with their lengths.

    Parameters
    ----------
    route_map : RouteMap
    both_directions : bool
        Also list ``b -> a`` for every link ``a - b``.

    Returns
    -------
    list of MapLeg
        One per link in the map's order (``theta_g`` from ``next_hop``).
    """
    out = []
    for a, b in route_map.links:
        pairs = [(a, b), (b, a)] if both_directions else [(a, b)]
        for x, y in pairs:
            nxt, theta_g = route_map.next_hop(x, y)
            if nxt != y:  # a link the shortest-path table does not drive directly
                pa, pb = route_map.pose_world(x), route_map.pose_world(y)
                theta_g = math.atan2(pb[1] - pa[1], pb[0] - pa[0]) % (2 * math.pi)
            out.append(MapLeg(x, y, float(route_map.distance_m(x, y)), float(theta_g)))
    return out


def simulate_map_leg(route_map, leg: MapLeg, heading_error_rad: float, *,
                     travel_dir_robot_rad: float = 0.0, params: RobotParams | None = None,
                     speed_m_s: float | None = None, simulator: SimulatorFactory | None = None,
                     rng: np.random.Generator | None = None) -> LegSimulation:
    """:func:`simulate_leg` for a leg of a route map, its card at the map's pose.

    The robot drives past the target by the view's half-diagonal plus the card
    radius, so that the whole pass by the card is seen. ``simulator`` and
    ``rng`` as in :func:`simulate_leg`.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2.
    """
    p = _params(params)
    card = route_map.landmark(leg.b)
    width_m, height_m = p.field_of_view_m
    overshoot = 0.5 * math.hypot(width_m, height_m) + card_radius_m([card.symbol], card.design)
    return simulate_leg(leg.leg_m, heading_error_rad, theta_g_rad=leg.theta_g_rad,
                        travel_dir_robot_rad=travel_dir_robot_rad, landmark=card,
                        overshoot_m=overshoot, params=p, speed_m_s=speed_m_s,
                        simulator=simulator, rng=rng)


def simulated_max_heading_error_rad(
    route_map,
    leg: MapLeg,
    *,
    min_frames_whole: int = 3,
    travel_dirs_robot_rad: Iterable[float] = (0.0, math.pi),
    tol_rad: float = 1e-4,
    params: RobotParams | None = None,
    simulator: SimulatorFactory | None = None,
) -> float:
    """Largest heading error with which a map leg still brings its card whole into view.

    For each commanded robot-frame direction in ``travel_dirs_robot_rad`` and
    each sign of the error, bisects on ``|delta|`` in ``[0, 45 deg]`` for the
    largest error whose simulated leg (:func:`simulate_map_leg`) has the card
    whole in at least ``min_frames_whole`` consecutive camera frames (the
    guidance's arrive test needs a few: new, complete, ``d`` steady); returns
    the smallest of these. The card's real shape and map orientation are used,
    so the result is at least the analytic, any-orientation
    :func:`max_heading_error_rad` for the worst direction.

    Parameters
    ----------
    route_map : RouteMap
    leg : MapLeg
    min_frames_whole : int
        Consecutive frames the card must be whole in (>= 1).
    travel_dirs_robot_rad : iterable of float
        Directions ``theta_g - theta_est`` to try; along the image's long
        axis, both ways, by default (the worst cases).
    tol_rad : float
        Bisection tolerance.
    params : RobotParams, optional
    simulator : SimulatorFactory, optional
        As in :func:`simulate_leg` (the kinematic simulator by default).

    Returns
    -------
    float
        Radians.

    Raises
    ------
    ValueError
        For ``min_frames_whole < 1``, ``tol_rad <= 0``, no directions, or a leg
        whose card is not seen whole even without a heading error.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2.
    """
    p = _params(params)
    if isinstance(min_frames_whole, bool) or not isinstance(min_frames_whole, (int, np.integer)) \
            or min_frames_whole < 1:
        raise ValueError(f"min_frames_whole must be a whole number >= 1, got {min_frames_whole!r}")
    if not (math.isfinite(tol_rad) and tol_rad > 0):
        raise ValueError(f"tol_rad must be a finite angle > 0, got {tol_rad!r}")
    dirs = [float(d) for d in travel_dirs_robot_rad]
    if not dirs:
        raise ValueError("travel_dirs_robot_rad must contain at least one direction")

    def seen(delta: float, psi: float) -> bool:
        sim = simulate_map_leg(route_map, leg, delta, travel_dir_robot_rad=psi, params=p,
                               simulator=simulator)
        return sim.frames_card_whole >= min_frames_whole

    hi_start = math.radians(45.0)
    best = hi_start
    for psi in dirs:
        if not seen(0.0, psi):
            raise ValueError(
                f"leg {leg.name}: the card is not whole in {min_frames_whole} frames even "
                "without a heading error"
            )
        for sign in (1.0, -1.0):
            lo, hi = 0.0, hi_start
            if seen(sign * hi, psi):
                continue
            while hi - lo > tol_rad:
                mid = 0.5 * (lo + hi)
                if seen(sign * mid, psi):
                    lo = mid
                else:
                    hi = mid
            best = min(best, lo)
    return best


@dataclass(frozen=True, eq=False)
class LegStudy:
    """Miss distance over a grid of leg lengths and heading errors (:func:`leg_study`).

    Attributes
    ----------
    leg_m : numpy.ndarray, (n_L,)
    heading_error_rad : numpy.ndarray, (n_d,)
    analytic_m : numpy.ndarray, (n_L, n_d)
        :func:`lateral_miss_m`.
    bound_m : numpy.ndarray, (n_L, n_d)
        :func:`miss_bound_m`.
    simulated_m : numpy.ndarray, (n_L, n_d)
        Lateral miss of :func:`simulate_leg`.
    quantisation_m : numpy.ndarray, (n_L,)
        :func:`quantisation_bound_m`.
    allowable_m : float
        :func:`allowable_miss_m` (worst direction).
    """

    leg_m: np.ndarray
    heading_error_rad: np.ndarray
    analytic_m: np.ndarray
    bound_m: np.ndarray
    simulated_m: np.ndarray
    quantisation_m: np.ndarray
    allowable_m: float

    @property
    def max_model_error_m(self) -> float:
        """Largest ``|simulated - analytic|`` over the grid."""
        return float(np.max(np.abs(self.simulated_m - self.analytic_m)))

    @property
    def within_quantisation(self) -> bool:
        """Whether every simulated miss is within the quantisation bound of the model."""
        slack = self.quantisation_m[:, None] - np.abs(self.simulated_m - self.analytic_m)
        return bool(np.all(slack >= 0))


def leg_study(leg_m, heading_error_rad, *, theta_g_rad: float = 0.0,
              travel_dir_robot_rad: float = 0.0, params: RobotParams | None = None,
              speed_m_s: float | None = None,
              simulator: SimulatorFactory | None = None) -> LegStudy:
    """Analytic and simulated lateral miss for every leg length and heading error of a grid.

    Parameters
    ----------
    leg_m : array_like, (n_L,)
        Leg lengths > 0.
    heading_error_rad : array_like, (n_d,)
        Heading errors, ``|delta| < pi/2``.
    theta_g_rad, travel_dir_robot_rad, params, speed_m_s, simulator
        As :func:`simulate_leg`.

    Returns
    -------
    LegStudy

    References
    ----------
    Shih & Ku (2016), eqs. (3), (5), (9)-(10), sections 4.1-4.2 and 5.2.
    """
    p = _params(params)
    lengths = np.atleast_1d(_lengths("leg_m", leg_m)).astype(float)
    deltas = np.atleast_1d(_heading_errors(heading_error_rad)).astype(float)
    if lengths.ndim != 1 or deltas.ndim != 1:
        raise ValueError("leg_m and heading_error_rad must be 1-D")
    sim = np.empty((lengths.size, deltas.size))
    for i, length in enumerate(lengths):
        for j, delta in enumerate(deltas):
            sim[i, j] = simulate_leg(
                float(length), float(delta), theta_g_rad=theta_g_rad,
                travel_dir_robot_rad=travel_dir_robot_rad, params=p, speed_m_s=speed_m_s,
                simulator=simulator,
            ).lateral_miss_m
    analytic = np.asarray(lateral_miss_m(lengths[:, None], deltas[None, :]))
    quant = np.atleast_1d(quantisation_bound_m(lengths, p, speed_m_s))
    return LegStudy(
        leg_m=lengths,
        heading_error_rad=deltas,
        analytic_m=analytic,
        bound_m=analytic + quant[:, None],
        simulated_m=sim,
        quantisation_m=quant,
        allowable_m=allowable_miss_m(p),
    )


@dataclass(frozen=True)
class MapLegLimit:
    """The open-loop limits of one leg of a route map (:func:`map_leg_limits`).

    Attributes
    ----------
    leg : MapLeg
    heading_error_rad : float
        The heading error the leg is checked at.
    miss_m : float
        :func:`miss_bound_m` of the leg at that error.
    max_heading_error_rad : float
        :func:`max_heading_error_rad` (any card orientation, worst direction).
    simulated_max_heading_error_rad : float
        :func:`simulated_max_heading_error_rad` (the map's card, the simulator).
    max_leg_m : float
        :func:`max_leg_length_m` at ``heading_error_rad``.
    """

    leg: MapLeg
    heading_error_rad: float
    miss_m: float
    max_heading_error_rad: float
    simulated_max_heading_error_rad: float
    max_leg_m: float

    @property
    def within_limit(self) -> bool:
        """Whether the leg is no longer than the limit at its heading error."""
        return self.leg.leg_m <= self.max_leg_m


def map_leg_limits(route_map, heading_error_rad: float, *, both_directions: bool = True,
                   params: RobotParams | None = None, tol_rad: float = 1e-4,
                   min_frames_whole: int = 3,
                   simulator: SimulatorFactory | None = None) -> list[MapLegLimit]:
    """Check every leg of a route map against the open-loop limits at a heading error.

    Parameters
    ----------
    route_map : RouteMap
    heading_error_rad : float
        The heading error to check at (``|delta| < pi/2``).
    both_directions : bool
        Check ``b -> a`` as well as ``a -> b`` (the card, hence the exact limit, differs).
    params : RobotParams, optional
    tol_rad, min_frames_whole, simulator
        As :func:`simulated_max_heading_error_rad`.

    Returns
    -------
    list of MapLegLimit

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2.
    """
    p = _params(params)
    delta = float(_heading_errors(heading_error_rad))
    lmax = float(max_leg_length_m(delta, p))
    out = []
    for leg in map_legs(route_map, both_directions=both_directions):
        out.append(MapLegLimit(
            leg=leg,
            heading_error_rad=delta,
            miss_m=float(miss_bound_m(leg.leg_m, delta, p)),
            max_heading_error_rad=float(max_heading_error_rad(leg.leg_m, p)),
            simulated_max_heading_error_rad=simulated_max_heading_error_rad(
                route_map, leg, min_frames_whole=min_frames_whole, tol_rad=tol_rad, params=p,
                simulator=simulator),
            max_leg_m=lmax,
        ))
    return out


def format_leg_limits(limits: Iterable[MapLegLimit]) -> str:
    """A text table of :func:`map_leg_limits` (lengths in m, miss in mm, angles in deg)."""
    rows = list(limits)
    head = (f"{'leg':>5} {'L [m]':>6} {'miss [mm]':>10} {'delta_max [deg]':>16} "
            f"{'simulated [deg]':>16} {'L_max [m]':>10}")
    lines = [head]
    for r in rows:
        lines.append(
            f"{r.leg.name:>5} {r.leg.leg_m:6.3f} {1e3 * r.miss_m:10.1f} "
            f"{math.degrees(r.max_heading_error_rad):16.2f} "
            f"{math.degrees(r.simulated_max_heading_error_rad):16.2f} {r.max_leg_m:10.2f}"
        )
    if rows:
        lines.append(f"(miss and L_max at a heading error of "
                     f"{math.degrees(rows[0].heading_error_rad):.2f} deg)")
    return "\n".join(lines)


def with_orientation_error(route_map, symbol: str, error_rad: float):
    """A copy of a route map whose landmark ``symbol`` has its orientation phi off by ``error_rad``.

    Under that landmark the robot estimates its heading as ``phi_map - alpha``
    (section 4.1), so a map orientation error of ``delta`` is a heading error
    of ``delta`` on the next leg: the way to drive a real mission with a known
    heading error (the camera still shows the true ceiling).

    Raises
    ------
    ValueError
        If ``error_rad`` is not finite, or ``symbol`` is not on the map (the
        route map's ``MapError``).
    """
    from dataclasses import replace

    from .routemap import RouteMap

    err = float(error_rad)
    if not math.isfinite(err):
        raise ValueError(f"error_rad must be a finite angle in rad, got {error_rad!r}")
    route_map.landmark(symbol)
    landmarks = [replace(lm, phi_rad=lm.phi_rad + err) if lm.symbol == symbol else lm
                 for lm in route_map.landmarks]
    return RouteMap(landmarks, route_map.links, route_map.routes, route_map.extras,
                    source=f"{route_map.source} with phi[{symbol}] off by "
                           f"{math.degrees(err):.2f} deg")
