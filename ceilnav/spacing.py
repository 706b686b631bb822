"""How far apart may the cards be? Monte Carlo of open-loop legs in the physics sandbox.

Between two cards the paper's robot drives open loop (section 4.1): it holds
the eq. (10) wheel rates for the heading it read off the last card and stops
when the next card shows up whole (section 4.2). A leg *acquires* the next card
when the card is whole in the 800 x 480 view for ``arrive_frames`` consecutive
frames (the guidance's steady-distance test) before the travel budget
``budget_factor L + budget_margin_m`` of :class:`ceilnav.guidance.GuidanceParams`
runs out.

One trial (:func:`leg_trial`) draws what differs from leg to leg -- the heading
error left by the last card (vision's alpha plus the card's installation error,
``N(0, heading_sigma_rad)``), the robot's heading relative to its travel
direction (uniform: the paper's robot does not turn), and the imperfection at
the configured level (per-wheel radius and mounting errors uniform in
``+-level``, a payload of ``level`` kg at a random point within 0.1 m, carpet
drift of ``level`` in a random direction, or a floor of friction ``level``)
-- and drives the leg through :class:`ceilnav.sim.physics.PhysicsSimulator`.
The camera is not rendered: the frames' true poses are tested with
:func:`ceilnav.camera.card_whole_in_view` (the "geometric observer");
:func:`observer_check` checks it against rendering and vision.

:func:`spacing_study` runs the trials on :func:`ceilnav.studies.run_trials`
(any executor); :func:`acquisition_table` gives the success rate with Wilson
95 % intervals per cell and :func:`max_spacing_m` the design chart's number:
the longest leg whose lower confidence bound is at least 99 %.

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2 (eqs. 9-10) and 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from .landmarks import Landmark
from .robot import RobotParams

__all__ = [
    "IMPERFECTIONS",
    "LegTrialConfig",
    "LegRecord",
    "LegBatch",
    "ObserverCheck",
    "leg_trial",
    "leg_batch",
    "observer_check",
    "spacing_configs",
    "spacing_study",
    "wilson_interval",
    "AcquisitionCell",
    "acquisition_table",
    "max_spacing_m",
    "bench_legs",
]

#: What a trial may vary, and the unit of its level.
IMPERFECTIONS = {
    "none": "-",
    "radius": "relative radius error per wheel (uniform +-level)",
    "mounting": "mounting-angle error per wheel, rad (uniform +-level)",
    "payload": "payload mass, kg, at a random point within 0.1 m of the centre",
    "drift": "carpet drift, m per m rolled, in a random direction",
    "friction": "floor friction coefficient mu (the floor's other properties kept)",
}

_FLOORS = ("tile", "carpet", "wet", "ice")


@dataclass(frozen=True)
class LegTrialConfig:
    """One cell of the study: a leg length, a floor, an imperfection and its level.

    Parameters
    ----------
    leg_m : float
        Distance between the two cards, 0.2-20 m.
    floor : str
        A floor preset of :class:`ceilnav.sim.physics.Floor` (tile, carpet, wet, ice).
    imperfection : str
        A key of :data:`IMPERFECTIONS`.
    level : float
        Its level (see :data:`IMPERFECTIONS`); 0 for ``"none"``.
    heading_sigma_rad : float
        Standard deviation of the heading error the last card leaves
        (default 0.5 deg: alpha's 0.2 deg plus a card stuck up by eye).
    profile : str
        ``"rectangular"`` (the paper's) or ``"trapezoidal"`` (0.5 m/s^2) for the
        start of the leg.
    arrive_frames : int
        Consecutive frames with the card whole that count as acquired.
    """

    leg_m: float
    floor: str = "tile"
    imperfection: str = "none"
    level: float = 0.0
    heading_sigma_rad: float = math.radians(0.5)
    profile: str = "rectangular"
    arrive_frames: int = 2

    def __post_init__(self) -> None:
        if not (isinstance(self.leg_m, (int, float)) and 0.2 <= self.leg_m <= 20.0):
            raise ValueError(f"leg_m must be a length in [0.2, 20] m, got {self.leg_m!r}")
        if self.floor not in _FLOORS:
            raise ValueError(f"floor must be one of {_FLOORS}, got {self.floor!r}")
        if self.imperfection not in IMPERFECTIONS:
            raise ValueError(f"imperfection must be one of {sorted(IMPERFECTIONS)}, "
                             f"got {self.imperfection!r}")
        bounds = {"none": (0.0, 0.0), "radius": (0.0, 0.1), "mounting": (0.0, 0.1),
                  "payload": (0.0, 15.0), "drift": (0.0, 0.2), "friction": (0.0, 2.0)}
        lo, hi = bounds[self.imperfection]
        if not (isinstance(self.level, (int, float)) and lo <= self.level <= hi):
            raise ValueError(f"level of {self.imperfection!r} must be in [{lo}, {hi}] "
                             f"({IMPERFECTIONS[self.imperfection]}), got {self.level!r}")
        if not (isinstance(self.heading_sigma_rad, (int, float))
                and 0.0 <= self.heading_sigma_rad <= math.radians(10)):
            raise ValueError("heading_sigma_rad must be in [0, 10 deg], "
                             f"got {self.heading_sigma_rad!r}")
        if self.profile not in ("rectangular", "trapezoidal"):
            raise ValueError(f"profile must be 'rectangular' or 'trapezoidal', "
                             f"got {self.profile!r}")
        if not (isinstance(self.arrive_frames, int) and 1 <= self.arrive_frames <= 20):
            raise ValueError(f"arrive_frames must be an integer in [1, 20], "
                             f"got {self.arrive_frames!r}")


@dataclass(frozen=True)
class LegRecord:
    """The outcome of one trial (small and picklable).

    Attributes
    ----------
    config : LegTrialConfig
    acquired : bool
        The next card was whole for ``arrive_frames`` consecutive frames.
    frames_whole : int
        Longest run of frames with the card whole.
    cross_track_m : float
        Signed offset from the intended line after ``L / V`` of driving.
    heading_error_rad : float
        The drawn heading error.
    slip_m : float
        Total slip of the three wheels over the leg.
    """

    config: LegTrialConfig
    acquired: bool
    frames_whole: int
    cross_track_m: float
    heading_error_rad: float
    slip_m: float


def _draw_body_and_floor(config: LegTrialConfig, rng: np.random.Generator):
    from .sim.physics import BodyParams, Floor, Surface

    floor = Floor.preset(config.floor)
    body = BodyParams()
    lvl = float(config.level)
    kind = config.imperfection
    if kind == "radius":
        body = BodyParams(wheel_radius_error=tuple(rng.uniform(-lvl, lvl, 3)))
    elif kind == "mounting":
        body = BodyParams(mounting_angle_error_rad=tuple(rng.uniform(-lvl, lvl, 3)))
    elif kind == "payload":
        r, a = 0.1 * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        body = BodyParams(payload_kg=lvl, payload_offset_m=(r * math.cos(a), r * math.sin(a)))
    elif kind == "drift":
        b = floor.base
        floor = Floor(base=Surface(f"{b.name}+drift", mu=b.mu, roller_mu=b.roller_mu, drift=lvl,
                                   drift_direction_rad=float(rng.uniform(-math.pi, math.pi))))
    elif kind == "friction":
        b = floor.base
        floor = Floor(base=Surface(f"mu={lvl:g}", mu=lvl, roller_mu=b.roller_mu,
                                   drift=b.drift, drift_direction_rad=b.drift_direction_rad))
    return body, floor


def _longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for v in mask:
        run = run + 1 if v else 0
        best = max(best, run)
    return best


#: Acceleration of the trapezoidal leg start, and the length of one rate step of its ramp.
TRAPEZOID_ACCEL_M_S2 = 0.5
_RAMP_STEP_S = 0.01


def leg_trial(config: LegTrialConfig, rng: np.random.Generator,
              params: RobotParams | None = None) -> LegRecord:
    """Drive one open-loop leg in the physics sandbox and say whether it acquired the card.

    The robot starts under card A with true heading ``theta_est - delta``,
    believes ``theta_est`` and holds the eq. (10) rates for the route map's
    direction ``theta_g`` (with the trapezoidal profile it ramps them up at
    :data:`TRAPEZOID_ACCEL_M_S2` first), for the guidance's travel budget.
    The target card B lies ``leg_m`` ahead along ``theta_g``.

    A module-level function of ``(config, rng)``: the trial of
    :func:`ceilnav.studies.run_trials`.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2.
    """
    from .camera import card_whole_in_view
    from .guidance import GuidanceParams
    from .kinematics import heading_wheel_rates
    from .sim.physics import PhysicsSimulator

    p = params or RobotParams()
    body, floor, delta, psi, theta_g, target = _draw_leg(config, rng)
    theta_est = theta_g - psi
    sim = PhysicsSimulator(None, p, (0.0, 0.0, theta_est - delta), rng, body=body, floor=floor)
    v = p.max_linear_speed_m_s
    rates = heading_wheel_rates(theta_g, theta_est, p, v)
    g = GuidanceParams()
    budget_m = g.travel_budget_factor * config.leg_m + g.travel_budget_margin_m
    driven_m = 0.0
    if config.profile == "trapezoidal":
        n = max(1, math.ceil(v / TRAPEZOID_ACCEL_M_S2 / _RAMP_STEP_S))
        for k in range(1, n + 1):
            sim.drive(rates * (k / n), _RAMP_STEP_S, capture=False)
            driven_m += v * (k / n) * _RAMP_STEP_S
    sim.drive(rates, max(0.0, config.leg_m - driven_m) / v, capture=False)
    x, y, _ = sim.pose_world
    cross = -x * math.sin(theta_g) + y * math.cos(theta_g)
    sim.drive(rates, (budget_m - max(driven_m, config.leg_m)) / v, capture=False)
    log = sim.log
    whole = card_whole_in_view(target, log.pose_world[log.is_frame], p)
    run = _longest_run(np.atleast_1d(whole))
    return LegRecord(
        config=config,
        acquired=bool(run >= config.arrive_frames),
        frames_whole=int(run),
        cross_track_m=float(cross),
        heading_error_rad=delta,
        slip_m=float(sim.slip_m.sum()),
    )


def _draw_leg(config: LegTrialConfig, rng: np.random.Generator):
    """The random parts of one leg: body, floor, heading error, directions, target card."""
    body, floor = _draw_body_and_floor(config, rng)
    delta = float(np.clip(rng.normal(0.0, config.heading_sigma_rad), -1.0, 1.0))
    psi = float(rng.uniform(-math.pi, math.pi))       # travel direction in the robot frame
    theta_g = float(rng.uniform(-math.pi, math.pi))
    target = Landmark("8", config.leg_m * math.cos(theta_g), config.leg_m * math.sin(theta_g),
                      float(rng.uniform(-math.pi, math.pi)))
    return body, floor, delta, psi, theta_g, target


@dataclass(frozen=True)
class LegBatch:
    """Legs driven together by :class:`ceilnav.sim.batch.BatchOmni`, one robot per config."""

    legs: tuple[LegTrialConfig, ...]

    def __post_init__(self) -> None:
        legs = tuple(self.legs)
        if not (1 <= len(legs) <= 20_000) or not all(
                isinstance(c, LegTrialConfig) for c in legs):
            raise ValueError("legs must be 1-20000 LegTrialConfig objects")
        object.__setattr__(self, "legs", legs)


def leg_batch(batch: LegBatch, rng: np.random.Generator,
              params: RobotParams | None = None) -> tuple[LegRecord, ...]:
    """Drive a batch of legs at once (the vectorised twin of :func:`leg_trial`).

    The same draws and the same leg as :func:`leg_trial`, on
    :class:`ceilnav.sim.batch.BatchOmni` (same physics, tested against the
    pymunk sandbox) instead of one :class:`ceilnav.sim.physics.PhysicsSimulator`
    per leg. The legs may belong to different cells: all robots drive until
    the longest travel budget of the batch is spent, and each leg is judged
    only on the frames within its own budget.

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2.
    """
    from .camera import card_whole_in_view
    from .guidance import GuidanceParams
    from .kinematics import heading_wheel_rates
    from .sim.batch import BatchOmni

    p = params or RobotParams()
    legs = batch.legs
    draws = [_draw_leg(c, rng) for c in legs]
    poses = np.array([(0.0, 0.0, theta_g - psi - delta)
                      for _, _, delta, psi, theta_g, _ in draws])
    v = p.max_linear_speed_m_s
    rates = np.array([heading_wheel_rates(theta_g, theta_g - psi, p, v)
                      for _, _, _, psi, theta_g, _ in draws])
    sim = BatchOmni(p, poses, [d[0] for d in draws], [d[1].base for d in draws])
    g = GuidanceParams()
    length = np.array([c.leg_m for c in legs])
    budget = g.travel_budget_factor * length + g.travel_budget_margin_m
    trap = np.array([c.profile == "trapezoidal" for c in legs])
    # distance driven as a function of time: the ramp (trapezoidal legs), then V
    n_ramp = max(1, math.ceil(v / TRAPEZOID_ACCEL_M_S2 / _RAMP_STEP_S)) if trap.any() else 0
    ramp_m = np.where(trap, v * _RAMP_STEP_S * (n_ramp + 1) / 2.0, v * _RAMP_STEP_S * n_ramp)
    for k in range(1, n_ramp + 1):
        scale = np.where(trap, k / n_ramp, 1.0)
        sim.drive_rates(rates * scale[:, None], _RAMP_STEP_S)
    t_ramp = n_ramp * _RAMP_STEP_S
    sim.drive_rates(rates, float(max(0.0, (budget - ramp_m).max()) / v), steady=True)
    frames = sim.frames()
    times = np.asarray(sim.frame_times_s)
    slip = sim.slip_m.sum(axis=1)
    out = []
    for i, (_, _, delta, _, theta_g, target) in enumerate(draws):
        driven = ramp_m[i] + v * (times - t_ramp)
        mine = driven <= budget[i] + 1e-9
        run = _longest_run(np.atleast_1d(card_whole_in_view(target, frames[mine, i], p)))
        k = int(np.argmin(np.abs(driven - length[i])))
        cross = -frames[k, i, 0] * math.sin(theta_g) + frames[k, i, 1] * math.cos(theta_g)
        out.append(LegRecord(legs[i], bool(run >= legs[i].arrive_frames), int(run),
                             float(cross), delta, float(slip[i])))
    return tuple(out)


def spacing_configs(legs_m: Iterable[float], floors: Sequence[str] = ("tile",),
                    imperfections: Sequence[tuple[str, float]] = (("none", 0.0),),
                    trials: int = 100, **kwargs) -> list[LegTrialConfig]:
    """Every (floor, imperfection, leg) cell ``trials`` times: one config per leg, cell by cell."""
    if not (isinstance(trials, int) and 1 <= trials <= 100_000):
        raise ValueError(f"trials must be an integer in [1, 100000], got {trials!r}")
    cells = [LegTrialConfig(float(L), f, kind, float(level), **kwargs)
             for f in floors for kind, level in imperfections for L in legs_m]
    if len(cells) * trials > 5_000_000:
        raise ValueError(f"{len(cells)} cells x {trials} trials is more than 5e6 legs")
    return [c for c in cells for _ in range(trials)]


def _drifts(config: LegTrialConfig) -> bool:
    from .sim.floor import Floor

    return config.imperfection == "drift" or Floor.preset(config.floor).base.drift > 0.0


def spacing_study(legs: Sequence[LegTrialConfig], *, seed: int = 0, batch: int = 2000,
                  executor=None, workers: int | None = None,
                  progress: bool = True) -> list[LegRecord]:
    """Drive every leg, in batches of up to ``batch`` robots, on :func:`ceilnav.studies.run_trials`.

    Legs are sorted by length into batches (so that a batch drives about as long
    as its legs need; legs on drifting floors apart, since only the others reach
    the steady state that :meth:`ceilnav.sim.batch.BatchOmni.drive_rates` shortcuts);
    the records come back in the order of ``legs``. Results
    depend on ``seed`` and ``batch``, not on the executor or the worker count.
    """
    from .studies import run_trials

    if not (isinstance(batch, int) and 1 <= batch <= 20_000):
        raise ValueError(f"batch must be an integer in [1, 20000], got {batch!r}")
    legs = list(legs)
    # drifting floors have no steady state (BatchOmni's shortcut): keep them in their own batches
    order = sorted(range(len(legs)), key=lambda i: (_drifts(legs[i]), legs[i].leg_m))
    chunks = [order[k:k + batch] for k in range(0, len(order), batch)]
    out = run_trials(leg_batch, [LegBatch(tuple(legs[i] for i in c)) for c in chunks],
                     seed=seed, executor=executor, workers=workers, progress=progress)
    records: list = [None] * len(legs)
    for chunk, recs in zip(chunks, out, strict=True):
        for i, r in zip(chunk, recs, strict=True):
            records[i] = r
    return records


@dataclass(frozen=True)
class ObserverCheck:
    """One leg seen twice: by the geometric observer and by rendering plus vision.

    Attributes
    ----------
    config : LegTrialConfig
    frames : int
        Frames within the leg's travel budget.
    both, geometry_only, vision_only : int
        Frames where both call the next card whole, only the geometry does
        (e.g. a corner a fraction of a pixel inside the border), only vision does.
    acquired_geometry, acquired_vision : bool
        The leg's verdict by each (``arrive_frames`` consecutive frames).
    """

    config: LegTrialConfig
    frames: int
    both: int
    geometry_only: int
    vision_only: int
    acquired_geometry: bool
    acquired_vision: bool


def observer_check(config: LegTrialConfig, rng: np.random.Generator,
                   params: RobotParams | None = None) -> ObserverCheck:
    """Drive one leg of :func:`leg_trial` with the camera rendering and the vision in the loop.

    Every frame within the travel budget is rendered by
    :class:`ceilnav.camera.CeilingCamera` and processed by
    :func:`ceilnav.vision.observe`; "whole" for vision is an observation with
    ``complete`` set. The same frames' true poses go through
    :func:`ceilnav.camera.card_whole_in_view` (the Monte Carlo's observer).

    References
    ----------
    Shih & Ku (2016), sections 4.2 and 5.1.
    """
    from .camera import CeilingCamera, card_whole_in_view
    from .guidance import GuidanceParams
    from .kinematics import heading_wheel_rates
    from .sim.physics import PhysicsSimulator
    from .vision import observe

    p = params or RobotParams()
    body, floor, delta, psi, theta_g, target = _draw_leg(config, rng)
    theta_est = theta_g - psi
    profile = None
    sim = PhysicsSimulator(CeilingCamera([target], p), p, (0.0, 0.0, theta_est - delta), rng,
                           body=body, floor=floor, profile=profile)
    v = p.max_linear_speed_m_s
    rates = heading_wheel_rates(theta_g, theta_est, p, v)
    g = GuidanceParams()
    budget_m = g.travel_budget_factor * config.leg_m + g.travel_budget_margin_m
    frames = []
    if config.profile == "trapezoidal":
        n = max(1, math.ceil(v / TRAPEZOID_ACCEL_M_S2 / _RAMP_STEP_S))
        for k in range(1, n + 1):
            frames += sim.drive(rates * (k / n), _RAMP_STEP_S)
        budget_m -= v * _RAMP_STEP_S * (n + 1) / 2.0
    frames += sim.drive(rates, budget_m / v)
    log = sim.log
    poses = log.pose_world[log.is_frame]
    geometry = np.atleast_1d(card_whole_in_view(target, poses, p))
    seen = np.array([any(o.complete for o in observe(f.image, p)) for f in frames])
    return ObserverCheck(
        config=config, frames=len(frames), both=int(np.sum(geometry & seen)),
        geometry_only=int(np.sum(geometry & ~seen)), vision_only=int(np.sum(seen & ~geometry)),
        acquired_geometry=_longest_run(geometry) >= config.arrive_frames,
        acquired_vision=_longest_run(seen) >= config.arrive_frames,
    )


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (scipy's ``proportion_ci``)."""
    from scipy.stats import binomtest

    if n <= 0:
        raise ValueError(f"n must be >= 1, got {n!r}")
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence,
                                                          method="wilson")
    return float(ci.low), float(ci.high)


@dataclass(frozen=True)
class AcquisitionCell:
    """Success rate of one (floor, imperfection, level, profile, leg) cell with its Wilson CI."""

    floor: str
    imperfection: str
    level: float
    profile: str
    leg_m: float
    n: int
    acquired: int
    low: float
    high: float

    @property
    def rate(self) -> float:
        """Share of legs that acquired the next card."""
        return self.acquired / self.n


def acquisition_table(records: Iterable[LegRecord],
                      confidence: float = 0.95) -> list[AcquisitionCell]:
    """Group trial records by cell: counts, rate and the Wilson interval."""
    groups: dict[tuple, list[bool]] = {}
    for r in records:
        c = r.config
        groups.setdefault((c.floor, c.imperfection, c.level, c.profile, c.leg_m),
                          []).append(r.acquired)
    out = []
    for key in sorted(groups):
        hits = groups[key]
        lo, hi = wilson_interval(sum(hits), len(hits), confidence)
        out.append(AcquisitionCell(*key, n=len(hits), acquired=sum(hits), low=lo, high=hi))
    return out


def max_spacing_m(cells: Iterable[AcquisitionCell], required: float = 0.99) -> float:
    """Longest leg of a cell series (one floor/imperfection/level/profile) with every
    shorter leg's lower bound >= ``required``; 0 if even the shortest fails.
    """
    best = 0.0
    for c in sorted(cells, key=lambda c: c.leg_m):
        if c.low < required:
            break
        best = c.leg_m
    return best


def bench_legs(n_legs: int = 400, leg_m: float = 4.0, *, workers: int | None = None,
               rendered_legs: int = 3, seed: int = 0) -> dict:
    """Throughput of the leg Monte Carlo, in legs per second of wall time.

    ``geometric``: :func:`spacing_study` (the batched sandbox and the geometric
    observer) on ``workers`` processes (serial by default); ``rendered``:
    :func:`observer_check` (the pymunk sandbox with the camera rendering every
    frame and the vision reading it), serial, on ``rendered_legs`` legs.
    """
    import time

    if not (isinstance(n_legs, int) and 1 <= n_legs <= 100_000):
        raise ValueError(f"n_legs must be an integer in [1, 100000], got {n_legs!r}")
    if not (isinstance(rendered_legs, int) and 0 <= rendered_legs <= 100):
        raise ValueError(f"rendered_legs must be an integer in [0, 100], got {rendered_legs!r}")
    legs = spacing_configs([leg_m], trials=n_legs)
    per = -(-n_legs // (workers or 1))
    t0 = time.perf_counter()
    spacing_study(legs, seed=seed, batch=per, workers=workers, progress=False)
    geometric = n_legs / (time.perf_counter() - t0)
    rendered = math.nan
    if rendered_legs:
        t0 = time.perf_counter()
        for k in range(rendered_legs):
            observer_check(legs[0], np.random.default_rng([seed, k]))
        rendered = rendered_legs / (time.perf_counter() - t0)
    return {"n_legs": n_legs, "leg_m": float(leg_m), "workers": workers or 1,
            "geometric_legs_per_s": geometric, "rendered_legs_per_s": rendered}
