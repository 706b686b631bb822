"""Image-based guidance: the paper's Figure 6 state machine, camera in the loop.

The robot sees the world only through camera frames at the paper's 7 frames/s.
Every frame goes through an ``observe`` function (by default
:func:`ceilnav.vision.observe`), which returns the landmark cards in view as
observations with the blue and yellow centres ``F`` and ``B`` in the robot
frame (metres) and a ``complete`` flag (the whole card is inside the image).
A ``classify`` function (by default the package's
:class:`ceilnav.recognition.TemplateTable`) names a centred card, or rejects
it. Neither the landmark identities nor any pose of the simulator reach this
module: the route map gives the landmarks' *map* positions and orientations
only, as on the real robot.

States (Figure 6)
-----------------
``WAIT``
    Step 1: wait for a target. At power-up a landmark must be in view (the
    paper's requirement): the robot servos to it and recognises it first.
``MOVE``
    Step 2: heading ``theta = phi_i - alpha`` from the current landmark
    (section 4.1), wheel rates of eq. (10) at speed V along the route map's
    direction ``theta_g = next_hop(current, target)``. Leaving is detected as in
    section 4.1: the current card's ``||RF||_1`` grows, then the card is gone.
``ARRIVE``
    Step 3: a new card shows up, its ``||RF||_1`` shrinks and
    ``d = ||RF - RB||_1`` stays constant over consecutive frames with the card
    complete (section 4.2); the robot stops and makes the relative move of
    eqs. (11)-(13) to the card's centre, re-observing and repeating until the
    centre is within a tolerance.
``RECOGNISE``
    The centred card is classified. The expected card continues the route
    (Step 4: target reached -> ``WAIT``, otherwise -> ``MOVE``). Another card
    of the map is adopted as the current landmark (re-localisation, re-planned
    by ``next_hop``) if dead reckoning from the last landmark puts the robot
    near its map position; otherwise, or for a rejected card, the mission stops
    with a reason. A card is never ignored.

Every loop is bounded: a leg that finds no landmark within its travel budget
ends with reason ``"lost"``, the servo has an iteration limit, and the number
of legs is limited.

The robot interface
-------------------
Guidance drives any :class:`ceilnav.sim.RobotSimulator` (drive commands in,
frames out) and uses only ``step_frame`` (eq. 10 rates until the next frame),
``move`` (the eq. 12-13 relative move) and the clock, so the same code runs on
the kinematic simulator and on a physics sandbox. It never reads the
simulator's pose.

Leave and arrive detection
--------------------------
Between frames the robot translates by a known amount (V dt along
``theta_g - theta`` in the robot frame; during a relative move, the move's
progress), so every card seen is predicted into the next frame and matched to
the nearest observation within ``track_gate_m``. The current card is followed
until no observation matches: it has left (its ``||RF||_1`` grew while it was
followed; the event records whether it did). Any other card ahead of the robot
is a candidate for the next landmark; it is *detected* on the first frame in
which it is complete, its ``||RF||_1`` fell since the previous frame and ``d``
changed by at most ``arrive_steady_tol_m`` over ``arrive_steady_frames``
consecutive complete frames. On legs shorter than the view, the next card is
detected before the current one has left; leaving is then seen during the
relative move.

References
----------
.. [1] Shih & Ku (2016), section 4 (Figure 6, Table 2, eqs. (9)-(13)),
   sections 5.2-5.3 (Figure 13).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np

from .frames import rotation_matrix, wrap_angle
from .kinematics import heading_wheel_rates, move_increments
from .motors import MotionProfile, StepMove, plan_move
from .robot import RobotParams

__all__ = [
    "State",
    "GuidanceParams",
    "Event",
    "Snapshot",
    "GuidanceLog",
    "GuidanceResult",
    "Guidance",
    "PAPER_STEP_EVENTS",
    "STOP_REASONS",
    "observation_centre",
    "observation_alpha",
    "fb_norms",
    "default_observer",
    "default_classifier",
    "map_landmark",
]


class State(IntEnum):
    """The states of the paper's Figure 6 (logged per frame as integers)."""

    WAIT = 0
    MOVE = 1
    ARRIVE = 2
    RECOGNISE = 3


