"""Open-loop legs driven through a simulator, and a route map's legs checked against the model.

References
----------
.. [1] Shih & Ku (2016), eqs. (3), (5), (9)-(10), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..camera import card_whole_in_view
from ..kinematics import heading_wheel_rates
from ..landmarks import Landmark
from ..robot import RobotParams
from ..sim.base import SimulatorFactory
from .model import (
    _heading_errors,
    _lengths,
    _params,
    _speed,
    allowable_miss_m,
    card_radius_m,
    lateral_miss_m,
    max_heading_error_rad,
    max_leg_length_m,
    miss_bound_m,
    quantisation_bound_m,
)

__all__ = [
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
        from ..sim import KinematicSimulator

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

    from ..routemap import RouteMap

    err = float(error_rad)
    if not math.isfinite(err):
        raise ValueError(f"error_rad must be a finite angle in rad, got {error_rad!r}")
    route_map.landmark(symbol)
    landmarks = [replace(lm, phi_rad=lm.phi_rad + err) if lm.symbol == symbol else lm
                 for lm in route_map.landmarks]
    return RouteMap(landmarks, route_map.links, route_map.routes, route_map.extras,
                    source=f"{route_map.source} with phi[{symbol}] off by "
                           f"{math.degrees(err):.2f} deg")
