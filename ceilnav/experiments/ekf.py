"""The EKF study: pure landmark guidance against EKF-aided guidance, one leg at a time.

Issue 10 asks what odometry, a gyro and a compass buy the paper's guidance.
:func:`leg_trial` drives one leg of length ``leg_m`` in the physics sandbox
(:class:`ceilnav.sim.physics.PhysicsSimulator`), camera and vision in the
loop, from under a card to the next, with wheel-radius errors drawn from the
trial's ``rng``, by one of :data:`METHODS`:

``"paper"``
    Dead reckoning reset at every card, the route map's heading held
    between cards (the paper).
``"ekf"``
    :class:`ceilnav.estimation.EkfEstimator` on the commanded steps, updated
    from every card in view, steering to the next card's map position
    (``GuidanceParams(steer_to_card=True)``).
``"ekf+gyro"``, ``"ekf+gyro+compass"``
    The same with a :class:`ceilnav.sim.sensors.Gyro` (and a
    :class:`ceilnav.sim.sensors.Compass`) on the robot and in the filter.

:func:`camera_check` drives one case of :func:`leg_trial` twice, camera in the
loop and by the batched fast path of :mod:`ceilnav.experiments.ekf_chart`, for
notebook 06's comparison.

:func:`consistency_run` is one run of the NEES/NIS Monte Carlo on the
kinematic simulator with known noise (the odometry the filter sees carries
exactly its assumed wheel noise; cards are observed as ``h + noise``).
Functions return plain records and never plot (:mod:`ceilnav.figures.estimation`
draws them); they run on :func:`ceilnav.studies.run_trials`.

References
----------
.. [1] Shih & Ku (2016), section 4, section 6 (future work: odometer and compass).
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ..estimation import EkfEstimator, EkfParams
from ..frames import wrap_angle
from ..guidance import GuidanceParams
from ..kinematics import heading_wheel_rates
from ..landmarks import Landmark
from ..measurement import fb_robot
from ..sim import KinematicSimulator
from ..sim.sensors import Compass, Gyro

__all__ = ["METHODS", "LegConfig", "leg_trial", "method_setup", "consistency_run",
           "ConsistencyRun", "CONSISTENCY_CARDS", "bench_ekf", "camera_check",
           "VISION_MEASURED_FB_SD_M"]

#: The guidance methods compared, in order.
METHODS = ("paper", "ekf", "ekf+gyro", "ekf+gyro+compass")


@dataclass(frozen=True)
class LegConfig:
    """One leg of the study.

    Parameters
    ----------
    method : str
        One of :data:`METHODS`.
    leg_m : float
        Distance between the two cards (m).
    radius_error_sd : float
        Standard deviation of each wheel's relative radius error (0.02 = 2 %),
        drawn per trial: what the wheels' odometry cannot see.
    case_seed : int or None
        With a number, the leg and the robot are drawn from
        ``default_rng(case_seed)`` instead of the trial's ``rng``: configs
        that differ only in ``method`` then drive the same case.
    """

    method: str
    leg_m: float
    radius_error_sd: float = 0.02
    case_seed: int | None = None

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"LegConfig.method must be one of {METHODS}, got {self.method!r}")
        if not (math.isfinite(self.leg_m) and 0.2 <= self.leg_m <= 10.0):
            raise ValueError(f"LegConfig.leg_m must be in [0.2, 10] m, got {self.leg_m!r}")
        if not (math.isfinite(self.radius_error_sd) and 0 <= self.radius_error_sd <= 0.05):
            raise ValueError("LegConfig.radius_error_sd must be in [0, 0.05], got "
                             f"{self.radius_error_sd!r}")


def method_setup(method: str, params=None):
    """``(sensors, estimator or None, GuidanceParams or None)`` of a method of :data:`METHODS`."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "paper":
        return (), None, None
    sensors = tuple(m for m, on in ((Gyro(), "gyro" in method), (Compass(), "compass" in method))
                    if on)
    gyro = next((m for m in sensors if isinstance(m, Gyro)), None)
    compass = next((m for m in sensors if isinstance(m, Compass)), None)
    return (sensors, EkfEstimator(params, gyro=gyro, compass=compass),
            GuidanceParams(steer_to_card=True))