#: How a mission can end short of its target, by the state that ends it (drawn in the
#: state diagram of :mod:`ceilnav.figures.guidance`; every stop reason is one of these).
STOP_REASONS = {
    "WAIT": ("no_landmark_at_startup",),
    "MOVE": ("lost", "no_route", "too_many_legs"),
    "ARRIVE": ("lost", "servo_failed"),
    "RECOGNISE": ("unrecognised_landmark", "unknown_landmark", "unexpected_landmark"),
}

#: Event kinds whose frames make the paper's Figure 13 panels (a)-(k), in order of a leg.
PAPER_STEP_EVENTS = ("start", "leaves", "moves", "arrives", "final")


def _positive(name: str, value, integer: bool = False):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"GuidanceParams.{name} must be a number > 0, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"GuidanceParams.{name} must be a finite number > 0, got {value!r}")
    if integer and int(value) != value:
        raise ValueError(f"GuidanceParams.{name} must be a whole number > 0, got {value!r}")


@dataclass(frozen=True)
class GuidanceParams:
    """Tuning of the guidance state machine; the paper's values where it has them.

    Parameters
    ----------
    speed_m_s : float or None
        Travel speed V of eq. (9)-(10) and of the relative move, eq. (13).
        ``None`` is the paper's V = ``RobotParams.max_linear_speed_m_s``
        (10.24 cm/s, section 5.2).
    profile : MotionProfile or None
        Velocity profile of the eq. (13) relative move; ``None`` is the paper's
        rectangular profile at ``speed_m_s``.
    centre_tolerance_m : float
        The servo of the ARRIVE state stops when the observed landmark origin
        (eq. 11) is this close to the robot origin (2 mm; the paper's mission
        has to end within 5 mm).
    servo_max_iterations : int
        Relative moves (observe, move) allowed per landmark before the mission
        stops with reason ``"servo_failed"``.
    travel_budget_factor, travel_budget_margin_m : float
        A leg of map length L that has not detected its landmark after
        travelling ``factor * L + margin`` ends the mission with reason
        ``"lost"`` (1.5 L + 0.25 m).
    arrive_steady_frames : int
        Consecutive frame pairs over which ``d = ||RF - RB||_1`` of the new,
        complete card must stay constant (section 4.2) before it counts as
        detected.
    arrive_steady_tol_m : float
        "Constant" for ``d``: change between frames at most this (2 mm).
    track_gate_m : float
        Largest distance between a card's predicted and observed centre for the
        two to be the same card from one frame to the next. The prediction
        moves the card by the commanded motion, so the gate only has to absorb
        the shift of the centroid of a card cut by the image border.
    relocalise_radius_m : float
        An unexpected but known card is adopted as the current landmark when
        its map position is within this distance of the dead-reckoned position
        (last landmark plus commanded motion); otherwise the mission stops with
        reason ``"unexpected_landmark"``.
    max_legs : int
        Upper bound on the legs of one mission (every loop has a bound).
    startup_max_frames : int
        Frames the start-up check may wait for a landmark observation.

    Raises
    ------
    ValueError
        If a number is not finite and positive, or a count not whole.
    """

    speed_m_s: float | None = None
    profile: MotionProfile | None = None
    centre_tolerance_m: float = 0.002
    servo_max_iterations: int = 8
    travel_budget_factor: float = 1.5
    travel_budget_margin_m: float = 0.25
    arrive_steady_frames: int = 2
    arrive_steady_tol_m: float = 0.002
    track_gate_m: float = 0.06
    relocalise_radius_m: float = 0.3
    max_legs: int = 32
    startup_max_frames: int = 3

    def __post_init__(self) -> None:
        if self.speed_m_s is not None:
            _positive("speed_m_s", self.speed_m_s)
        if self.profile is not None and not isinstance(self.profile, MotionProfile):
            raise ValueError(
                f"GuidanceParams.profile must be a MotionProfile, got {self.profile!r}"
            )
        for name in (
            "centre_tolerance_m",
            "travel_budget_factor",
            "travel_budget_margin_m",
            "arrive_steady_tol_m",
            "track_gate_m",
            "relocalise_radius_m",
        ):
            _positive(name, getattr(self, name))
        for name in ("servo_max_iterations", "arrive_steady_frames", "max_legs",
                     "startup_max_frames"):
            _positive(name, getattr(self, name), integer=True)

    def speed_for(self, params: RobotParams) -> float:
        """The travel speed V for a robot (the paper's V when ``speed_m_s`` is None).

        Raises
        ------
        ValueError
            If the speed would drive a wheel above f_max.
        """
        v_max = params.max_linear_speed_m_s
        v = v_max if self.speed_m_s is None else float(self.speed_m_s)
        if v > v_max * (1.0 + 1e-12):
            raise ValueError(
                f"GuidanceParams.speed_m_s = {v} m/s exceeds the robot's V = {v_max:.6g} m/s "
                "(f_max on the most loaded wheel)"
            )
        return min(v, v_max)

    def move_profile(self, params: RobotParams) -> MotionProfile:
        """The eq. (13) profile: ``profile`` or rectangular at the travel speed."""
        if self.profile is not None:
            return self.profile
        return MotionProfile(speed_m_s=self.speed_for(params))


