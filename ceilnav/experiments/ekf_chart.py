"""The per-method design chart: legs of the paper's and the EKF-aided guidance, many at once.

:func:`ceilnav.experiments.ekf.leg_trial` drives one leg with the camera and the
vision in the loop (about a second a leg). The design chart needs hundreds of
legs per cell, so :func:`method_legs` drives a batch of legs at once:

* the robots are :class:`ceilnav.sim.batch.BatchOmni` (the pymunk sandbox's
  physics, vectorised; pinned to it by ``tests/test_batch.py``), one frame at a
  time (its steady-state shortcut inside a frame);
* every camera frame each robot steers as ``GuidanceParams(steer_to_card=True)``
  does (:meth:`ceilnav.guidance.Guidance._leg`): toward the next card's map
  position from its own estimate, eq. (10) rates for that direction at the
  estimated heading, the last direction held within ``steer_hold_m``;
* the estimate is :class:`ceilnav.estimation.batch.BatchEkf` (the
  :class:`~ceilnav.estimation.EkfEstimator` equations over all robots, pinned to
  it by ``tests/test_ekf_batch.py``) fed the commanded steps, gyro samples and
  compass readings made from the true motion with the noise models of
  :mod:`ceilnav.sim.sensors` (:class:`BatchGyro`, :func:`compass_readings`),
  and the F and B of every card whole in view (the start card while it is, the
  next card once it is) with the vision's noise;
* a leg *acquires* the next card when it is whole in view
  (:func:`ceilnav.camera.card_whole_in_view`, the observer of
  :mod:`ceilnav.spacing`) for ``arrive_frames`` consecutive frames before the
  guidance's travel budget (on the estimate's path, as the guidance counts it)
  runs out.

The heading the start card gives
--------------------------------
As in :mod:`ceilnav.spacing` a leg starts under card A with a heading error of
standard deviation ``heading_sigma_rad`` (0.5 deg). Here it is split into what
it is made of: the card's installation error (the card is turned by
``N(0, sigma_i)`` from its map orientation: every observation of it is off the
same way) and the vision's noise (F and B with ``vision_fb_sd_m`` per
coordinate, 0.1 mm, which on card A is an alpha error of 0.19 deg per frame);
``sigma_i`` makes the two add up to ``heading_sigma_rad``. The paper's guidance
takes the heading of one frame. The EKF averages every frame in which card A
is whole, which removes the vision's share but not the installation error: the
map says where the card should be, and nothing on the robot can tell that it
is not. A gyro keeps the heading it was given (it sees turns, not where north
is); only a compass measures the heading against something outside the card.

``"paper"`` legs (constant rates: nothing in the paper's estimate changes
between cards) are driven in one segment, as in :func:`ceilnav.spacing.leg_batch`.

References
----------
.. [1] Shih & Ku (2016), eqs. (1), (3), (5), (9)-(10), sections 4.1-4.2, 6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..frames import wrap_angle
from ..landmarks import Landmark
from ..robot import RobotParams
from ..spacing import LegTrialConfig
from .ekf import METHODS

__all__ = ["VISION_FB_SD_M", "MethodLegBatch", "MethodLegRecord", "LegCases", "BatchGyro",
           "compass_readings", "draw_cases", "method_legs", "method_leg_batch",
           "install_sigma_rad", "START_SYMBOL", "TARGET_SYMBOL"]

#: Noise of each observed F, B coordinate in the fast path (m): what the EKF assumes
#: (:class:`ceilnav.estimation.EkfParams` ``fb_noise_m``), 7x the vision's measured 0.015 mm.
VISION_FB_SD_M = 1e-4
#: The cards of a leg: A (start) and B (next).
START_SYMBOL, TARGET_SYMBOL = "2", "1"


def _vision_alpha_sd_rad(fb_sd_m: float, symbol: str = START_SYMBOL) -> float:
    """Heading standard deviation of one frame's F, B at ``fb_sd_m`` (the localisation's)."""
    from ..measurement import fb_robot_jacobian

    h = fb_robot_jacobian((0.0, 0.0, 0.0), Landmark(symbol, 0.0, 0.0, 0.0))
    return float(math.sqrt(np.linalg.inv(h.T @ h)[2, 2]) * fb_sd_m)


def install_sigma_rad(heading_sigma_rad: float, fb_sd_m: float = VISION_FB_SD_M) -> float:
    """The card's installation error that, with one frame's vision noise, makes
    ``heading_sigma_rad``.
    """
    a = _vision_alpha_sd_rad(fb_sd_m)
    return math.sqrt(max(0.0, heading_sigma_rad ** 2 - a * a))


@dataclass(frozen=True)
class LegCases:
    """What differs from leg to leg, whatever the method (arrays of N legs).

    ``heading0`` is the robot's true start heading; card A's map orientation is
    ``phi_a`` and it is installed at ``phi_a + install``; card B is ``leg_m``
    along ``theta_g`` from A, turned ``phi_b``; ``z0_noise`` (N, 4) is the vision
    noise of the frame that localises; ``bodies``/``surfaces`` the robots.
    """

    configs: tuple
    heading0: np.ndarray
    theta_g: np.ndarray
    phi_a: np.ndarray
    install: np.ndarray
    phi_b: np.ndarray
    z0_noise: np.ndarray
    bodies: tuple
    surfaces: tuple
    compass_offset_rad: float = 0.0


def draw_cases(configs, rng: np.random.Generator, fb_sd_m: float = VISION_FB_SD_M,
               compass_offset_rad: float = 0.0) -> LegCases:
    """Draw the cases of ``configs`` (:class:`ceilnav.spacing.LegTrialConfig`) from ``rng``."""
    from ..spacing import _draw_body_and_floor

    cols: dict[str, list] = {k: [] for k in ("h", "g", "a", "i", "b", "z", "body", "surf")}
    for c in configs:
        body, floor = _draw_body_and_floor(c, rng)
        cols["body"].append(body)
        cols["surf"].append(floor.base)
        cols["i"].append(rng.normal(0.0, install_sigma_rad(c.heading_sigma_rad, fb_sd_m)))
        cols["h"].append(rng.uniform(-math.pi, math.pi))
        cols["g"].append(rng.uniform(-math.pi, math.pi))
        cols["a"].append(rng.uniform(-math.pi, math.pi))
        cols["b"].append(rng.uniform(-math.pi, math.pi))
        cols["z"].append(rng.normal(0.0, fb_sd_m, 4))
    arr = {k: np.array(v, dtype=float) for k, v in cols.items() if k not in ("body", "surf")}
    return LegCases(tuple(configs), arr["h"], arr["g"], arr["a"], arr["i"], arr["b"],
                    arr["z"].reshape(-1, 4), tuple(cols["body"]), tuple(cols["surf"]),
                    float(compass_offset_rad))


class BatchGyro:
    """:class:`ceilnav.sim.sensors.GyroSampler` for N robots: same grid, bias, noise, walk.

    Sample j ends at motor cycle ``floor(j f_in / rate_hz)``; its reading is the
    mean true rate over its interval plus the bias and white noise, then the
    bias walks (one ``standard_normal((N, 2))`` draw per sample: for N = 1 the
    same numbers as ``GyroSampler``). The true heading at a sample instant is
    interpolated linearly between the two camera frames around it (the batch
    keeps the poses at frames only); over a frame the samples' sum is exact up
    to the heading's curvature within the last sample interval.
    """

    def __init__(self, gyro, n: int, rng: np.random.Generator, f_in_hz: float,
                 heading0) -> None:
        self.gyro, self._rng, self._f_in = gyro, rng, float(f_in_hz)
        self._j = 1
        self._prev_cycle = 0
        self._prev_heading = np.asarray(heading0, dtype=float).reshape(n).copy()
        self.bias = np.full(n, float(gyro.bias_rad_s))

    def frame(self, c0: int, h0, c1: int, h1) -> tuple[np.ndarray, np.ndarray]:
        """Samples ending in (c0, c1], the true heading being h0 at cycle c0 and h1 at c1.

        Returns ``(rates (N, m), dt (m,))``.
        """
        g = self.gyro
        rates, dts = [], []
        while (c := math.floor(self._j * self._f_in / g.rate_hz)) <= c1:
            heading = h0 + (h1 - h0) * ((c - c0) / (c1 - c0))
            dt = (c - self._prev_cycle) / self._f_in
            nz = self._rng.standard_normal((len(self.bias), 2))
            rates.append((heading - self._prev_heading) / dt + self.bias
                         + g.noise_density_rad_s_rthz / math.sqrt(dt) * nz[:, 0])
            self.bias = self.bias + g.bias_walk_rad_s_rts * math.sqrt(dt) * nz[:, 1]
            dts.append(dt)
            self._prev_cycle, self._prev_heading = c, heading
            self._j += 1
        return np.array(rates).T.reshape(len(self.bias), -1), np.array(dts)


def compass_readings(compass, poses_world, rng: np.random.Generator,
                     offset_rad: float = 0.0) -> np.ndarray:
    """:meth:`ceilnav.sim.sensors.CompassSampler.read` for N poses (one draw per robot):
    true heading + the disturbance at the true position (+ ``offset_rad``) + noise, wrapped.
    """
    p = np.asarray(poses_world, dtype=float)
    off = np.full(len(p), float(offset_rad))
    for z in compass.disturbances:
        cx, cy = z.centre_world
        off += np.where(np.hypot(p[:, 0] - cx, p[:, 1] - cy) <= z.radius_m, z.offset_rad, 0.0)
    return wrap_angle(p[:, 2] + off + compass.noise_rad * rng.standard_normal(len(p)))


@dataclass(frozen=True)
class MethodLegRecord:
    """The outcome of one leg of one method (small and picklable).

    Attributes
    ----------
    config : LegTrialConfig
    method : str
    acquired : bool
    frames_whole : int
        Longest run of frames with the next card whole (within the budget).
    time_s : float
        Time from the start to the acquisition (NaN if not acquired).
    cross_track_m : float
        Signed offset of the true position from the line A -> B when card B is first whole
        in view (after ``L / V`` of driving if it never is).
    wheel_travel_m : float
        Rim travel commanded to the three wheels until the acquisition (or the end).
    heading_error_rad : float
        True minus estimated heading at the start (what card A and vision left).
    """

    config: LegTrialConfig
    method: str
    acquired: bool
    frames_whole: int
    time_s: float
    cross_track_m: float
    wheel_travel_m: float
    heading_error_rad: float


@dataclass(frozen=True)
class MethodLegBatch:
    """Legs of one method driven together; ``case_seed`` draws the cases (the same for every
    method), the trial's ``rng`` the sensor noise.
    """

    method: str
    legs: tuple
    case_seed: int
    fb_sd_m: float = VISION_FB_SD_M
    compass_offset_rad: float = 0.0

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        legs = tuple(self.legs)
        if not (1 <= len(legs) <= 20_000) or not all(isinstance(c, LegTrialConfig)
                                                      for c in legs):
            raise ValueError("legs must be 1-20000 ceilnav.spacing.LegTrialConfig objects")
        if any(c.leg_m < 1.0 for c in legs):
            raise ValueError("legs must be at least 1 m (both cards are never in view together)")
        if any(c.profile != "rectangular" for c in legs):
            raise ValueError("the EKF legs use the paper's rectangular profile")
        object.__setattr__(self, "legs", legs)


def method_leg_batch(batch: MethodLegBatch, rng: np.random.Generator,
                     params: RobotParams | None = None) -> tuple[MethodLegRecord, ...]:
    """Draw the cases of ``batch`` from ``batch.case_seed`` and drive them (a run_trials trial)."""
    cases = draw_cases(batch.legs, np.random.default_rng(batch.case_seed), batch.fb_sd_m,
                       batch.compass_offset_rad)
    return method_legs(batch.method, cases, rng, params, fb_sd_m=batch.fb_sd_m)


def _in_card_frame(card_xy, phi, poses) -> np.ndarray:
    """Robot poses (N, 3) in the frames of per-robot cards at ``card_xy`` turned ``phi``."""
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = poses[:, 0] - card_xy[:, 0], poses[:, 1] - card_xy[:, 1]
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, poses[:, 2] - phi])


def _fb_seen(canon: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """F, B (N, 4) in the robot frame of a card whose F, B are ``canon`` in its frame (eq. 1)."""
    c, s = np.cos(rel[:, 2]), np.sin(rel[:, 2])
    out = np.empty((len(rel), 4))
    for k in (0, 2):
        ax, ay = canon[k] - rel[:, 0], canon[k + 1] - rel[:, 1]
        out[:, k], out[:, k + 1] = c * ax + s * ay, -s * ax + c * ay
    return out


def _fb_world(canon: np.ndarray, xy: np.ndarray, phi: np.ndarray) -> np.ndarray:
    c, s = np.cos(phi), np.sin(phi)
    out = np.empty((len(phi), 4))
    for k in (0, 2):
        out[:, k] = xy[:, 0] + c * canon[k] - s * canon[k + 1]
        out[:, k + 1] = xy[:, 1] + s * canon[k] + c * canon[k + 1]
    return out


def method_legs(method: str, cases: LegCases, rng: np.random.Generator,
                params: RobotParams | None = None, *, fb_sd_m: float = VISION_FB_SD_M,
                ekf=None) -> tuple[MethodLegRecord, ...]:
    """Drive the legs of ``cases`` by ``method`` (one of :data:`METHODS`) on one BatchOmni.

    References
    ----------
    Shih & Ku (2016), eqs. (1), (3), (5), (9)-(10), sections 4.1-4.2.
    """
    from ..camera import card_whole_in_view
    from ..estimation.batch import BatchEkf
    from ..guidance import GuidanceParams
    from ..kinematics import heading_wheel_rates
    from ..sim.batch import BatchOmni
    from ..sim.drive import FrameClock
    from ..sim.sensors import Compass, Gyro

    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    p = params or RobotParams()
    n = len(cases.configs)
    v = p.max_linear_speed_m_s
    gp = GuidanceParams(steer_to_card=method != "paper")
    length = np.array([c.leg_m for c in cases.configs])
    budget = gp.travel_budget_factor * length + gp.travel_budget_margin_m
    arrive = np.array([c.arrive_frames for c in cases.configs])
    target_xy = np.column_stack([length * np.cos(cases.theta_g), length * np.sin(cases.theta_g)])
    zero_xy = np.zeros((n, 2))
    card_a = Landmark(START_SYMBOL, 0.0, 0.0, 0.0)
    card_b = Landmark(TARGET_SYMBOL, 0.0, 0.0, 0.0)
    canon_a = np.concatenate([card_a.F_world, card_a.B_world])
    canon_b = np.concatenate([card_b.F_world, card_b.B_world])
    start = np.column_stack([zero_xy, cases.heading0])
    # the frame that localises: card A as installed, seen with the vision's noise
    z0 = _fb_seen(canon_a, _in_card_frame(zero_xy, cases.phi_a + cases.install, start))
    z0 = z0 + cases.z0_noise
    maps_a = [Landmark(START_SYMBOL, 0.0, 0.0, float(a)) for a in cases.phi_a]
    sim = BatchOmni(p, start, list(cases.bodies), list(cases.surfaces))
    clock = FrameClock(p.frame_rate_hz, sim.f_in_hz)
    f_in, r_w = sim.f_in_hz, p.wheel_radius_m
    max_frames = int(np.max(np.ceil(budget / (v * p.frame_period_s)))) + 2
    if method == "paper":
        from ..measurement import pose_from_landmark
        from .ekf import _Obs

        est0 = np.array([pose_from_landmark(_Obs(z[:2], z[2:]), lm)
                         for z, lm in zip(z0, maps_a, strict=True)])
        rates = heading_wheel_rates(cases.theta_g, est0[:, 2], p, v)
        sim.drive_rates(rates, clock.cycle_of(max_frames) / f_in, steady=True)
        frames = sim.frames()
        travelled = v * p.frame_period_s * np.arange(1, len(frames) + 1)[:, None] * np.ones(n)
        rim = np.abs(rates).sum(axis=1) * r_w * p.frame_period_s
        wheel = np.arange(1, len(frames) + 1)[:, None] * rim[None, :]
        heading_err = wrap_angle(cases.heading0 - est0[:, 2])
    else:
        gyro = Gyro() if "gyro" in method else None
        compass = Compass() if "compass" in method else None
        est = BatchEkf(n, p, ekf, gyro=gyro, compass=compass)
        est.predict(np.zeros((n, 3)))
        est.localise(z0, maps_a)
        heading_err = wrap_angle(cases.heading0 - est.x[:, 2])
        fb_a = _fb_world(canon_a, zero_xy, cases.phi_a)
        fb_b = _fb_world(canon_b, target_xy, cases.phi_b)
        g_rng, c_rng, v_rng = rng.spawn(3)
        bg = BatchGyro(gyro, n, g_rng, f_in, cases.heading0) if gyro else None
        cmd = np.zeros((n, 3))
        theta_cmd = cases.theta_g.copy()
        travelled_now = np.zeros(n)
        wheel_now = np.zeros(n)
        done = np.zeros(n, bool)
        run = np.zeros(n, int)
        trav, wheels = [], []
        prev_pose, prev_cycle = start, 0
        spr = p.steps_per_wheel_rad
        for k in range(1, max_frames + 1):
            e = est.pose
            d = target_xy - e[:, :2]
            far = np.hypot(d[:, 0], d[:, 1]) > gp.steer_hold_m
            theta_cmd = np.where(far, np.arctan2(d[:, 1], d[:, 0]), theta_cmd)
            rates = heading_wheel_rates(theta_cmd, e[:, 2], p, v)
            fc = clock.cycle_of(k)
            sim.drive_rates(rates, (fc - sim.cycle) / f_in, steady=True)
            cmd = cmd + rates * spr * ((fc - prev_cycle) / f_in)
            wheel_now = wheel_now + np.where(done, 0.0, np.abs(rates).sum(axis=1) * r_w
                                             * (fc - prev_cycle) / f_in)
            pose = sim.frame_poses[-1]
            kw = {}
            if bg is not None:
                kw["gyro_rad_s"], kw["gyro_dt_s"] = bg.frame(prev_cycle, prev_pose[:, 2], fc,
                                                             pose[:, 2])
            if compass is not None:
                kw["compass_rad"] = compass_readings(compass, pose, c_rng,
                                                     cases.compass_offset_rad)
            e_prev = est.pose
            est.predict(cmd, **kw)
            travelled_now = travelled_now + np.hypot(*(est.pose[:, :2] - e_prev[:, :2]).T)
            rel_a = _in_card_frame(zero_xy, cases.phi_a + cases.install, pose)
            rel_b = _in_card_frame(target_xy, cases.phi_b, pose)
            seen_a = card_whole_in_view(card_a, rel_a, p)
            seen_b = card_whole_in_view(card_b, rel_b, p)
            if seen_a.any():
                z = _fb_seen(canon_a, rel_a) + v_rng.normal(0.0, fb_sd_m, (n, 4))
                est.update_fb(z, fb_a, seen_a)
            if seen_b.any():
                z = _fb_seen(canon_b, rel_b) + v_rng.normal(0.0, fb_sd_m, (n, 4))
                est.update_fb(z, fb_b, seen_b)
            trav.append(travelled_now.copy())
            wheels.append(wheel_now.copy())
            run = np.where(seen_b, run + 1, 0)
            done |= (run >= arrive) | (travelled_now >= budget)
            prev_pose, prev_cycle = pose, fc
            if done.all():
                break
        frames = sim.frames()
        travelled = np.array(trav)
        wheel = np.array(wheels)
    return _judge(cases, method, frames, travelled, wheel, budget, arrive, target_xy,
                  heading_err, p)


def _judge(cases, method, frames, travelled, wheel, budget, arrive, target_xy, heading_err, p):
    """Per leg: the frames the guidance takes (until its travel budget), the verdict and stats."""
    from ..camera import card_whole_in_view

    card_b = Landmark(TARGET_SYMBOL, 0.0, 0.0, 0.0)
    v = p.max_linear_speed_m_s
    out = []
    for i, c in enumerate(cases.configs):
        # the guidance takes frames until its travelled distance reaches the budget
        over = np.flatnonzero(travelled[:, i] >= budget[i] - 1e-12)
        last = int(over[0]) if len(over) else len(frames) - 1
        f = frames[: last + 1, i]
        rel = _in_card_frame(np.repeat(target_xy[i:i + 1], len(f), 0),
                             np.full(len(f), cases.phi_b[i]), f)
        whole = np.atleast_1d(card_whole_in_view(card_b, rel, p))
        runs = np.zeros(len(whole), int)
        r = 0
        for k, w in enumerate(whole):
            r = r + 1 if w else 0
            runs[k] = r
        hit = np.flatnonzero(runs >= arrive[i])
        acquired = bool(len(hit))
        k_end = int(hit[0]) if acquired else last
        # how far off the robot comes in: at the first frame with card B whole (before any
        # method could use it), or after L / V of driving if it never is
        k_l = min(len(frames) - 1, max(0, int(round(c.leg_m / v / p.frame_period_s)) - 1))
        if whole.any():
            k_l = int(np.flatnonzero(whole)[0])
        th = cases.theta_g[i]
        cross = -frames[k_l, i, 0] * math.sin(th) + frames[k_l, i, 1] * math.cos(th)
        out.append(MethodLegRecord(
            config=c, method=method, acquired=acquired, frames_whole=int(runs.max(initial=0)),
            time_s=float((k_end + 1) * p.frame_period_s) if acquired else math.nan,
            cross_track_m=float(cross), wheel_travel_m=float(wheel[k_end, i]),
            heading_error_rad=float(heading_err[i])))
    return tuple(out)


# -- the study --------------------------------------------------------------------------
#: The per-method study: the design-chart series (floor, imperfection, level) over leg
#: lengths, and the sweeps (one imperfection over levels at one leg length), per size;
#: "compass" is a magnetic disturbance over the whole floor (rad) on an ideal robot.
#: The smaller sizes drive only the first level of each sweep. n legs all acquired give a
#: Wilson 95 % lower bound of n / (n + 3.84): 99 % needs 380.
#: "full" is the committed figure and the README's table (``python -m ceilnav ekf-chart
#: --size full``), "ci" notebook 06 under CI, "smoke" the figure test.
METHOD_STUDY = {
    "series": (("tile", "none", 0.0), ("tile", "radius", 0.01)),
    "sweeps": {"friction": ("tile", (0.3, 0.1)), "radius": ("tile", (0.01, 0.02)),
               "mounting": ("tile", (0.01, 0.02)), "drift": ("tile", (0.01, 0.02)),
               "payload": ("tile", (5.0, 10.0)),
               "compass": ("tile", (math.radians(2.0), math.radians(5.0)))},
    "sizes": {
        "full": {"legs_m": (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0), "trials": 400,
                 "required": 0.99, "sweep_leg_m": 4.0, "sweep_trials": 200},
        "ci": {"legs_m": (2.0, 3.0), "trials": 36, "required": 0.90,
               "sweep_leg_m": 2.5, "sweep_trials": 8},
        "smoke": {"legs_m": (2.0, 3.0), "trials": 4, "required": 0.5,
                  "sweep_leg_m": 2.0, "sweep_trials": 2},
    },
    "seed": 2026,
}


def _drifts(c: LegTrialConfig) -> bool:
    from ..sim.floor import Floor

    return c.imperfection == "drift" or Floor.preset(c.floor).base.drift > 0.0


def method_study(legs, methods=METHODS, *, seed: int = 0, batch: int = 400, executor=None,
                 workers: int | None = None, progress: bool = False,
                 compass_offset_rad: float = 0.0) -> dict:
    """Drive every leg by every method on :func:`ceilnav.studies.run_trials`.

    Legs are sorted by length into batches of up to ``batch`` (drifting floors apart:
    they never reach the steady state the batch shortcuts); batch j has the case seed
    ``(seed, j)`` for every method, so the methods drive the same legs. Returns
    ``{method: [MethodLegRecord in the order of legs]}``. ``compass_offset_rad``: a
    magnetic disturbance over the whole floor (the compass reads that much more).
    """
    from ..studies import run_trials

    legs = list(legs)
    order = sorted(range(len(legs)), key=lambda i: (_drifts(legs[i]), legs[i].leg_m))
    chunks = [order[k:k + batch] for k in range(0, len(order), batch)]
    case_seeds = [int(s.generate_state(1)[0]) for s in np.random.SeedSequence(seed).spawn(
        len(chunks))]
    jobs = [MethodLegBatch(m, tuple(legs[i] for i in c), cs,
                           compass_offset_rad=compass_offset_rad)
            for m in methods for c, cs in zip(chunks, case_seeds, strict=True)]
    out = run_trials(method_leg_batch, jobs, seed=seed, executor=executor, workers=workers,
                     progress=progress)
    result: dict = {m: [None] * len(legs) for m in methods}
    for j, (job, recs) in enumerate(zip(jobs, out, strict=True)):
        for i, r in zip(chunks[j % len(chunks)], recs, strict=True):
            result[job.method][i] = r
    return result


def method_results(size: str = "full", workers: int | None = None,
                   progress: bool = False) -> dict:
    """Run :data:`METHOD_STUDY` at ``size``; a JSON-able summary.

    ``{"size", "trials", "required", "chart": {series: {method: {"cells": [...],
    "max_spacing_m"}}}, "sweeps": {kind: {level: {method: {...}}}}}``.
    """
    from ..spacing import acquisition_table, max_spacing_m, spacing_configs, wilson_interval

    st = METHOD_STUDY
    if size not in st["sizes"]:
        raise ValueError(f"size must be one of {sorted(st['sizes'])}, got {size!r}")
    sz = st["sizes"][size]
    legs = []
    for floor, kind, level in st["series"]:
        legs += spacing_configs(sz["legs_m"], floors=(floor,), imperfections=((kind, level),),
                                trials=sz["trials"])
    n_chart = len(legs)
    sweeps = {k: (f, lv if size == "full" else lv[:1]) for k, (f, lv) in st["sweeps"].items()}
    for kind, (floor, levels) in sweeps.items():
        if kind != "compass":
            legs += spacing_configs([sz["sweep_leg_m"]], floors=(floor,),
                                    imperfections=tuple((kind, lv) for lv in levels),
                                    trials=sz["sweep_trials"])
    recs = method_study(legs, seed=st["seed"], workers=workers, progress=progress)
    compass = {}
    for lv in sweeps["compass"][1]:
        legs_c = spacing_configs([sz["sweep_leg_m"]], floors=(sweeps["compass"][0],),
                                 trials=sz["sweep_trials"])
        compass[lv] = method_study(legs_c, seed=st["seed"] + 1, workers=workers,
                                   progress=progress, compass_offset_rad=lv)
    out: dict = {"size": size, "trials": sz["trials"], "sweep_trials": sz["sweep_trials"],
                 "sweep_leg_m": sz["sweep_leg_m"], "required": sz["required"],
                 "chart": {}, "sweeps": {}}
    for floor, kind, level in st["series"]:
        key = f"{floor}/{kind}/{level:g}"
        out["chart"][key] = {}
        for m in METHODS:
            mine = [r for r in recs[m][:n_chart] if (r.config.floor, r.config.imperfection,
                                                     r.config.level) == (floor, kind, level)]
            cells = acquisition_table(mine)
            out["chart"][key][m] = {
                "cells": [{"leg_m": c.leg_m, "n": c.n, "acquired": c.acquired, "low": c.low,
                           "high": c.high} for c in cells],
                "max_spacing_m": max_spacing_m(cells, sz["required"])}
    for kind, (_floor, levels) in sweeps.items():
        out["sweeps"][kind] = {}
        for lv in levels:
            row = {}
            for m in METHODS:
                mine = (compass[lv][m] if kind == "compass" else
                        [r for r in recs[m][n_chart:]
                         if (r.config.imperfection, r.config.level) == (kind, lv)])
                ok = [r for r in mine if r.acquired]
                lo, hi = wilson_interval(len(ok), len(mine))
                row[m] = {"n": len(mine), "acquired": len(ok), "low": lo, "high": hi,
                          "cross_track_rms_m": float(np.sqrt(np.mean(
                              [r.cross_track_m ** 2 for r in mine]))),
                          "time_s": float(np.mean([r.time_s for r in ok])) if ok else math.nan,
                          "wheel_travel_m": (float(np.mean([r.wheel_travel_m for r in ok]))
                                             if ok else math.nan)}
            out["sweeps"][kind][f"{lv:g}"] = row
    return out


_SWEEP_UNIT = {"friction": ("mu = {}", 1.0), "radius": ("radius +-{} %", 100.0),
               "mounting": ("mounting +-{} deg", 180.0 / math.pi),
               "drift": ("drift {} %", 100.0), "payload": ("payload {} kg", 1.0),
               "compass": ("compass off by {} deg", 180.0 / math.pi)}


def headline_table(results: dict) -> str:
    """The README's table: per method the longest spacing of each chart series, then per
    sweep level the share of legs that acquired the card and the rms cross-track error.
    """
    lines = []
    req = 100 * results["required"]
    head = "| | " + " | ".join(METHODS) + " |"
    lines += [head, "|---" * (len(METHODS) + 1) + "|"]
    for key, per in results["chart"].items():
        floor, kind, level = key.split("/")
        what = "ideal robot" if kind == "none" else f"{kind} +-{100 * float(level):g} %"
        tested = max(c["leg_m"] for c in per[METHODS[0]]["cells"])
        vals = []
        for m in METHODS:
            v = per[m]["max_spacing_m"]
            vals.append(f">= {v:g} m" if v >= tested else f"{v:g} m")
        lines.append(f"| longest spacing, {req:g} % (95 % lower bound), {floor}, {what} | "
                     + " | ".join(vals) + " |")
    for kind, levels in results["sweeps"].items():
        fmt, scale = _SWEEP_UNIT[kind]
        for lv, row in levels.items():
            name = fmt.format(f"{float(lv) * scale:.3g}")
            vals = [f"{100 * row[m]['acquired'] / row[m]['n']:.1f} % "
                    f"({1e3 * row[m]['cross_track_rms_m']:.0f} mm)" for m in METHODS]
            lines.append(f"| {results['sweep_leg_m']:g} m legs, {name}: acquired "
                         f"(rms cross-track) | " + " | ".join(vals) + " |")
    n = results["trials"]
    lines.append(f"\n{n} legs per spacing, {results['sweep_trials']} per sweep level "
                 f"(size {results['size']!r}).")
    return "\n".join(lines)