def leg_trial(config: LegConfig, rng: np.random.Generator, *, keep_result: bool = False) -> dict:
    """Drive one leg in the physics sandbox with the camera in the loop; a plain record.

    The leg's direction, both cards' orientations, the wheel-radius errors
    and the mission seed are drawn from ``rng`` (or from ``config.case_seed``);
    the method does not change the draws, so the same seed gives every method
    the same robot and the same leg.

    Returns
    -------
    dict
        ``method``, ``leg_m``, ``reached``, ``reason``, ``time_s``,
        ``final_position_error_m``, ``path_length_m`` (and, with ``keep_result``,
        ``"_result"``: the :class:`ceilnav.mission.MissionResult`).
    """
    from ..mission import run_mission
    from ..routemap import MapWarning, RouteMap
    from ..sim.physics import BodyParams, PhysicsSimulator

    if config.case_seed is not None:
        rng = np.random.default_rng(config.case_seed)
    direction = float(rng.uniform(-math.pi, math.pi))
    phi_a, phi_b = (float(v) for v in rng.uniform(0.0, 2 * math.pi, 2))
    err = tuple(float(v) for v in np.clip(rng.normal(0.0, config.radius_error_sd, 3), -0.2, 0.2))
    seed = int(rng.integers(2 ** 62))
    a = Landmark("2", 0.0, 0.0, phi_a)
    b = Landmark("1", config.leg_m * math.cos(direction), config.leg_m * math.sin(direction),
                 phi_b)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MapWarning)
        rm = RouteMap.from_links([a, b], [("2", "1")])
    sensors, estimator, gp = method_setup(config.method)
    sim = functools.partial(PhysicsSimulator, body=BodyParams(wheel_radius_error=err),
                            sensors=sensors or None)
    res = run_mission(rm, "2", "1", seed=seed, simulator=sim, estimator=estimator, guidance=gp)
    out = {"method": config.method, "leg_m": config.leg_m, "reached": bool(res.reached),
           "reason": res.reason, "time_s": float(res.time_s),
           "final_position_error_m": float(res.final_position_error_m),
           "path_length_m": float(res.path_length_m)}
    if keep_result:
        out["_result"] = res
    return out


# -- consistency -----------------------------------------------------------------------
#: Cards 0.5 m apart along the x axis, each turned differently (the consistency runs).
CONSISTENCY_CARDS = tuple(Landmark(str(i), 0.5 * i, 0.0, 0.3 * i) for i in range(6))


@dataclass
class _Frame:
    time_s: float
    commanded_steps: np.ndarray
    readings: dict = field(default_factory=dict)


@dataclass
class _Obs:
    F: np.ndarray
    B: np.ndarray
    complete: bool = True


@dataclass(frozen=True)
class ConsistencyRun:
    """One NEES/NIS run: per frame, the NEES of the pose; per accepted card update, its NIS."""

    t_s: np.ndarray
    nees: np.ndarray
    nis: np.ndarray