@dataclass(frozen=True)
class Event:
    """A state transition or detection, with the frame it happened at.

    ``kind`` is one of ``start, leaves, moves, arrives, recognised, relocalised,
    final, stop``; ``name`` is human readable (``"leaves 2"``, ``"moves 2->1"``).
    """

    kind: str
    name: str
    frame_index: int
    t_s: float
    symbol: str | None = None
    detail: str = ""


@dataclass(frozen=True, eq=False)
class Snapshot:
    """A camera frame kept at an event (the paper's Figure 13 panels)."""

    event: Event
    frame: np.ndarray


@dataclass(frozen=True, eq=False)
class GuidanceLog:
    """Per-frame log of a guidance run (all arrays have one row per frame).

    Attributes
    ----------
    frame_index : numpy.ndarray of int, (n,)
    t_s : numpy.ndarray, (n,)
        Capture time of each frame.
    state : numpy.ndarray of int, (n,)
        :class:`State` while the frame was processed.
    n_observations : numpy.ndarray of int, (n,)
        Cards (complete or cut by the border) that vision reported.
    F_robot, B_robot : numpy.ndarray, (n, 2)
        Blue and yellow centres of the card guidance was attending to (robot
        frame, metres); NaN when there was none.
    complete : numpy.ndarray of bool, (n,)
        Whether that card was whole in the image.
    wheel_rates_rad_s : numpy.ndarray, (n, 3)
        Wheel rates commanded for the period after the frame (a relative move
        logs its rectangular-profile rates).
    """

    frame_index: np.ndarray
    t_s: np.ndarray
    state: np.ndarray
    n_observations: np.ndarray
    F_robot: np.ndarray
    B_robot: np.ndarray
    complete: np.ndarray
    wheel_rates_rad_s: np.ndarray

    def __len__(self) -> int:
        return int(self.t_s.shape[0])


@dataclass(frozen=True, eq=False)
class GuidanceResult:
    """Outcome of :meth:`Guidance.run`.

    Attributes
    ----------
    reached : bool
        The target landmark was recognised under the robot.
    reason : str
        ``"reached"`` or why the mission stopped: ``no_landmark_at_startup``,
        ``lost``, ``servo_failed``, ``unrecognised_landmark``,
        ``unknown_landmark``, ``unexpected_landmark``, ``no_route``,
        ``too_many_legs``.
    detail : str
        One human-readable sentence about the reason.
    visited : tuple of str
        Landmarks recognised under the robot, in order, the start included.
    current : str or None
        The landmark the robot believes it is under at the end.
    theta_est_rad : float
        Heading estimate ``phi_i - alpha`` at the last recognised landmark (NaN if none).
    events : tuple of Event
    snapshots : tuple of Snapshot
    log : GuidanceLog
    travelled_m : float
        Distance commanded (open-loop legs and relative moves), metres.
    """

    reached: bool
    reason: str
    detail: str
    visited: tuple[str, ...]
    current: str | None
    theta_est_rad: float
    events: tuple[Event, ...]
    snapshots: tuple[Snapshot, ...]
    log: GuidanceLog
    travelled_m: float


# -- observation helpers ------------------------------------------------------------
def _fb(obs) -> tuple[np.ndarray, np.ndarray]:
    return np.asarray(obs.F, dtype=float), np.asarray(obs.B, dtype=float)


def _complete(obs) -> bool:
    return bool(getattr(obs, "complete", True))


