"""The package's main job: a guided mission between two landmarks, camera in the loop.

:func:`run_mission` builds the ceiling camera from the route map's landmarks
and the kinematic simulator (:class:`ceilnav.sim.KinematicSimulator`), puts
the robot directly under the ``start`` landmark (or anywhere, at
``start_pose_world``) with a heading drawn from the seed, and runs the
guidance state machine (:class:`ceilnav.guidance.Guidance`) to ``target``.
Guidance sees only the camera frames; the simulator's pose is used here,
afterwards, to score the run.

The command ``ceilnav mission --from 2 --to 7`` (:mod:`ceilnav.cli.mission`)
runs it; its default run is the paper's Figure 13, 2 -> 1 -> 6 -> 7 on the paper's map.

Starting anywhere and searching when lost are the guidance's
(``GuidanceParams(search=SearchParams())``, :mod:`ceilnav.guidance.search`);
the result records the searches (``searches``, ``search_count``,
``search_distance_m``).

Scores
------
``final_position_error_m``
    Distance from the robot's true position to the map position of the
    landmark it believes it is under at the end (the landmark-frame origin,
    midpoint of F and B): ``final_position_error_from``, the target when the
    mission was reached, the last recognised landmark when it stopped short.
``final_heading_error_deg``
    The heading estimate ``theta = phi_i - alpha`` of section 4.1 at the final
    landmark (phi_i from the route map, alpha from the final camera frame)
    minus the true heading, wrapped to [-180, 180).

References
----------
.. [1] Shih & Ku (2016), section 4 and section 5.3, Figure 13.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .estimation import PoseEstimator
from .frames import wrap_angle
from .guidance import (
    PAPER_STEP_EVENTS,
    Guidance,
    GuidanceParams,
    GuidanceResult,
    map_landmark,
)
from .opencv_threads import opencv_fork_safe
from .robot import RobotParams
from .sim.base import Robot, Simulation, SimulatorFactory

__all__ = [
    "MissionResult",
    "run_mission",
    "estimated_time_s",
    "bench_mission",
    "plan_route",
    "STREAMS",
    "mission_streams",
    "one_opencv_thread",
]

#: Names of the per-run random streams of :func:`run_mission`, in spawn order after
#: the start heading (see :func:`mission_streams`).
STREAMS = ("start_heading", "camera", "simulator")


def mission_streams(seed: int) -> dict[str, np.random.Generator]:
    """The named random streams of one mission, all from ``np.random.SeedSequence(seed)``.

    ``"start_heading"`` is the root sequence itself (so ``seed`` gives the same
    start heading as ``np.random.default_rng(seed)``, as in earlier releases);
    ``"camera"`` (sensor noise of a degraded camera) and ``"simulator"`` (what
    a simulator with noise or slip draws) are its two spawned children, in
    that order. The streams are independent, and adding a consumer to one
    never shifts another.

    Raises
    ------
    ValueError
        If ``seed`` is not an integer >= 0.
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    root = np.random.SeedSequence(int(seed))
    camera, simulator = root.spawn(2)
    return {
        "start_heading": np.random.Generator(np.random.PCG64(root)),
        "camera": np.random.default_rng(camera),
        "simulator": np.random.default_rng(simulator),
    }


def _load_map(route_map):
    """A RouteMap from a RouteMap, a path, or None (the paper's map)."""
    from .routemap import RouteMap, load_paper_map

    if route_map is None:
        return load_paper_map()
    if isinstance(route_map, (str, Path)):
        return RouteMap.load(route_map)
    return route_map


def _landmarks(route_map) -> list:
    lms = route_map.landmarks
    return list(lms.values()) if isinstance(lms, dict) else list(lms)


def plan_route(route_map, start: str, target: str) -> list[str]:
    """The landmarks from ``start`` to ``target`` by repeated ``next_hop`` (both included).

    Raises
    ------
    KeyError
        If ``start`` or ``target`` is not on the map.
    ValueError
        If the table gives no route or loops (the map layer's MapError is
        passed through).
    """
    map_landmark(route_map, start)
    map_landmark(route_map, target)
    route = [start]
    n = len(_landmarks(route_map))
    while route[-1] != target:
        nxt, _ = route_map.next_hop(route[-1], target)
        nxt = str(nxt)
        if nxt in route or len(route) > n:
            raise ValueError(
                f"the route table loops from {start!r} to {target!r}: {' -> '.join(route + [nxt])}"
            )
        route.append(nxt)
    return route