def consistency_run(seed: int, ekf: EkfParams, gyro: Gyro | None = None,
                    n_frames: int = 90, view_m=(0.2, 0.12)) -> ConsistencyRun:
    """One run of the consistency Monte Carlo on the kinematic simulator with known noise.

    The truth is :class:`ceilnav.sim.KinematicSimulator` driven along +x
    by eq. (10) from the estimate; the filter sees the commanded steps with
    its own assumed wheel noise added (``wheel_noise_frac`` of every
    increment) and every card of :data:`CONSISTENCY_CARDS` within ``view_m``
    of the robot as ``h(true pose) + N(0, fb_noise_m^2)``.

    References
    ----------
    Shih & Ku (2016), eqs. (1), (3), (5), (10).
    """
    rng = np.random.default_rng(seed)
    sim = KinematicSimulator(None, None, (0.0, 0.0, 0.1), rng,
                             sensors=(gyro,) if gyro else None)
    est = EkfEstimator(sim.params, ekf, gyro=gyro)
    fr = sim.step_frame([0, 0, 0])
    prev = fr.commanded_steps.astype(float)
    noisy = prev.copy()
    est.predict(_Frame(fr.time_s, noisy.copy(), dict(fr.readings)))
    z = fb_robot(sim.pose_world, CONSISTENCY_CARDS[0]) + rng.normal(0, ekf.fb_noise_m, 4)
    est.correct(_Obs(z[:2], z[2:]), CONSISTENCY_CARDS[0])
    ts, nees, nis = [], [], []
    for _ in range(n_frames):
        rates = heading_wheel_rates(0.0, float(est.pose[2]), sim.params, 0.1)
        fr = sim.step_frame(rates)
        d = fr.commanded_steps.astype(float) - prev
        prev = fr.commanded_steps.astype(float)
        noisy += d + rng.standard_normal(3) * ekf.wheel_noise_frac * np.abs(d)
        est.predict(_Frame(fr.time_s, noisy.copy(), dict(fr.readings)))
        p = sim.pose_world
        seen = []
        for lm in CONSISTENCY_CARDS:
            h = fb_robot(p, lm)
            if abs(h[0]) < view_m[0] and abs(h[1]) < view_m[1]:
                zz = h + rng.normal(0, ekf.fb_noise_m, 4)
                seen.append(_Obs(zz[:2], zz[2:]))
        nis += [r.nis for r in est.correct_in_view(seen, CONSISTENCY_CARDS) if r.accepted]
        e = est.pose - p
        e[2] = wrap_angle(e[2])
        ts.append(fr.time_s)
        nees.append(float(e @ np.linalg.solve(est.covariance, e)))
    return ConsistencyRun(np.array(ts), np.array(nees), np.array(nis))


def bench_ekf(n_frames: int = 400, gyro: bool = True) -> dict:
    """Cost of the EKF per camera frame: predict (with gyro samples) and one card update.

    Frames and observations are made beforehand on the kinematic simulator, so
    only the filter is timed (wall clock, ``time.perf_counter``).

    Returns
    -------
    dict
        ``predict_us``, ``update_us`` (one card in view, association over the
        cards of :data:`CONSISTENCY_CARDS`), ``frames``.
    """
    import time

    g = Gyro() if gyro else None
    sim = KinematicSimulator(None, None, (0.0, 0.0, 0.1), np.random.default_rng(0),
                             sensors=(g,) if g else None)
    frames = [sim.step_frame([0, 0, 0])]
    poses = [sim.pose_world]
    for _ in range(n_frames):
        frames.append(sim.step_frame(heading_wheel_rates(0.0, 0.1, sim.params, 0.1)))
        poses.append(sim.pose_world)
    obs = []
    for p in poses[1:]:
        lm = min(CONSISTENCY_CARDS, key=lambda m: math.hypot(m.x_m - p[0], m.y_m - p[1]))
        zz = fb_robot(p, lm)
        obs.append([_Obs(zz[:2], zz[2:])])
    z = fb_robot(poses[0], CONSISTENCY_CARDS[0])
    for _ in range(2):  # the first pass warms up (lazy imports inside filterpy / scipy)
        est = EkfEstimator(sim.params, gyro=g)
        est.predict(frames[0])
        est.correct(_Obs(z[:2], z[2:]), CONSISTENCY_CARDS[0])
        t_pred = t_upd = 0.0
        for fr, seen in zip(frames[1:], obs, strict=True):
            t0 = time.perf_counter()
            est.predict(fr)
            t1 = time.perf_counter()
            est.correct_in_view(seen, CONSISTENCY_CARDS)
            t2 = time.perf_counter()
            t_pred += t1 - t0
            t_upd += t2 - t1
    return {"predict_us": 1e6 * t_pred / n_frames, "update_us": 1e6 * t_upd / n_frames,
            "frames": n_frames}