def observation_centre(obs) -> np.ndarray:
    """Landmark-frame origin in the robot frame, ``(RF + RB) / 2``, eqs. (6) and (11).

    References
    ----------
    Shih & Ku (2016), eqs. (6) and (11).
    """
    f, b = _fb(obs)
    return 0.5 * (f + b)


def observation_alpha(obs) -> float:
    """Landmark orientation in the robot frame, ``atan2(yB - yF, xB - xF)``, eq. (7).

    References
    ----------
    Shih & Ku (2016), eq. (7).
    """
    f, b = _fb(obs)
    return math.atan2(b[1] - f[1], b[0] - f[0])


def fb_norms(obs) -> tuple[float, float]:
    """``(||RF||_1, d = ||RF - RB||_1)`` of an observation (sections 4.1-4.2).

    References
    ----------
    Shih & Ku (2016), sections 4.1 and 4.2.
    """
    f, b = _fb(obs)
    return float(abs(f[0]) + abs(f[1])), float(abs(f[0] - b[0]) + abs(f[1] - b[1]))


@dataclass
class _Track:
    """One card followed from frame to frame (robot frame; the card does not rotate).

    ``steady`` counts the consecutive complete frames over which
    ``d = ||RF - RB||_1`` changed by at most ``tol`` (section 4.2).
    """

    centre: np.ndarray
    tol: float = 0.0
    n1: list[float] = field(default_factory=list)
    d: list[float] = field(default_factory=list)
    complete: list[bool] = field(default_factory=list)
    steady: int = 0

    def update(self, obs) -> None:
        self.centre = observation_centre(obs)
        n1, d = fb_norms(obs)
        c = _complete(obs)
        if self.d and c and self.complete[-1] and abs(d - self.d[-1]) <= self.tol:
            self.steady += 1
        else:
            self.steady = 0
        self.n1.append(n1)
        self.d.append(d)
        self.complete.append(c)


class _Stop(Exception):
    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