@dataclass(frozen=True, eq=False)
class MissionResult:
    """Outcome of :func:`run_mission`.

    Attributes
    ----------
    start : str or None
        The start landmark (None: the mission started at ``start_pose_world``).
    target : str
    seed : int
        Seed of the start heading.
    reached : bool
    reason : str
        ``"reached"`` or the guidance's stop reason (see
        :class:`ceilnav.guidance.GuidanceResult`), or ``"drive_fault"``: a servo
        drive of the physics sandbox tripped on its following error (``detail``
        says which, when and by how much, then how the guidance ended).
    detail : str
        One sentence about the reason.
    visited : tuple of str
        Landmarks recognised under the robot, start included.
    planned : tuple of str
        The route the map gave before the run (empty for a start away from the
        cards: the route is known once the first card is named).
    time_s : float
        Simulated mission time.
    final_position_error_m : float
        See the module docstring; NaN if no landmark was ever recognised.
    final_position_error_from : str or None
        The landmark that error is measured from (the last recognised one,
        which is the target only if the mission was reached; None if none).
    final_heading_error_deg : float
        See the module docstring; NaN if no landmark was ever recognised.
    path_length_m : float
        Length of the true path.
    start_pose_world, final_pose_world : numpy.ndarray, (3,)
        True poses.
    truth_t_s : numpy.ndarray, (n,)
    truth_pose_world : numpy.ndarray, (n, 3)
        Ground-truth path log of the simulator (start, frames, command ends).
    estimate_pose_world : numpy.ndarray, (m, 3)
        The estimator's pose at every guidance frame (``guidance.log.t_s``),
        in the estimator's start frame until the first landmark
        (``guidance.log.localised``).
    truth_at_frames_world : numpy.ndarray, (m, 3)
        The true pose at the same frames (NaN where the simulator did not log one).
    estimator : str
        Name of the estimator's class (``"DeadReckoning"`` by default).
    slip_m, lost_steps : numpy.ndarray, (3,), or None
        Per wheel, the rim travel that did not become motion and the steps lost
        (the physics sandbox's truth; None for a simulator without them).
    guidance : GuidanceResult
        The guidance's log, events and snapshots.
    landmarks : tuple
        The route map's landmarks (for plots).
    wall_time_s : float
        Wall-clock time of the guided run: rendering, vision, recognition,
        guidance and simulation (not the one-off set-up of the template table).
    """

    start: str | None
    target: str
    seed: int
    reached: bool
    reason: str
    detail: str
    visited: tuple[str, ...]
    planned: tuple[str, ...]
    time_s: float
    final_position_error_m: float
    final_heading_error_deg: float
    path_length_m: float
    start_pose_world: np.ndarray
    final_pose_world: np.ndarray
    truth_t_s: np.ndarray
    truth_pose_world: np.ndarray
    guidance: GuidanceResult
    landmarks: tuple
    wall_time_s: float
    estimate_pose_world: np.ndarray
    truth_at_frames_world: np.ndarray
    estimator: str = "DeadReckoning"
    final_position_error_from: str | None = None
    slip_m: np.ndarray | None = None
    lost_steps: np.ndarray | None = None

    @property
    def final_estimate_world(self) -> np.ndarray:
        """The estimator's final pose (NaN if no landmark was ever recognised)."""
        return self.guidance.pose_est_world

    @property
    def final_estimate_error_m(self) -> float:
        """Distance from the final estimate to the true final position (NaN without one)."""
        e = self.final_estimate_world
        return float(math.hypot(e[0] - self.final_pose_world[0], e[1] - self.final_pose_world[1]))

    @property
    def final_estimate_std(self) -> np.ndarray | None:
        """Standard deviations (x_m, y_m, theta_rad) of the final estimate (None without)."""
        cov = self.guidance.log.covariance_est[-1] if len(self.guidance.log) else None
        if cov is None or not np.all(np.isfinite(cov)):
            return None
        return np.sqrt(np.clip(np.diag(cov), 0.0, None))

    @property
    def searches(self):
        """The searches for a card (:class:`ceilnav.guidance.Search`), in order."""
        return self.guidance.searches

    @property
    def search_count(self) -> int:
        """How many searches the mission made."""
        return len(self.guidance.searches)

    @property
    def search_distance_m(self) -> float:
        """Distance travelled by the searches (the estimate's), metres."""
        return self.guidance.search_distance_m

    @property
    def frames(self) -> int:
        """Camera frames processed."""
        return len(self.guidance.log)

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.time_s / self.wall_time_s if self.wall_time_s > 0 else math.inf

    @property
    def events(self):
        """The guidance events (state transitions and detections)."""
        return self.guidance.events

    @property
    def snapshots(self):
        """Camera frames kept at the events (the paper's Figure 13 panels)."""
        return self.guidance.snapshots

    def figure_13_snapshots(self) -> list[tuple[str, object]]:
        """The snapshots of the paper's Figure 13 steps, lettered: ``[("a", Snapshot), ...]``.

        These are the frames kept at the events start, leaves, moves, arrives
        and final (:data:`ceilnav.guidance.PAPER_STEP_EVENTS`), in time order,
        lettered a, b, c, ... (the paper's mission 2 -> 1 -> 6 -> 7 gives (a)-(k)).
        """
        shots = [s for s in self.guidance.snapshots if s.event.kind in PAPER_STEP_EVENTS]
        shots.sort(key=lambda s: (s.event.t_s, s.event.frame_index))
        letters = "abcdefghijklmnopqrstuvwxyz"
        return [(letters[i % 26], s) for i, s in enumerate(shots)]

    def figure_13_panels(self) -> list[tuple[str, str, np.ndarray]]:
        """The Figure 13 panels as ``[("a", "start at 2", frame), ...]``."""
        return [(letter, s.event.name, s.frame) for letter, s in self.figure_13_snapshots()]

    def to_json_dict(self) -> dict:
        """A JSON-serialisable summary (NaN becomes None); what ``--json`` prints."""

        def num(v: float):
            v = float(v)
            return v if math.isfinite(v) else None

        return {
            "start": self.start,
            "target": self.target,
            "seed": int(self.seed),
            "visited": list(self.visited),
            "planned": list(self.planned),
            "reached": bool(self.reached),
            "reason": self.reason,
            "detail": self.detail,
            "time_s": num(self.time_s),
            "final_position_error_m": num(self.final_position_error_m),
            "final_heading_error_deg": num(self.final_heading_error_deg),
            "path_length_m": num(self.path_length_m),
            "frames": int(self.frames),
            "start_pose_world": [num(v) for v in self.start_pose_world],
            "final_pose_world": [num(v) for v in self.final_pose_world],
            "events": [
                {"kind": e.kind, "name": e.name, "frame_index": int(e.frame_index),
                 "t_s": num(e.t_s), "symbol": e.symbol}
                for e in self.guidance.events
            ],
            "final_position_error_from": self.final_position_error_from,
            "estimator": self.estimator,
            "final_estimate_world": [num(v) for v in self.final_estimate_world],
            "final_estimate_error_m": num(self.final_estimate_error_m),
            "final_estimate_std": (None if (std := self.final_estimate_std) is None
                                   else [num(v) for v in std]),
            "slip_m": None if self.slip_m is None else [num(v) for v in self.slip_m],
            "lost_steps": None if self.lost_steps is None else [int(v) for v in self.lost_steps],
            "search_count": self.search_count,
            "search_distance_m": num(self.search_distance_m),
            "searches": [
                {"why": s.why, "distance_m": num(s.distance_m), "ended": s.ended,
                 "found": s.found, "t_start_s": num(s.t_start_s), "t_end_s": num(s.t_end_s)}
                for s in self.searches
            ],
        }