# -- the fast path against the camera ------------------------------------------------------
#: Noise of the vision's F and B (m, sd per coordinate) measured on rendered frames of the
#: paper's camera (:class:`ceilnav.estimation.EkfParams`): the fast path's noise in
#: :func:`camera_check`, which compares it with the camera in the loop.
VISION_MEASURED_FB_SD_M = 1.5e-5


def camera_check(config: LegConfig, rng: np.random.Generator) -> dict:
    """One case of :func:`leg_trial` driven twice: camera and vision in the loop, and the fast
    path (:func:`ceilnav.experiments.ekf_chart.method_legs` on the same case).

    Both start under card A with the same true heading, the same wheel-radius errors and
    the same cards (installed where the map says); the fast path judges the leg by the
    geometric observer. For each: whether the next card was reached / acquired, the time
    from the leg's start to the arrival, and the signed cross-track offset of the true
    position when card B is first whole in view.

    Returns
    -------
    dict
        ``method``, ``leg_m``, ``camera_reached``, ``fast_acquired``, ``camera_time_s``,
        ``fast_time_s``, ``camera_cross_track_m``, ``fast_cross_track_m``.
    """
    from ..camera import card_whole_in_view
    from ..sim.floor import Floor
    from ..sim.physics import BodyParams
    from ..spacing import LegTrialConfig
    from .ekf_chart import LegCases, _in_card_frame, method_legs

    if config.case_seed is None:
        raise ValueError("camera_check needs a LegConfig with case_seed (the case is redrawn)")
    r = np.random.default_rng(config.case_seed)
    direction = float(r.uniform(-math.pi, math.pi))
    phi_a, phi_b = (float(v) for v in r.uniform(0.0, 2 * math.pi, 2))
    err = tuple(float(v) for v in np.clip(r.normal(0.0, config.radius_error_sd, 3), -0.2, 0.2))
    cam = leg_trial(config, rng, keep_result=True)
    res = cam.pop("_result")
    heading0 = float(res.start_pose_world[2])
    cases = LegCases((LegTrialConfig(config.leg_m),), np.array([heading0]),
                     np.array([direction]), np.array([phi_a]), np.zeros(1), np.array([phi_b]),
                     rng.normal(0.0, VISION_MEASURED_FB_SD_M, (1, 4)),
                     (BodyParams(wheel_radius_error=err),), (Floor().base,))
    (fast,) = method_legs(config.method, cases, rng, fb_sd_m=VISION_MEASURED_FB_SD_M)
    g = res.guidance
    t_start = next(e.t_s for e in g.events if e.kind == "start")
    t_arr = next((e.t_s for e in g.events if e.kind == "arrives"), math.nan)
    b_xy = np.array([[config.leg_m * math.cos(direction), config.leg_m * math.sin(direction)]])
    after = np.flatnonzero((g.log.t_s > t_start) & np.all(np.isfinite(res.truth_at_frames_world),
                                                          axis=1))
    poses = res.truth_at_frames_world[after]
    rel = _in_card_frame(np.repeat(b_xy, len(poses), 0), np.full(len(poses), phi_b), poses)
    whole = np.atleast_1d(card_whole_in_view(Landmark("1", 0.0, 0.0, 0.0), rel))
    cross = math.nan
    if whole.any():
        x, y, _ = poses[int(np.flatnonzero(whole)[0])]
        cross = -x * math.sin(direction) + y * math.cos(direction)
    return {"method": config.method, "leg_m": config.leg_m, "camera_reached": cam["reached"],
            "fast_acquired": fast.acquired, "camera_time_s": float(t_arr - t_start),
            "fast_time_s": fast.time_s, "camera_cross_track_m": float(cross),
            "fast_cross_track_m": fast.cross_track_m}
