"""A route map's legs driven open loop and checked against the model's limits.

Every link of a :class:`ceilnav.routemap.RouteMap` is a leg ``a -> b``
(:func:`map_legs`); :func:`simulated_max_heading_error_rad` bisects, through a
simulator, for the largest heading error with which the leg still brings its
card whole into view, and :func:`map_leg_limits` runs that for every leg of a
map on :func:`ceilnav.studies.run_trials`. This module takes a route map as
an argument and does not import :mod:`ceilnav.routemap` (which imports the
open-loop model for its own checks).

References
----------
.. [1] Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from ..robot import RobotParams
from ..sim.base import SimulatorFactory
from ..studies import run_trials
from ..validate import count, finite, positive
from .legs import LegSimulation, simulate_leg
from .model import (
    _heading_errors,
    _params,
    card_radius_m,
    max_heading_error_rad,
    max_leg_length_m,
    miss_bound_m,
)

__all__ = [
    "MapLeg",
    "map_legs",
    "simulate_map_leg",
    "simulated_max_heading_error_rad",
    "MapLegLimit",
    "map_leg_limits",
    "format_leg_limits",
    "with_orientation_error",
]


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
    rng: np.random.Generator | None = None,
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
    rng : numpy.random.Generator, optional
        Seeds every simulated leg of the bisection alike (each gets a
        generator of the same state, so that the test ``seen(delta)`` is one
        function of ``delta``); ``np.random.default_rng(0)`` if None.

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
    min_frames_whole = count("min_frames_whole", min_frames_whole, 1, text=False)
    positive("tol_rad", tol_rad, unit="rad")
    dirs = [float(d) for d in travel_dirs_robot_rad]
    if not dirs:
        raise ValueError("travel_dirs_robot_rad must contain at least one direction")

    if rng is None:
        rng = np.random.default_rng(0)
    elif not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator or None, got {rng!r}")

    def seen(delta: float, psi: float) -> bool:
        sim = simulate_map_leg(route_map, leg, delta, travel_dir_robot_rad=psi, params=p,
                               simulator=simulator, rng=copy.deepcopy(rng))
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


def _leg_limit_trial(leg: MapLeg, rng: np.random.Generator, *, route_map,
                     min_frames_whole: int, tol_rad: float, params: RobotParams,
                     simulator: SimulatorFactory | None) -> float:
    """One trial of :func:`map_leg_limits`: the simulated limit of one leg (radians)."""
    return simulated_max_heading_error_rad(route_map, leg, min_frames_whole=min_frames_whole,
                                           tol_rad=tol_rad, params=params, simulator=simulator,
                                           rng=rng)


def map_leg_limits(route_map, heading_error_rad: float, *, both_directions: bool = True,
                   params: RobotParams | None = None, tol_rad: float = 1e-4,
                   min_frames_whole: int = 3,
                   simulator: SimulatorFactory | None = None, seed=0, executor=None,
                   workers: int | None = None, progress: bool = False) -> list[MapLegLimit]:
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
        As :func:`simulated_max_heading_error_rad`; ``simulator`` picklable (a
        class or a module-level factory) when the legs run in other processes.
    seed : int or numpy.random.SeedSequence
        Each leg's simulators draw from the leg's own child of
        ``SeedSequence(seed)`` (the kinematic simulator draws nothing).
    executor, workers, progress
        As :func:`ceilnav.studies.run_trials`, which runs the legs (one trial
        each): serial by default, the same limits on any executor.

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
    legs = map_legs(route_map, both_directions=both_directions)
    trial = partial(_leg_limit_trial, route_map=route_map, min_frames_whole=min_frames_whole,
                    tol_rad=tol_rad, params=p, simulator=simulator)
    simulated = run_trials(trial, legs, seed=seed, executor=executor, workers=workers,
                           progress=progress)
    return [MapLegLimit(
        leg=leg,
        heading_error_rad=delta,
        miss_m=float(miss_bound_m(leg.leg_m, delta, p)),
        max_heading_error_rad=float(max_heading_error_rad(leg.leg_m, p)),
        simulated_max_heading_error_rad=sim_max,
        max_leg_m=lmax,
    ) for leg, sim_max in zip(legs, simulated, strict=True)]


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
    err = finite("error_rad", error_rad)
    route_map.landmark(symbol)
    landmarks = [replace(lm, phi_rad=lm.phi_rad + err) if lm.symbol == symbol else lm
                 for lm in route_map.landmarks]
    # the map's own class: this module takes route maps and does not import ceilnav.routemap
    return type(route_map)(landmarks, route_map.links, route_map.routes, route_map.extras,
                           source=f"{route_map.source} with phi[{symbol}] off by "
                                  f"{math.degrees(err):.2f} deg")
