"""The Figure 6 state machine (:class:`Guidance`), camera in the loop.

See :mod:`ceilnav.guidance` for the states and the detection rules.

References
----------
.. [1] Shih & Ku (2016), section 4 (Figure 6, eqs. (9)-(13)), sections 5.2-5.3.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from ..estimation import DeadReckoning, PoseEstimator
from ..frames import wrap_angle
from ..kinematics import heading_wheel_rates, inverse
from ..motors import StepMove, plan_move
from ..robot import RobotParams
from ..sim.base import Robot
from ..sim.walls import Footprint, bump_ahead, walls_from_map
from .centring import centre_under_card, retry_profile
from .records import Event, GuidanceLog, GuidanceResult, Search, Snapshot
from .search import clip_segment, covers_area, free_part, search_spacing_m, spiral_legs
from .states import GuidanceParams, State
from .steering import steer_to_card
from .tracking import (
    _ahead,
    _associate,
    _complete,
    _fb,
    _nearest_to_centre,
    _Track,
    default_classifier,
    default_observer,
    map_landmark,
    observation_centre,
)

__all__ = ["Guidance"]


class _Stop(Exception):
    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason
        self.detail = detail


#: The clearance a search keeps from a map's walls beyond the footprint's radius, metres.
_WALL_MARGIN_M = 0.05


class _SearchSpent(Exception):
    """The search budget ran out while driving the spiral."""


class Guidance:
    """The Figure 6 state machine, driving a robot simulator from camera frames only.

    Parameters
    ----------
    route_map : ceilnav.routemap.RouteMap
        ``next_hop(current, target) -> (next_symbol, theta_g_rad)`` and the
        landmarks' map positions and orientations ``phi_i``.
    robot : ceilnav.sim.Robot
        The robot (kinematic simulator, physics sandbox, or anything with the
        :class:`ceilnav.sim.Robot` members). Guidance calls only
        ``params``, ``time_s``, ``step_frame`` and ``move``, and uses only the
        frames; no ground truth is read.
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
    estimator : ceilnav.estimation.PoseEstimator, optional
        Where guidance believes it is: every frame taken is passed to its
        ``predict`` and every recognised landmark to its ``correct``; the wheel
        rates of eq. (10) and the predicted motion of the cards between
        frames come from its ``pose``. Default: a
        :class:`ceilnav.estimation.DeadReckoning` of the robot's params.

    Raises
    ------
    ValueError
        If ``robot`` lacks a :class:`ceilnav.sim.Robot` member, or for
        malformed parameters.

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
        estimator: PoseEstimator | None = None,
    ) -> None:
        if not isinstance(robot, Robot):
            missing = [m for m in ("params", "time_s", "step_frame", "move")
                       if not hasattr(robot, m)]
            raise ValueError(f"robot must implement ceilnav.sim.Robot (missing {missing}), "
                             f"got {robot!r}")
        self.route_map = route_map
        self.robot: Robot = robot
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
        self.estimator: PoseEstimator = (estimator if estimator is not None
                                         else DeadReckoning(self.params))
        if not isinstance(self.estimator, PoseEstimator):
            raise ValueError("estimator must implement ceilnav.estimation.PoseEstimator "
                             f"(predict, correct, pose, covariance, localised, reset), "
                             f"got {estimator!r}")
        lms = getattr(route_map, "landmarks", ())
        self._map_landmarks = tuple(lms.values() if isinstance(lms, dict) else lms)
        # a map with walls (a world file) bounds the searches made in its frame
        self._walls = walls_from_map(route_map)
        self._wall_gap_m = Footprint().radius_for(self.params) + _WALL_MARGIN_M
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
        self._theta_est = math.nan  # theta = phi_i - alpha at the last recognised landmark
        self.estimator.reset()
        self._est = self.estimator.pose  # the estimate at the current frame
        self._est_prev = self._est  # ... and at the previous one
        self._est_pred = self._est  # ... the current one before in-view updates
        self._travelled = 0.0
        self._progress: Callable[[float], None] | None = None
        self._searches: list[Search] = []
        self._bump = None  # the frame's bumper reading (a simulator with a bumper), or None

    def _take(self, frame) -> None:
        """Make ``frame`` (a ``ceilnav.sim.Frame``) the current one and observe it."""
        self._k = int(frame.index)
        self._t = float(frame.time_s)
        self._image = frame.image
        readings = getattr(frame, "readings", None) or {}
        self._bump = readings.get("bump")
        alarm = readings.get("drive_fault")  # a servo-driven robot's drive alarm outputs
        if alarm is not None and any(alarm):
            wheels = [i + 1 for i, on in enumerate(alarm) if on]
            raise _Stop("drive_fault", f"the drive alarm of wheel(s) {wheels} is on at "
                                       f"t = {self._t:.2f} s: the robot stops")
        self._obs = tuple(self.observe(frame.image)) if frame.image is not None else ()
        self._est_prev = self._est
        self._est_pred = np.asarray(self.estimator.predict(frame), dtype=float)
        self._travelled += float(math.hypot(*(self._est_pred[:2] - self._est_prev[:2])))
        self._est = self._est_pred
        # an estimator that can (the EKF) updates from every complete card in view
        in_view = getattr(self.estimator, "correct_in_view", None)
        if callable(in_view) and self._obs and self.estimator.localised:
            in_view(self._obs, self._map_landmarks)
            self._est = np.asarray(self.estimator.pose, dtype=float)

    def _carried(self, centre_robot) -> np.ndarray:
        """Where a ceiling point seen at ``centre_robot`` in the previous frame is now.

        The point is fixed in the world; the robot moved by the estimate's
        predicted change ``e_prev^-1 (+) e_now`` (eq. 1 both ways; before any
        in-view update of this frame, so a correction does not move the cards).

        References
        ----------
        Shih & Ku (2016), eq. (1).
        """
        x0, y0, t0 = self._est_prev
        x1, y1, t1 = self._est_pred
        c0, s0 = math.cos(t0), math.sin(t0)
        wx = x0 + c0 * centre_robot[0] - s0 * centre_robot[1] - x1
        wy = y0 + s0 * centre_robot[0] + c0 * centre_robot[1] - y1
        c1, s1 = math.cos(t1), math.sin(t1)
        return np.array([c1 * wx + s1 * wy, -s1 * wx + c1 * wy])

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
        cov = self.estimator.covariance
        cov = np.full(9, math.nan) if cov is None else np.asarray(cov, dtype=float).reshape(9)
        e = self._est
        self._rows.append(
            (self._k, self._t, int(self._state), len(self._obs),
             f[0], f[1], b[0], b[1], rates[0], rates[1], rates[2], e[0], e[1], e[2], *cov,
             comp, bool(self.estimator.localised))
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
        if (snapshot and self._image is not None
                and len(self._snapshots) < self.gp.max_snapshots):
            self._snapshots.append(Snapshot(ev, self._image.copy()))

    def _landmark(self, symbol: str):
        return map_landmark(self.route_map, symbol)

    # -- ARRIVE: the relative move ----------------------------------------------------
    def _servo(self, first_target=None, prev: _Track | None = None, prev_symbol: str = ""):
        """ARRIVE: relative moves of eqs. (11)-(13) until the card is centred.

        Every frame taken during a move is observed and logged; the cards are
        followed with the estimate's change from frame to frame, so the
        previous landmark (``prev``, when it has not left the image yet) is
        seen leaving.

        Returns the centred, complete observation (of the current frame).

        References
        ----------
        Shih & Ku (2016), eqs. (11)-(13).
        """
        self._state = State.ARRIVE
        gate = self.gp.track_gate_m
        zero = (0.0, 0.0, 0.0)
        prevs = [prev]  # the previous landmark's track, until it leaves the image

        def card_at(k: int):
            target = first_target if k == 0 else None
            return target if target is not None else _nearest_to_centre(self._obs)

        def move(inc, k: int, target, centre) -> None:
            profile = retry_profile(self.gp, self.params, k)
            rates = _move_rates(plan_move(inc, self.params, profile), self.params)  # log
            self._log(target, rates)
            tgt = _Track(centre)
            frames = self.robot.move(inc, profile)  # eq. (13), whole steps
            if not frames or frames[-1].time_s < self.robot.time_s:
                frames = [*frames, None]  # None: the first frame after the move
            for fr in frames:
                if fr is None:
                    self._take(self.robot.step_frame(zero))
                else:
                    self._take(fr)
                free = list(self._obs)
                predicted = self._carried(tgt.centre)
                attended = _associate(free, predicted, gate)
                if attended is not None:
                    free.remove(attended)
                    tgt.centre = observation_centre(attended)
                else:
                    tgt.centre = predicted
                if prevs[0] is not None:
                    o = _associate(free, self._carried(prevs[0].centre), gate)
                    if o is not None:
                        prevs[0].update(o)
                    else:
                        self._leaves(prevs[0], prev_symbol)
                        prevs[0] = None
                if self._t < self.robot.time_s:  # taken while moving: logged, not acted on
                    self._log(attended, rates)

        done = centre_under_card(card_at, move, self.gp, self.params)
        if done.observation is not None:
            return done.observation
        if done.lost:
            raise _Stop("lost", "the landmark went out of view during the relative move")
        tol = self.gp.centre_tolerance_m
        dist_mm = 1e3 * float(np.hypot(*done.centre_robot))
        n = self.gp.servo_max_iterations
        if done.whole == 0:
            raise _Stop(
                "servo_failed",
                f"the card was never seen whole in {done.seen} observations over {n} relative "
                f"moves (vision reports it cut by the image border or not card-shaped: "
                f"another card touching it, or a degraded image); its centre is "
                f"{dist_mm:.1f} mm away (tolerance {1e3 * tol:.1f} mm)",
            )
        raise _Stop(
            "servo_failed",
            f"the landmark centre is still {dist_mm:.1f} mm away after {n} relative moves "
            f"(tolerance {1e3 * tol:.1f} mm; the card was whole in {done.whole} of {done.seen} "
            "observations)",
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
        tries = 1
        zero = (0.0, 0.0, 0.0)
        for _ in range(self.gp.recognise_max_frames - 1):  # a rejected frame is not the end
            if match is not None:
                break
            self._tick(obs, zero)  # hold still for the next frame
            again = _nearest_to_centre(self._obs)
            if again is None or not _complete(again):
                continue
            obs = again
            match = self.classify(obs)
            tries += 1
        if match is None:
            where = f" where {expected!r} was expected" if expected else ""
            raise _Stop("unrecognised_landmark",
                        f"the landmark under the robot was rejected by the classifier in "
                        f"{tries} of {self.gp.recognise_max_frames} frames{where}")
        symbol = str(match.symbol)
        try:
            lm = self._landmark(symbol)
        except KeyError:
            raise _Stop("unknown_landmark",
                        f"recognised landmark {symbol!r} is not on the route map") from None
        if expected is not None and symbol != expected:
            gap = float(math.hypot(self._est[0] - lm.x_m, self._est[1] - lm.y_m))
            # with a search the card is adopted however far: it is named, the estimate failed
            if gap > self.gp.relocalise_radius_m and self.gp.search is None:
                raise _Stop(
                    "unexpected_landmark",
                    f"found landmark {symbol!r} where {expected!r} was expected; its map "
                    f"position is {gap:.2f} m from the dead-reckoned position "
                    f"(more than {self.gp.relocalise_radius_m:.2f} m)",
                )
            self._event("relocalised", f"relocalised at {symbol} (expected {expected})", symbol,
                        detail=f"dead-reckoning gap {gap:.3f} m", snapshot=False)
        self._current = symbol
        # theta = phi_i - alpha and the position from the landmark (section 4.1)
        self._est = np.asarray(self.estimator.correct(obs, lm), dtype=float)
        self._theta_est = float(self._est[2])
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
        lm_c, lm_n = self._landmark(current), self._landmark(nxt)
        leg_m = float(math.hypot(lm_n.x_m - lm_c.x_m, lm_n.y_m - lm_c.y_m))
        budget_m = float(self.gp.travel_budget_m(leg_m))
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
        travelled0 = self._travelled
        max_frames = int(math.ceil(budget_m / (self.v_m_s * self.params.frame_period_s))) + 2
        theta_cmd = theta_g
        for _ in range(max_frames):
            theta_est = float(self._est[2])  # eq. (10) from the estimate, every frame
            if self.estimator.localised:  # the route map's theta_g, or steered to the card
                theta_cmd = float(steer_to_card(self._est, (lm_n.x_m, lm_n.y_m), theta_cmd,
                                                self.gp)[0])
            rates = tuple(float(r) for r in heading_wheel_rates(
                theta_cmd, theta_est, self.params, self.v_m_s))
            self._tick(attended, rates)
            a = theta_cmd - float(self._est[2])
            u = np.array([math.cos(a), math.sin(a)])  # travel direction, robot frame, eq. (9)
            attended = None
            free = list(self._obs)
            # section 4.1: the current card moves away (||RF||_1 grows), then is gone
            if not left:
                o = _associate(free, self._carried(cur.centre), gate)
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
                cand_obs = _associate(free, self._carried(cand.centre), gate)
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
            if bump_ahead(self._bump, math.atan2(u[1], u[0])):
                # a wall or obstacle where the leg goes: its card is not that way
                self._log(attended, (0.0, 0.0, 0.0))
                raise _Stop(
                    "lost",
                    f"leg {current}->{nxt} ran into a wall after "
                    f"{self._travelled - travelled0:.2f} m (the bumper reported a contact "
                    "ahead)",
                )
            if self._travelled - travelled0 >= budget_m:
                break
        self._log(attended, (0.0, 0.0, 0.0))
        raise _Stop(
            "lost",
            f"leg {current}->{nxt} found no landmark within its travel budget of "
            f"{budget_m:.2f} m ({self.gp.travel_budget_factor:g} x {leg_m:.2f} m + "
            f"{self.gp.travel_budget_margin_m:g} m)",
        )

    # -- SEARCH (beyond the paper): an expanding square spiral -------------------------
    def _recover(self, current: str, nxt: str, detail: str, about_xy) -> str:
        """A lost leg: search about ``about_xy`` inside the map's walls, or its cards' box grown
        by the search's margin; the card named.
        """
        if self._walls is not None:
            seg = self._walls.segments_m
            xy = np.vstack([seg[:, :2], seg[:, 2:]])
            m = 0.0
        else:
            xy = np.array([[lm.x_m, lm.y_m] for lm in self._map_landmarks])
            m = self.gp.search.area_margin_m
        area = (*(xy.min(axis=0) - m), *(xy.max(axis=0) + m))
        found = self._search(f"leg {current}->{nxt}", about_xy, area, "lost", detail)
        if found != nxt:
            self._event("relocalised", f"relocalised at {found} (expected {nxt})", found,
                        detail="the card the search found", snapshot=False)
        return found

    def _search(self, why: str, centre_xy, area, fail_reason: str, fail_detail: str) -> str:
        """Search for a card (:mod:`ceilnav.guidance.search`), centre it, name it: its symbol.

        ``area`` ``(x0, y0, x1, y1)`` in the estimator's frame bounds the spiral
        (None: only the budget does). The search is recorded whatever its end;
        with no card found the mission stops with ``fail_reason``.

        References
        ----------
        Shih & Ku (2016), eq. (10) (the spiral's legs), eqs. (11)-(13) and section 4.2
        (the card found is centred and named).
        """
        sp = self.gp.search
        spent = sum(s.distance_m for s in self._searches)
        centre = (float(centre_xy[0]), float(centre_xy[1]))
        k0, t0, d0 = self._k, self._t, self._travelled
        obs, ended = None, "budget spent"
        if spent < sp.budget_m and len(self._searches) < sp.max_searches:
            self._state = State.MOVE
            self._event("search", f"searches ({why})", None, snapshot=False,
                        detail=f"a spiral about ({centre[0]:.3f}, {centre[1]:.3f}) m")
            obs, ended = self._spiral(np.array(centre), area, d0 + sp.budget_m - spent)
        elif spent < sp.budget_m:
            ended = "searches used up"  # SearchParams.max_searches of them
        found = None
        try:
            if obs is None:
                n = len(self._searches) + 1
                total = spent + self._travelled - d0
                raise _Stop(fail_reason,
                            f"{fail_detail}; the search found no card whole in view "
                            f"({ended}: {n} search{'es' if n > 1 else ''}, {total:.2f} m of "
                            f"the {sp.budget_m:g} m search budget)")
            self._event("found", "finds a card whole in view", None,
                        detail=f"after {self._travelled - d0:.2f} m of search")
            found = self._recognise(self._servo(obs), None)
            return found
        finally:
            self._searches.append(Search(why, centre, k0, self._k, t0, self._t,
                                         float(self._travelled - d0), ended, found))

    def _spiral(self, centre: np.ndarray, area, limit_m: float):
        """Drive to ``centre``, then the spiral's legs: ``(observation or None, how it ended)``.

        Each leg is driven along the robot's y axis (a turn in place first), so the
        view's long side sweeps across it. ``limit_m`` is the estimate's travel
        (``self._travelled``) at which the budget is spent. In the map's frame
        (``area`` given) a map's walls cut the legs short of them, and a leg whose
        start lies behind one is left out; a bumper's contact ahead ends a leg.
        """
        spacing = search_spacing_m(self.params, self.gp.search.spacing_margin_m)
        first_dir = float(self._est[2]) + math.pi / 2  # along the robot's y axis: no turn
        reach = 0.0 if area is None else math.hypot(area[2] - area[0], area[3] - area[1])
        max_legs = 4 * int(math.ceil((limit_m - self._travelled + reach) / spacing)) + 8
        corners = [centre]
        try:
            obs = _whole(self._obs)
            if obs is None:
                obs = self._drive_to(centre, limit_m)
            legs = spiral_legs(centre, first_dir, spacing)
            for _ in range(max_legs):
                if obs is not None:
                    return obs, "card in view"
                a, b, direction = next(legs)
                corners.append(b)
                part = (a, b) if area is None else free_part(
                    self._walls, self._wall_gap_m, self._est[:2], clip_segment(a, b, area))
                if part is not None:
                    obs = self._turn_by(float(wrap_angle(direction - math.pi / 2
                                                         - self._est[2])))
                    for goal in part:
                        if obs is None:
                            obs = self._drive_to(goal, limit_m)
                elif area is not None and covers_area(corners, first_dir, area):
                    return None, "area searched"
        except _SearchSpent:
            return None, "budget spent"
        return obs, ("card in view" if obs is not None else "budget spent")

    def _drive_to(self, goal_xy: np.ndarray, limit_m: float):
        """Eq. (10) travel at V to a point of the estimator's frame; a card whole in view or None.

        References
        ----------
        Shih & Ku (2016), eq. (10).
        """
        step = self.v_m_s * self.params.frame_period_s
        dist = float(np.hypot(*(goal_xy - self._est[:2])))
        for _ in range(int(math.ceil(3.0 * dist / step)) + 10):
            d = goal_xy - self._est[:2]
            if float(np.hypot(*d)) <= step:
                return None
            heading = math.atan2(d[1], d[0])
            ahead_robot = heading - float(self._est[2])  # the travel direction, robot frame
            rates = tuple(float(r) for r in heading_wheel_rates(
                heading, float(self._est[2]), self.params, self.v_m_s))
            self._tick(_nearest_to_centre(self._obs), rates)
            obs = _whole(self._obs)
            if obs is not None:
                return obs
            if self._travelled >= limit_m:
                raise _SearchSpent
            if bump_ahead(self._bump, ahead_robot):  # a wall ahead: on to the next leg
                return None
        return None

    def _turn_by(self, dtheta_rad: float):
        """Turn in place (one relative move, eq. 4 for a pure rotation); a card whole in view.

        References
        ----------
        Shih & Ku (2016), eqs. (4) and (13).
        """
        if abs(dtheta_rad) < 1e-4:
            return None
        inc = inverse((0.0, 0.0, dtheta_rad), self.params)  # wheel angles for 1 s of rotation
        rates = _move_rates(plan_move(inc, self.params, self.profile), self.params)
        self._log(_nearest_to_centre(self._obs), rates)
        frames = self.robot.move(inc, self.profile)
        if not frames or frames[-1].time_s < self.robot.time_s:
            frames = [*frames, None]  # None: the first frame after the move
        for fr in frames:
            self._take(fr if fr is not None else self.robot.step_frame((0.0, 0.0, 0.0)))
            if self._t < self.robot.time_s:  # taken while turning: logged
                self._log(_nearest_to_centre(self._obs), rates)
        return _whole(self._obs)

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
        log = self._build_log()
        return GuidanceResult(
            reached=reason == "reached",
            reason=reason,
            detail=detail,
            visited=tuple(self._visited),
            current=self._current,
            theta_est_rad=float(self._theta_est),
            events=tuple(self._events),
            snapshots=tuple(self._snapshots),
            log=log,
            travelled_m=float(self._travelled),
            pose_est_world=(log.pose_est_world[-1].copy() if self._current is not None
                            else np.full(3, math.nan)),
            searches=tuple(self._searches),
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
        if self._obs:
            current = self._recognise(self._servo(), None)
        else:
            detail = "no landmark is in the camera's view at power-up (the paper requires one)"
            if self.gp.search is None:
                raise _Stop("no_landmark_at_startup", detail)
            current = self._search("power-up", self._est[:2], None, "no_landmark_at_startup",
                                   detail)
        self._state = State.WAIT
        for _ in range(int(round(self.gp.start_stand_s * self.params.frame_rate_hz))):
            self._tick(None, zero)      # standing under the start card (a zero-rate update)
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
            lm_n = self._landmark(nxt)
            about = (lm_n.x_m, lm_n.y_m)  # a lost leg searches about the card's map position
            try:
                detected, still_in_view = self._leg(current, nxt, float(theta_g))
                about = None  # ... a card lost in the relative move, about the estimate
                obs = self._servo(detected, still_in_view, current)
            except _Stop as stop:
                if stop.reason != "lost" or self.gp.search is None:
                    raise
                current = self._recover(current, nxt, stop.detail,
                                        self._est[:2] if about is None else about)
                continue
            current = self._recognise(obs, nxt)
        raise _Stop("too_many_legs", f"target {target!r} not reached in {self.gp.max_legs} legs")

    def _build_log(self) -> GuidanceLog:
        rows = self._rows
        n = len(rows)
        arr = np.array([r[:23] for r in rows], dtype=float).reshape(n, 23)
        return GuidanceLog(
            frame_index=arr[:, 0].astype(np.int64),
            t_s=arr[:, 1].copy(),
            state=arr[:, 2].astype(np.int64),
            n_observations=arr[:, 3].astype(np.int64),
            F_robot=arr[:, 4:6].copy(),
            B_robot=arr[:, 6:8].copy(),
            wheel_rates_rad_s=arr[:, 8:11].copy(),
            pose_est_world=arr[:, 11:14].copy(),
            covariance_est=arr[:, 14:23].reshape(n, 3, 3).copy(),
            complete=np.array([bool(r[23]) for r in rows], dtype=bool),
            localised=np.array([bool(r[24]) for r in rows], dtype=bool),
        )


def _whole(observations):
    """The card whole in view nearest the robot origin (None if no card is whole)."""
    obs = _nearest_to_centre(observations)
    return obs if obs is not None and _complete(obs) else None


def _move_rates(move: StepMove, params: RobotParams) -> np.ndarray:
    """Mean wheel rates (rad/s) of a step move, for the log: its increments over its duration.

    References
    ----------
    Shih & Ku (2016), eq. (13).
    """
    if move.cycles == 0:
        return np.zeros(3)
    return move.wheel_increments_rad(params) / move.duration_s
