"""Open-loop legs driven through a simulator, and the leg study over a grid of them.

A route map's legs checked against the model are in :mod:`ceilnav.openloop.maplegs`.

References
----------
.. [1] Shih & Ku (2016), eqs. (3), (5), (9)-(10), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from ..camera import card_whole_in_view
from ..kinematics import heading_wheel_rates
from ..landmarks import Landmark
from ..robot import RobotParams
from ..sim.base import SimulatorFactory
from ..studies import run_trials
from ..validate import finite
from .model import (
    _heading_errors,
    _lengths,
    _params,
    _speed,
    allowable_miss_m,
    lateral_miss_m,
    quantisation_bound_m,
)

__all__ = [
    "longest_run",
    "LegSimulation",
    "simulate_leg",
    "LegStudy",
    "leg_study",
]


def longest_run(mask) -> int:
    """Length of the longest run of consecutive true values of a boolean sequence."""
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
    theta_g = finite("theta_g_rad", theta_g_rad)
    psi = finite("travel_dir_robot_rad", travel_dir_robot_rad)
    if landmark is not None and not isinstance(landmark, Landmark):
        raise ValueError(f"landmark must be a Landmark or None, got {landmark!r}")
    v = _speed(p, speed_m_s)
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
        run = longest_run(whole)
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


def _leg_miss_trial(config: tuple[float, float], rng: np.random.Generator, *,
                    theta_g_rad: float, travel_dir_robot_rad: float, params: RobotParams,
                    speed_m_s: float | None, simulator: SimulatorFactory | None) -> float:
    """One cell of :func:`leg_study`: the lateral miss of the leg ``config = (L, delta)``."""
    length, delta = config
    return simulate_leg(length, delta, theta_g_rad=theta_g_rad,
                        travel_dir_robot_rad=travel_dir_robot_rad, params=params,
                        speed_m_s=speed_m_s, simulator=simulator, rng=rng).lateral_miss_m


def leg_study(leg_m, heading_error_rad, *, theta_g_rad: float = 0.0,
              travel_dir_robot_rad: float = 0.0, params: RobotParams | None = None,
              speed_m_s: float | None = None,
              simulator: SimulatorFactory | None = None, seed=0, executor=None,
              workers: int | None = None, progress: bool = False) -> LegStudy:
    """Analytic and simulated lateral miss for every leg length and heading error of a grid.

    Parameters
    ----------
    leg_m : array_like, (n_L,)
        Leg lengths > 0.
    heading_error_rad : array_like, (n_d,)
        Heading errors, ``|delta| < pi/2``.
    theta_g_rad, travel_dir_robot_rad, params, speed_m_s, simulator
        As :func:`simulate_leg`. ``simulator`` must be picklable (a class or a
        module-level factory) when the legs run in other processes.
    seed : int or numpy.random.SeedSequence
        Each leg's simulator gets its own generator from
        ``SeedSequence(seed).spawn(n_L * n_d)`` (cells in row-major order); the
        kinematic simulator draws nothing, so its study does not depend on it.
    executor, workers, progress
        As :func:`ceilnav.studies.run_trials`, which runs the legs (one trial
        each): serial by default, the same records on any executor.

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
    trial = partial(_leg_miss_trial, theta_g_rad=theta_g_rad,
                    travel_dir_robot_rad=travel_dir_robot_rad, params=p, speed_m_s=speed_m_s,
                    simulator=simulator)
    cells = [(float(length), float(delta)) for length in lengths for delta in deltas]
    misses = run_trials(trial, cells, seed=seed, executor=executor, workers=workers,
                        progress=progress)
    sim = np.array(misses, dtype=float).reshape(lengths.size, deltas.size)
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