class Guidance:
    """The Figure 6 state machine, driving a robot simulator from camera frames only.

    Parameters
    ----------
    route_map : ceilnav.routemap.RouteMap
        ``next_hop(current, target) -> (next_symbol, theta_g_rad)`` and the
        landmarks' map positions and orientations ``phi_i``.
    robot : ceilnav.sim.RobotSimulator
        The robot (kinematic simulator or physics sandbox). Guidance calls only
        ``step_frame``, ``move`` and ``time_s`` and uses only the frames'
        images; ``pose_world`` is never read.
    guidance : GuidanceParams, optional
        Tuning; the paper's values by default.
    observe : callable, optional
        ``observe(image) -> sequence of observations`` (objects with ``F``,
        ``B`` in the robot frame, metres, and ``complete``). Default: a
        :class:`ceilnav.vision.Tracker` (boxes carried from frame to frame).
    classify : callable, optional
        ``classify(observation) -> match or None``, the match having
        ``symbol``. Default: the package's template table of
        :mod:`ceilnav.recognition`.

    References
    ----------
    Shih & Ku (2016), section 4 and Figure 6.
    """

    def __init__(
        self,
        route_map,
        robot,
        guidance: GuidanceParams | None = None,
        observe: Callable[[np.ndarray], Sequence[Any]] | None = None,
        classify: Callable[[Any], Any] | None = None,
    ) -> None:
        self.route_map = route_map
        self.robot = robot
        self.params = robot.params
        if not isinstance(self.params, RobotParams):
            raise ValueError(f"robot.params must be a RobotParams, got {self.params!r}")
        self.gp = guidance if guidance is not None else GuidanceParams()
        if not isinstance(self.gp, GuidanceParams):
            raise ValueError(f"guidance must be a GuidanceParams, got {self.gp!r}")
        self.v_m_s = self.gp.speed_for(self.params)
        self.profile = self.gp.move_profile(self.params)
        self.observe = observe if observe is not None else default_observer(self.params)
        self.classify = classify if classify is not None else default_classifier(self.params)
        self._reset()

    # -- bookkeeping ---------------------------------------------------------------
    def _reset(self) -> None:
        tracker = getattr(self.observe, "__self__", None)  # a vision.Tracker's update
        if callable(getattr(tracker, "reset", None)):
            tracker.reset()
        self._k = -1
        self._t = float(self.robot.time_s)
        self._image: np.ndarray | None = None
        self._obs: tuple = ()
        self._state = State.WAIT
        self._rows: list[tuple] = []
        self._events: list[Event] = []
        self._snapshots: list[Snapshot] = []
        self._visited: list[str] = []
        self._current: str | None = None
        self._theta_est = math.nan
        self._p_est = np.zeros(2)
        self._travelled = 0.0
        self._progress: Callable[[float], None] | None = None

    def _take(self, frame) -> None:
        """Make ``frame`` (a ``ceilnav.sim.Frame``) the current one and observe it."""
        self._k = int(frame.index)
        self._t = float(frame.time_s)
        self._image = frame.image
        self._obs = tuple(self.observe(frame.image)) if frame.image is not None else ()

    def _log(self, attended, rates) -> None:
        """Log the current frame with the card attended to and the command decided on it."""
        if self._k < 0 or (self._rows and self._rows[-1][0] == self._k):
            return  # no frame yet, or this frame is logged already
        if attended is None:
            f = b = (math.nan, math.nan)
            comp = False
        else:
            f, b = _fb(attended)
            comp = _complete(attended)
        self._rows.append(
            (self._k, self._t, int(self._state), len(self._obs),
             f[0], f[1], b[0], b[1], rates[0], rates[1], rates[2], comp)
        )

    def _tick(self, attended, rates) -> None:
        """Log the current frame, hold ``rates`` until the next frame, take it."""
        self._log(attended, rates)
        self._take(self.robot.step_frame(rates))
        if self._progress is not None:
            self._progress(self._t)

    def _event(self, kind: str, name: str, symbol: str | None = None, detail: str = "",
               snapshot: bool = True) -> None:
        ev = Event(kind, name, self._k, self._t, symbol, detail)
        self._events.append(ev)
        if snapshot and self._image is not None:
            self._snapshots.append(Snapshot(ev, self._image.copy()))

    def _landmark(self, symbol: str):
        return map_landmark(self.route_map, symbol)

    # -- ARRIVE: the relative move ----------------------------------------------------
    def _servo(self, first_target=None, prev: _Track | None = None, prev_symbol: str = ""):
        """ARRIVE: relative moves of eqs. (11)-(13) until the card is centred.

        Every frame taken during a move is observed and logged; the cards are
        followed with the move's known progress, so the previous landmark
        (``prev``, when it has not left the image yet) is seen leaving.

        Returns the centred, complete observation (of the current frame).

        References
        ----------
        Shih & Ku (2016), eqs. (11)-(13).
        """
        self._state = State.ARRIVE
        target = first_target
        tol = self.gp.centre_tolerance_m
        gate = self.gp.track_gate_m
        zero = (0.0, 0.0, 0.0)
        centre = np.zeros(2)
        for _ in range(self.gp.servo_max_iterations + 1):
            if target is None:
                target = _nearest_to_centre(self._obs)
                if target is None:
                    raise _Stop("lost", "the landmark went out of view during the relative move")
            centre = observation_centre(target)  # eq. (11)
            if _complete(target) and float(np.hypot(*centre)) <= tol:
                return target
            inc = move_increments(centre, self.params)  # eq. (12)
            move = plan_move(inc, self.params, self.profile)  # eq. (13), whole steps
            rates = _move_rates(move, self.params)
            self._log(target, rates)
            t_start = float(self.robot.time_s)
            tgt = _Track(centre)
            done = 0.0
            frames = self.robot.move(inc, self.profile)
            self._travelled += float(np.hypot(*centre))
            if math.isfinite(self._theta_est):
                self._p_est = self._p_est + rotation_matrix(self._theta_est) @ centre
            if not frames or frames[-1].time_s < self.robot.time_s:
                frames = [*frames, None]  # None: the first frame after the move
            for fr in frames:
                if fr is None:
                    self._take(self.robot.step_frame(zero))
                else:
                    self._take(fr)
                u = float(move.progress(self._t - t_start))
                shift = (u - done) * centre
                done = u
                free = list(self._obs)
                attended = _associate(free, tgt.centre - shift, gate)
                if attended is not None:
                    free.remove(attended)
                    tgt.centre = observation_centre(attended)
                else:
                    tgt.centre = tgt.centre - shift
                if prev is not None:
                    o = _associate(free, prev.centre - shift, gate)
                    if o is not None:
                        prev.update(o)
                    else:
                        self._leaves(prev, prev_symbol)
                        prev = None
                if self._t < self.robot.time_s:  # taken while moving: logged, not acted on
                    self._log(attended, rates)
            target = None
        raise _Stop(
            "servo_failed",
            f"the landmark centre is still {1e3 * float(np.hypot(*centre)):.1f} mm away after "
            f"{self.gp.servo_max_iterations} relative moves (tolerance {1e3 * tol:.1f} mm)",
        )

    def _leaves(self, track: _Track, symbol: str) -> None:
        grew = len(track.n1) >= 2 and track.n1[-1] > track.n1[0]
        self._event("leaves", f"leaves {symbol}", symbol,
                    detail="||RF||_1 grew, then the card left the image" if grew
                    else "the card left the image")

    # -- RECOGNISE -------------------------------------------------------------------
    def _recognise(self, obs, expected: str | None) -> str:
        """RECOGNISE: classify the centred card, then continue, re-localise or stop."""
        self._state = State.RECOGNISE
        match = self.classify(obs)
        if match is None:
            where = f" where {expected!r} was expected" if expected else ""
            raise _Stop("unrecognised_landmark",
                        f"the landmark under the robot was rejected by the classifier{where}")
        symbol = str(match.symbol)
        try:
            lm = self._landmark(symbol)
        except KeyError:
            raise _Stop("unknown_landmark",
                        f"recognised landmark {symbol!r} is not on the route map") from None
        alpha = observation_alpha(obs)
        if expected is not None and symbol != expected:
            gap = float(np.hypot(*(self._p_est - np.array([lm.x_m, lm.y_m]))))
            if gap > self.gp.relocalise_radius_m:
                raise _Stop(
                    "unexpected_landmark",
                    f"found landmark {symbol!r} where {expected!r} was expected; its map "
                    f"position is {gap:.2f} m from the dead-reckoned position "
                    f"(more than {self.gp.relocalise_radius_m:.2f} m)",
                )
            self._event("relocalised", f"relocalised at {symbol} (expected {expected})", symbol,
                        detail=f"dead-reckoning gap {gap:.3f} m", snapshot=False)
        self._current = symbol
        self._theta_est = wrap_angle(lm.phi_rad - alpha)  # theta = phi_i - alpha (section 4.1)
        self._p_est = np.array([lm.x_m, lm.y_m])
        self._visited.append(symbol)
        dist = getattr(match, "distance", math.nan)
        self._event("recognised", f"recognised {symbol}", symbol,
                    detail=f"template distance {float(dist):.4g}", snapshot=False)
        return symbol

    # -- MOVE ------------------------------------------------------------------------
    def _leg(self, current: str, nxt: str, theta_g: float):
        """MOVE: eq. (10) travel until the next card is detected (sections 4.1-4.2).

        Returns the observation of the detected card and the track of the
        current card if it has not left the image yet (short legs).

        References
        ----------
        Shih & Ku (2016), eqs. (9)-(10), sections 4.1 and 4.2.
        """
        self._state = State.MOVE
        rates = tuple(float(r) for r in heading_wheel_rates(
            theta_g, self._theta_est, self.params, self.v_m_s))  # eq. (10)
        a = theta_g - self._theta_est
        u = np.array([math.cos(a), math.sin(a)])  # travel direction in the robot frame, eq. (9)
        u_world = np.array([math.cos(theta_g), math.sin(theta_g)])
        lm_c, lm_n = self._landmark(current), self._landmark(nxt)
        leg_m = float(math.hypot(lm_n.x_m - lm_c.x_m, lm_n.y_m - lm_c.y_m))
        budget_m = self.gp.travel_budget_factor * leg_m + self.gp.travel_budget_margin_m
        gate = self.gp.track_gate_m
        steady_tol = self.gp.arrive_steady_tol_m

        cur_obs = _nearest_to_centre(self._obs)
        cur = None
        if cur_obs is not None:
            cur = _Track(observation_centre(cur_obs))
            cur.update(cur_obs)
        left = cur is None
        cand: _Track | None = None
        moves_logged = False
        attended = cur_obs
        travelled = 0.0
        max_frames = int(math.ceil(budget_m / (self.v_m_s * self.params.frame_period_s))) + 2
        for _ in range(max_frames):
            t0 = self._t
            self._tick(attended, rates)
            step_m = self.v_m_s * (self._t - t0)
            travelled += step_m
            self._travelled += step_m
            self._p_est = self._p_est + step_m * u_world
            shift = step_m * u  # ceiling points move by -shift in the robot frame
            attended = None
            free = list(self._obs)
            # section 4.1: the current card moves away (||RF||_1 grows), then is gone
            if not left:
                o = _associate(free, cur.centre - shift, gate)
                if o is not None:
                    free.remove(o)
                    cur.update(o)
                    attended = o
                else:
                    left = True
                    self._leaves(cur, current)
            # section 4.2: new feature points, ||RF||_1 shrinking, d steady, card complete
            cand_obs = None
            if cand is not None:
                cand_obs = _associate(free, cand.centre - shift, gate)
                if cand_obs is None:
                    cand = None  # the card passed by or vanished: wait for another
            if cand is None:
                cand_obs = _ahead(free, u)
                if cand_obs is not None:
                    cand = _Track(observation_centre(cand_obs), steady_tol)
                    if not moves_logged:
                        self._event("moves", f"moves {current}->{nxt}", nxt,
                                    detail="new feature points show up")
                        moves_logged = True
            if cand is not None:
                cand.update(cand_obs)
                attended = cand_obs
                approaching = len(cand.n1) >= 2 and cand.n1[-1] < cand.n1[-2]
                if (cand.complete[-1] and approaching
                        and cand.steady >= self.gp.arrive_steady_frames):
                    self._event("arrives", f"arrives {nxt}", nxt,
                                detail="||RF||_1 shrinking and d = ||RF - RB||_1 steady")
                    return cand_obs, (None if left else cur)
            if travelled >= budget_m:
                break
        self._log(attended, (0.0, 0.0, 0.0))
        raise _Stop(
            "lost",
            f"leg {current}->{nxt} found no landmark within its travel budget of "
            f"{budget_m:.2f} m ({self.gp.travel_budget_factor:g} x {leg_m:.2f} m + "
            f"{self.gp.travel_budget_margin_m:g} m)",
        )

    # -- the mission -------------------------------------------------------------------
    def run(self, target: str, progress: Callable[[float], None] | None = None) -> GuidanceResult:
        """Guide the robot from the landmark in view at power-up to ``target``.

        Parameters
        ----------
        target : str
            Target landmark symbol (must be on the route map).
        progress : callable, optional
            Called with the simulated time (s) after every travel frame.

        Returns
        -------
        GuidanceResult
            Failure is an outcome (``reached`` False and a ``reason``), not an
            exception.

        Raises
        ------
        KeyError
            If ``target`` is not a landmark of the route map.

        References
        ----------
        Shih & Ku (2016), section 4, Figure 6; section 5.3, Figure 13.
        """
        self._landmark(target)  # KeyError for an unknown target, before anything moves
        self._reset()
        self._progress = progress
        reason, detail = "reached", ""
        try:
            self._mission(target)
        except _Stop as stop:
            reason, detail = stop.reason, stop.detail
            self._event("stop", f"stop: {reason}", self._current, detail=detail)
        self._state = State.WAIT
        self._log(_nearest_to_centre(self._obs), (0.0, 0.0, 0.0))
        return GuidanceResult(
            reached=reason == "reached",
            reason=reason,
            detail=detail,
            visited=tuple(self._visited),
            current=self._current,
            theta_est_rad=float(self._theta_est),
            events=tuple(self._events),
            snapshots=tuple(self._snapshots),
            log=self._build_log(),
            travelled_m=float(self._travelled),
        )

    def _mission(self, target: str) -> None:
        zero = (0.0, 0.0, 0.0)
        # WAIT at power-up: a landmark must be in view (the paper's requirement)
        self._state = State.WAIT
        self._take(self.robot.step_frame(zero))
        for _ in range(self.gp.startup_max_frames - 1):
            if self._obs:
                break
            self._tick(None, zero)
        if not self._obs:
            raise _Stop("no_landmark_at_startup",
                        "no landmark is in the camera's view at power-up (the paper requires one)")
        obs = self._servo()
        current = self._recognise(obs, None)
        self._state = State.WAIT
        self._event("start", f"start at {current}", current)
        for _ in range(self.gp.max_legs):
            if current == target:
                self._event("final", f"final at {current}", current)
                return
            try:
                nxt, theta_g = self.route_map.next_hop(current, target)
            except (KeyError, ValueError) as exc:
                raise _Stop("no_route", f"no route from {current!r} to {target!r}: {exc}") from None
            nxt = str(nxt)
            detected, still_in_view = self._leg(current, nxt, float(theta_g))
            obs = self._servo(detected, still_in_view, current)
            current = self._recognise(obs, nxt)
        raise _Stop("too_many_legs", f"target {target!r} not reached in {self.gp.max_legs} legs")

    def _build_log(self) -> GuidanceLog:
        rows = self._rows
        n = len(rows)
        arr = np.array([r[:11] for r in rows], dtype=float).reshape(n, 11)
        return GuidanceLog(
            frame_index=arr[:, 0].astype(np.int64),
            t_s=arr[:, 1].copy(),
            state=arr[:, 2].astype(np.int64),
            n_observations=arr[:, 3].astype(np.int64),
            F_robot=arr[:, 4:6].copy(),
            B_robot=arr[:, 6:8].copy(),
            wheel_rates_rad_s=arr[:, 8:11].copy(),
            complete=np.array([bool(r[11]) for r in rows], dtype=bool),
        )