def run_mission(
    route_map,
    start: str,
    target: str,
    params: RobotParams | None = None,
    guidance: GuidanceParams | None = None,
    seed: int = 0,
    simulator: SimulatorFactory | None = None,
    progress: Callable[[float], None] | None = None,
    camera=None,
    degradation=None,
    *,
    robot: Simulation | None = None,
    estimator: PoseEstimator | None = None,
    start_pose_world=None,
) -> MissionResult:
    """Run a guided mission from ``start`` to ``target`` with the camera in the loop.

    Parameters
    ----------
    route_map : ceilnav.routemap.RouteMap, path or None
        The route map (a file path is loaded; None is the paper's map).
    start : str or None
        The start landmark: the robot is placed directly under it. None with
        ``start_pose_world``.
    target : str
        The target landmark.
    params : RobotParams, optional
        Robot and camera; the paper's by default.
    guidance : GuidanceParams, optional
        Guidance tuning; the paper's by default.
    seed : int
        Seed of the run's one ``np.random.SeedSequence``, spawned into named
        streams (:func:`mission_streams`): ``"start_heading"`` draws the start
        heading uniformly in [-pi, pi) (the same heading as
        ``np.random.default_rng(seed)``), ``"camera"`` the noise of a degraded
        camera and ``"simulator"`` is passed to the simulator factory.
    simulator : SimulatorFactory, optional
        ``simulator(camera, params, pose_world, rng) -> Simulation``: a
        simulator class such as :class:`ceilnav.sim.KinematicSimulator` (the
        default; the physics sandbox plugs in here) or any callable of that
        signature. ``rng`` is the ``"simulator"`` stream.
    progress : callable, optional
        Called with the simulated time after every travel frame.
    camera : object with ``capture(pose_world)``, optional
        The ceiling the robot actually flies under; by default a
        :class:`ceilnav.camera.CeilingCamera` of the route map's landmarks. A
        different scene (a card missing, a card swapped) tests how guidance
        copes with a map that does not match the ceiling.
    degradation : ceilnav.camera.Degradation, optional
        Sensor and lighting effects on every frame (noise, gain and gradient,
        blur, colour cast, Bayer demosaicing), drawn from the ``"camera"``
        stream; clean frames if None.
    robot : ceilnav.sim.Simulation, optional
        A ready simulation, used as it is: its own camera, params and start
        pose (``seed``, ``simulator``, ``camera`` and ``degradation`` then play
        no part and may not be given). It must expose the truth
        (``pose_world``, ``log``) for scoring; guidance itself sees only its
        :class:`ceilnav.sim.Robot` members.
    estimator : ceilnav.estimation.PoseEstimator, optional
        Guidance's pose estimator; :class:`ceilnav.estimation.DeadReckoning`
        by default.
    start_pose_world : array_like, optional
        Start anywhere: ``(x_m, y_m)`` (heading from the ``"start_heading"``
        stream) or ``(x_m, y_m, theta_rad)``, in the frame of the camera's
        ceiling, instead of under ``start``. Unless a card is in view there,
        the guidance needs a search (``GuidanceParams(search=SearchParams())``).

    Returns
    -------
    MissionResult
        Failure is an outcome (``reached`` False, ``reason``), not an exception.

    Raises
    ------
    KeyError
        If ``start`` or ``target`` is not on the map.
    ValueError
        If the map gives no route (or a looping one) from ``start`` to ``target``,
        for malformed parameters, for a ready simulator passed as ``simulator``
        (pass it as ``robot``), for ``robot`` combined with the arguments
        that build one, for both or neither of ``start`` and
        ``start_pose_world``, or a malformed start pose.

    References
    ----------
    Shih & Ku (2016), section 4 and section 5.3, Figure 13.
    """
    opencv_fork_safe()  # the vision starts OpenCV's threads; a later fork must not hang
    rm = _load_map(route_map)
    p = params if params is not None else RobotParams()
    if not isinstance(p, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {params!r}")
    gp = guidance if guidance is not None else GuidanceParams()
    streams = mission_streams(seed)
    if start_pose_world is None:
        if start is None:
            raise ValueError("a mission needs a start: a landmark symbol, or start_pose_world "
                             "(x_m, y_m[, theta_rad])")
        planned = plan_route(rm, start, target)
        lm0 = map_landmark(rm, start)
        pose0 = np.array([lm0.x_m, lm0.y_m,
                          streams["start_heading"].uniform(-math.pi, math.pi)])
    else:
        if start is not None:
            raise ValueError(f"give the start landmark ({start!r}) or start_pose_world, not both")
        map_landmark(rm, target)  # KeyError for an unknown target, before anything runs
        planned = []
        pose0 = _start_pose(start_pose_world, streams["start_heading"])
    if simulator is not None and not isinstance(simulator, type) and isinstance(
            simulator, Robot):
        raise ValueError(
            "simulator must be a factory (camera, params, pose_world, rng) -> Simulation, "
            "such as the class KinematicSimulator; pass a ready simulator as robot=..."
        )
    if simulator is not None and not callable(simulator):
        raise ValueError(f"simulator must be a callable factory, got {simulator!r}")
    if robot is not None:
        if (simulator is not None or camera is not None or degradation is not None
                or start_pose_world is not None):
            raise ValueError(
                "a ready simulator (robot=...) brings its own camera, body and start pose: "
                "pass camera/degradation/the pose to its constructor, or pass a simulator "
                "factory instead"
            )
        if not isinstance(robot, Simulation):
            raise ValueError("robot must be a ceilnav.sim.Simulation (the Robot members plus "
                             f"pose_world and log, for scoring), got {robot!r}")
        sim = robot
        p = sim.params
        pose0 = np.asarray(sim.pose_world, dtype=float).copy()
    else:
        if camera is None:
            from .camera import CeilingCamera

            camera = CeilingCamera(_landmarks(rm), p)
        if degradation is not None:
            from .camera import DegradedCamera

            camera = DegradedCamera(camera, degradation, streams["camera"])
        if simulator is None:
            from .sim import KinematicSimulator

            simulator = KinematicSimulator
        sim = simulator(camera, p, pose0, streams["simulator"])
        if not isinstance(sim, Simulation):
            raise ValueError(f"the simulator factory returned {sim!r}, not a ceilnav.sim."
                             "Simulation (Robot members plus pose_world and log)")
    guide = Guidance(rm, sim, gp, estimator=estimator)  # set-up (tables, tracker) is not timed
    t0 = time.perf_counter()
    g = guide.run(target, progress=progress)
    wall = time.perf_counter() - t0
    pose = np.asarray(sim.pose_world, dtype=float)
    if g.current is not None:
        lm = map_landmark(rm, g.current)
        pos_err = float(math.hypot(pose[0] - lm.x_m, pose[1] - lm.y_m))
        head_err = math.degrees(wrap_angle(g.theta_est_rad - pose[2]))
    else:
        pos_err = head_err = math.nan
    log = sim.log
    truth_rows = {int(k): i for i, k in enumerate(log.frame_index) if k >= 0}
    at_frames = np.full((len(g.log), 3), math.nan)
    for j, k in enumerate(g.log.frame_index):
        i = truth_rows.get(int(k))
        if i is not None:
            at_frames[j] = log.pose_world[i]
    reached, reason, detail = g.reached, g.reason, g.detail
    fault = getattr(sim, "drive_fault_detail", None)  # the physics sandbox's servo drives
    if fault is not None:  # a drive tripped (the guidance stops at the alarm it reads)
        ended = "reached the target" if g.reached else f"stopped: {g.reason}"
        reached, reason = False, "drive_fault"
        detail = f"{fault} (the guidance {ended})"
    return MissionResult(
        start=start,
        target=target,
        seed=int(seed),
        reached=reached,
        reason=reason,
        detail=detail,
        visited=g.visited,
        planned=tuple(planned),
        time_s=float(sim.time_s),
        final_position_error_m=pos_err,
        final_heading_error_deg=float(head_err),
        path_length_m=float(log.path_length_m()),
        start_pose_world=pose0,
        final_pose_world=pose,
        truth_t_s=np.asarray(log.time_s, dtype=float),
        truth_pose_world=np.asarray(log.pose_world, dtype=float),
        guidance=g,
        landmarks=tuple(_landmarks(rm)),
        wall_time_s=float(wall),
        estimate_pose_world=g.log.pose_est_world.copy(),
        truth_at_frames_world=at_frames,
        estimator=type(guide.estimator).__name__,
        final_position_error_from=g.current,
        slip_m=_truth_array(sim, "slip_m", float),
        lost_steps=_truth_array(sim, "lost_steps", np.int64),
    )


def _start_pose(start_pose_world, rng: np.random.Generator) -> np.ndarray:
    """``(x, y)`` with a heading drawn uniformly in [-pi, pi), or ``(x, y, theta)``, checked."""
    p = np.asarray(start_pose_world, dtype=float).reshape(-1)
    if p.shape not in ((2,), (3,)) or not np.all(np.isfinite(p)):
        raise ValueError(f"start_pose_world must be (x_m, y_m) or (x_m, y_m, theta_rad), "
                         f"finite, got {start_pose_world!r}")
    heading = rng.uniform(-math.pi, math.pi)
    return np.array([p[0], p[1], p[2] if p.shape == (3,) else heading])


def _truth_array(sim, name: str, dtype) -> np.ndarray | None:
    """A per-wheel truth a simulator may have (the physics sandbox's slip and lost steps)."""
    value = getattr(sim, name, None)
    return None if value is None else np.asarray(value, dtype=dtype).copy()


def estimated_time_s(route_map, route: list[str], params: RobotParams) -> float:
    """Rough mission time, seconds: the legs at V plus about a second per landmark for the
    servo (the length of ``ceilnav mission``'s progress bar).
    """
    legs = 0.0
    for a, b in zip(route[:-1], route[1:], strict=True):
        la, lb = map_landmark(route_map, a), map_landmark(route_map, b)
        legs += math.hypot(lb.x_m - la.x_m, lb.y_m - la.y_m)
    return legs / params.max_linear_speed_m_s + 1.0 * len(route)


@contextlib.contextmanager
def one_opencv_thread() -> Iterator[None]:
    """OpenCV on one thread inside the ``with`` block (its thread count restored after).

    A mission's frames are small: a second OpenCV thread saves little on them, and on
    a shared machine every parallel call waits for its slowest thread, so a busy core
    can double the mission's wall time. The frames are the same either way. Used by
    :func:`bench_mission` and by ``ceilnav mission``.
    """
    import cv2

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(threads)


def bench_mission(seed: int = 0, route_map=None, start: str = "2", target: str = "7",
                  simulator: SimulatorFactory | None = None,
                  estimator_setup: Callable[[], tuple] | None = None,
                  repeats: int = 1) -> dict:
    """Real-time factor of the paper's mission, camera rendering and vision included.

    Runs :func:`run_mission` (the paper's map, 2 -> 7 by default; on ``simulator``,
    the kinematic one by default) with one OpenCV thread and reports simulated
    time per wall-clock (and per CPU) second. ``estimator_setup``, called once per
    run, returns ``(estimator, guidance)`` for an estimate-aided mission (e.g.
    :class:`ceilnav.estimation.EkfEstimator` with ``GuidanceParams(steer_to_card=True)``);
    None is the paper's dead reckoning. After one warm-up run the same mission is
    timed ``repeats`` times (1-100) and the fastest run is reported, as the vision
    bench keeps each frame's fastest pass: on a shared machine the fastest run is the
    cost without preemption by other processes; the median is reported beside it.

    Returns
    -------
    dict
        ``real_time_factor``, ``cpu_real_time_factor``, ``sim_time_s``,
        ``wall_time_s``, ``cpu_time_s`` (of the fastest run), ``frames``,
        ``ms_per_frame``, ``reached``, ``repeats`` and
        ``median_real_time_factor`` (wall, over the timed runs).

    Raises
    ------
    ValueError
        If ``repeats`` is not an int in 1-100.
    """
    if not (isinstance(repeats, int) and not isinstance(repeats, bool) and 1 <= repeats <= 100):
        raise ValueError(f"repeats must be an int in 1-100, got {repeats!r}")
    with one_opencv_thread():
        rm = _load_map(route_map)

        def once():
            est, gp = estimator_setup() if estimator_setup is not None else (None, None)
            return run_mission(rm, start, target, seed=seed, simulator=simulator,
                               estimator=est, guidance=gp)

        once()  # warm-up: textures
        runs = []
        for _ in range(repeats):
            c0, w0 = time.process_time(), time.perf_counter()
            res = once()
            runs.append((time.perf_counter() - w0, time.process_time() - c0))
        wall, cpu = min(runs)
        median_wall = float(np.median([w for w, _ in runs]))
    return {
        "real_time_factor": res.time_s / wall,
        "median_real_time_factor": res.time_s / median_wall,
        "repeats": repeats,
        "cpu_real_time_factor": res.time_s / cpu if cpu > 0 else math.inf,
        "sim_time_s": res.time_s,
        "wall_time_s": wall,
        "cpu_time_s": cpu,
        "frames": res.frames,
        "ms_per_frame": 1e3 * wall / max(res.frames, 1),
        "reached": res.reached,
    }
