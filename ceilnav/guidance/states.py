"""Guidance states, stop reasons and tuning (the paper's Figure 6 and its parameters).

References
----------
.. [1] Shih & Ku (2016), section 4 (Figure 6), section 5.2.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from ..motors import MotionProfile
from ..robot import RobotParams
from ..validate import count, flag, non_negative, positive
from .search import SearchParams

__all__ = ["State", "STOP_REASONS", "PAPER_STEP_EVENTS", "GuidanceParams"]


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
    "MOVE": ("lost", "no_route", "too_many_legs", "drive_fault"),
    "ARRIVE": ("lost", "servo_failed", "drive_fault"),
    "RECOGNISE": ("unrecognised_landmark", "unknown_landmark", "unexpected_landmark"),
}

#: Event kinds whose frames make the paper's Figure 13 panels (a)-(k), in order of a leg.
PAPER_STEP_EVENTS = ("start", "leaves", "moves", "arrives", "final")


#: Upper bounds of the counts (every loop and every store of a run is bounded).
_COUNT_LIMITS = {"servo_max_iterations": (1, 100), "arrive_steady_frames": (1, 50),
                 "max_legs": (1, 1000), "startup_max_frames": (1, 100),
                 "recognise_max_frames": (1, 100), "max_snapshots": (0, 1000),
                 "servo_slowdown_max": (0, 10)}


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
        moves the card by the estimate's motion (the commanded steps, for dead
        reckoning), so the gate only has to absorb the shift of the centroid of
        a card cut by the image border.
    relocalise_radius_m : float
        An unexpected but known card is adopted as the current landmark when
        its map position is within this distance of the dead-reckoned position
        (the estimator's position); otherwise the mission stops with
        reason ``"unexpected_landmark"``.
    max_legs : int
        Upper bound on the legs of one mission (every loop has a bound), at most 1000.
    startup_max_frames : int
        Frames the start-up check may wait for a landmark observation.
    recognise_max_frames : int
        Frames RECOGNISE may classify, the robot standing still, before a
        card the classifier keeps rejecting stops the mission with reason
        ``"unrecognised_landmark"`` (the first accepted frame names it; one
        noisy frame is not the end).
    steer_to_card : bool
        False (the paper): between landmarks hold the route map's heading
        ``theta_g`` (eq. 9-10). True (estimate-aided guidance, for an
        estimator such as :class:`ceilnav.estimation.EkfEstimator` that keeps
        an estimate between cards): every frame, steer toward the next card's
        map position from the estimated position. Arrival, centring and
        recognition are the paper's either way.
    steer_hold_m : float
        With ``steer_to_card``, closer than this to the next card's map
        position the last direction is held (the bearing of a point one is
        on is undefined); 0.03 m.
    servo_slowdown_max : int
        Beyond the paper: from the third relative move at one landmark on
        (the first two did not land within ``centre_tolerance_m``), each move
        runs at half the speed of the one before, at most ``2**servo_slowdown_max``
        times slower (default 3: V/8). Slip at the start and stop of a
        rectangular profile does not shrink with the move, so on a wet floor
        the paper's servo can circle the centre; 0 keeps the paper's speed.
    max_snapshots : int
        Camera frames kept as :class:`Snapshot` (one per event, 1.15 MB each
        at 800 x 480): the first ``max_snapshots`` events keep theirs, later
        events are logged without a frame. 0 keeps none; at most 1000. The
        default, 128, keeps every snapshot of a mission of up to about 40 legs
        (the paper's mission takes 11).
    search : SearchParams or None
        Beyond the paper: ``None`` (the default) keeps the paper's behaviour,
        a mission with no card in view at power-up stops with
        ``"no_landmark_at_startup"`` and a leg that runs out of its travel
        budget with ``"lost"``. A :class:`SearchParams` makes the robot search
        for a card instead, with an expanding square spiral
        (:mod:`ceilnav.guidance.search`), and continue the mission from the
        card it finds; a known card met where another was expected is then
        adopted however far it is from the estimate (re-localised, not
        ``"unexpected_landmark"``: the card is named, the estimate is what failed).
    start_stand_s : float
        Seconds the robot stands still under the start card once it has
        recognised it, taking frames with no step commanded (an estimator with a
        gyro reads the gyro's bias there: its zero-rate update); 0, the paper,
        starts the first leg at once.

    Counts are whole numbers between 1 and a bound (100 for the per-state
    frame and move limits, 50 for ``arrive_steady_frames``, 1000 for
    ``max_legs``).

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
    recognise_max_frames: int = 5
    steer_to_card: bool = False
    steer_hold_m: float = 0.03
    max_snapshots: int = 128
    servo_slowdown_max: int = 3
    start_stand_s: float = 0.0
    search: SearchParams | None = None

    def __post_init__(self) -> None:
        flag("GuidanceParams.steer_to_card", self.steer_to_card)
        non_negative("GuidanceParams.start_stand_s", self.start_stand_s)
        if self.search is not None and not isinstance(self.search, SearchParams):
            raise ValueError(f"GuidanceParams.search must be a SearchParams or None, "
                             f"got {self.search!r}")
        if self.speed_m_s is not None:
            positive("GuidanceParams.speed_m_s", self.speed_m_s)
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
            "steer_hold_m",
        ):
            positive(f"GuidanceParams.{name}", getattr(self, name))
        for name, (lo, hi) in _COUNT_LIMITS.items():
            count(f"GuidanceParams.{name}", getattr(self, name), lo, hi, text=False)

    def travel_budget_m(self, leg_m):
        """The distance a leg of map length ``leg_m`` may travel before it is ``"lost"``.

        ``travel_budget_factor * leg_m + travel_budget_margin_m`` (1.5 L + 0.25 m);
        ``leg_m`` a float or an array of lengths (the batched legs).
        """
        return self.travel_budget_factor * leg_m + self.travel_budget_margin_m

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