# -- helpers ------------------------------------------------------------------------
def map_landmark(route_map, symbol: str):
    """The route map's landmark ``symbol`` (KeyError naming it if absent).

    Works with :class:`ceilnav.routemap.RouteMap` (``landmark(symbol)``) and with
    any object whose ``landmarks`` is a dict by symbol or a sequence of landmarks.
    """
    getter = getattr(route_map, "landmark", None)
    if callable(getter):
        try:
            return getter(symbol)
        except (KeyError, ValueError) as exc:
            raise KeyError(str(exc.args[0]) if exc.args else f"no landmark {symbol!r}") from None
    lms = route_map.landmarks
    if isinstance(lms, dict):
        if symbol in lms:
            return lms[symbol]
    else:
        for lm in lms:
            if lm.symbol == symbol:
                return lm
    raise KeyError(f"landmark {symbol!r} is not on the route map")


def _nearest_to_centre(observations):
    """The observation nearest the robot origin, complete cards first (None if none)."""
    best, best_key = None, None
    for o in observations:
        c = observation_centre(o)
        key = (not _complete(o), float(c[0] * c[0] + c[1] * c[1]))
        if best_key is None or key < best_key:
            best, best_key = o, key
    return best


def _associate(observations, predicted: np.ndarray, gate_m: float):
    """The observation whose centre is nearest ``predicted``, within ``gate_m`` (or None)."""
    best, best_d = None, gate_m
    for o in observations:
        c = observation_centre(o)
        dd = float(math.hypot(c[0] - predicted[0], c[1] - predicted[1]))
        if dd <= best_d:
            best, best_d = o, dd
    return best


def _ahead(observations, u: np.ndarray):
    """A card ahead of the robot along the travel direction ``u`` (the nearest one)."""
    best, best_d = None, math.inf
    for o in observations:
        c = observation_centre(o)
        if c[0] * u[0] + c[1] * u[1] <= 0.0:
            continue
        dd = float(math.hypot(c[0], c[1]))
        if dd < best_d:
            best, best_d = o, dd
    return best


def _move_rates(move: StepMove, params: RobotParams) -> np.ndarray:
    """Mean wheel rates (rad/s) of a step move, for the log (eq. 13)."""
    if move.cycles == 0:
        return np.zeros(3)
    return move.wheel_increments_rad(params) / move.duration_s


def default_observer(params: RobotParams) -> Callable[[np.ndarray], Sequence[Any]]:
    """The package's vision as ``observe(image) -> observations``.

    A :class:`ceilnav.vision.Tracker`: the cards' boxes are carried from frame
    to frame and the whole frame is searched again once a second (the paper's
    tracking stage, section 5.1).
    """
    from .vision import Tracker

    return Tracker(params).update


def default_classifier(params: RobotParams | None = None) -> Callable[[Any], Any]:
    """The package's default template table as ``classify(observation) -> match or None``.

    :func:`ceilnav.recognition.default_table`: nearest neighbour over the
    feature points of the package's cards, with rejection (section 4.2).
    """
    from .recognition import default_table

    return default_table(params).classify
