"""Scenes and the recognition trial every experiment runs on :func:`ceilnav.studies.run_trials`.

A scene (:class:`_Scene`) is a small picklable description of one frame: what
is on the ceiling (:class:`_CameraSpec`), where the robot stands, the
degradation, the seed of the frame's noise and the truth to score against.
:func:`_recognition_trial` renders it, runs the vision and the template table
(or ``cv2.aruco``) and returns one :class:`~ceilnav.experiments.Trials` row,
so an experiment is: draw the scenes from the caller's generator, run the
trials on any executor, collect the rows.

Every scene carries the seed of its frame's noise, drawn by the experiment
from the caller's generator in the same order as before the experiments ran
on :func:`~ceilnav.studies.run_trials`; the results are therefore those of the
serial loop, bit for bit, on every executor.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ..camera import CeilingCamera, Degradation, SceneColours
from ..frames import pixel_to_robot, robot_to_pixel, rotation_matrix, wrap_angle
from ..landmarks import SYMBOLS, Landmark
from ..robot import RobotParams
from ..studies import run_trials
from ..vision import observe
from .aruco import _aruco_detector, detect_aruco
from .trials import Trials, _match_fields, _trials

_ASSOCIATE_M = 0.08  # an observation within this distance of the true origin is "the" landmark
_CAMERA_CACHE = 48  # cameras kept per process: more than the 36 cards of one sweep level


@dataclass(frozen=True)
class _CameraSpec:
    """What a :class:`~ceilnav.camera.CeilingCamera` is made of (hashable, picklable)."""

    landmarks: tuple[Landmark, ...]
    params: RobotParams
    colours: SceneColours | None = None
    distractors: tuple = ()
    occluders: tuple = ()
    true_metres_per_pixel: float | None = None


@functools.lru_cache(maxsize=_CAMERA_CACHE)
def _camera(spec: _CameraSpec) -> CeilingCamera:
    """The camera of ``spec``, memoised per process: its card rasters are drawn once.

    A camera is a deterministic function of its spec, so the memo changes
    timings, never frames.
    """
    return CeilingCamera(spec.landmarks, spec.params, spec.colours, distractors=spec.distractors,
                         occluders=spec.occluders,
                         true_metres_per_pixel=spec.true_metres_per_pixel)


@dataclass(frozen=True, eq=False)
class _Scene:
    """One frame to recognise and the truth to score it against (a trial's config)."""

    camera: _CameraSpec
    pose_world: np.ndarray
    degradation: Degradation | None
    truth: str
    level: float
    orientation_rad: float
    origin_robot: np.ndarray | None  # where the landmark origin is seen (robot frame), or None
    seed: int | None  # of the frame's noise; None: the trial's own generator
    table_index: int = 0  # which of the trial's template tables recognises it


def _pose_showing(lm: Landmark, origin_robot, theta_rad: float) -> np.ndarray:
    """Robot world pose with heading ``theta_rad`` that sees ``lm``'s origin at ``origin_robot``."""
    p = np.asarray(origin_robot, dtype=float)
    t = lm.origin - rotation_matrix(theta_rad) @ p
    return np.array([t[0], t[1], theta_rad])

def _card_angle_robot(lm: Landmark, theta_rad: float) -> float:
    """Angle of the card's x-axis in the frame of a robot with heading ``theta_rad``."""
    return float(wrap_angle(lm.card_pose_world[2] - theta_rad))



def _scene_under(camera: _CameraSpec, lm: Landmark, theta_rad: float, degradation,
                 level: float, seed: int, table_index: int = 0) -> _Scene:
    """The robot directly under ``lm`` (its origin at the robot origin), heading ``theta_rad``."""
    return _Scene(camera, _pose_showing(lm, (0.0, 0.0), theta_rad), degradation, lm.symbol,
                  float(level), _card_angle_robot(lm, theta_rad), np.zeros(2), int(seed),
                  table_index)


def _card_corners_robot(lm: Landmark, theta_rad: float) -> np.ndarray:
    """Card corners in the robot frame when the landmark origin is at the robot origin."""
    return (lm.corners_world() - lm.origin) @ rotation_matrix(theta_rad)


def _image_box_robot(params: RobotParams) -> tuple[float, float, float, float]:
    """Robot-frame (x_min, x_max, y_min, y_max) of the image's outer pixel edges (eq. 2)."""
    rows, cols = params.image_shape
    (x0, y0), (x1, y1) = pixel_to_robot([[-0.5, rows - 0.5], [cols - 0.5, -0.5]], params)
    return (float(x0), float(x1), float(y0), float(y1))


def _free_travel(corners: np.ndarray, direction: np.ndarray, params: RobotParams) -> float:
    """How far the card can move along ``direction`` before it touches the image border."""
    x0, x1, y0, y1 = _image_box_robot(params)
    t = np.inf
    for k, (lo, hi) in enumerate(((x0, x1), (y0, y1))):
        d = direction[k]
        if d > 1e-12:
            t = min(t, float(np.min((hi - corners[:, k]) / d)))
        elif d < -1e-12:
            t = min(t, float(np.min((lo - corners[:, k]) / d)))
    return max(t, 0.0)


# -- the trial -----------------------------------------------------------------------------
def _capture(scene: _Scene, rng: np.random.Generator | None = None) -> np.ndarray:
    """The scene's frame; its noise from ``scene.seed``, or from ``rng`` without one."""
    if scene.seed is not None:
        rng = np.random.default_rng(scene.seed)
    return _camera(scene.camera).capture(scene.pose_world, scene.degradation, rng)


def _recognise_ours(frame, scene: _Scene, table, params, vision) -> tuple:
    """(row fields after truth, the observation taken as the landmark or None)."""
    obs = observe(frame, params, vision=vision)
    named = [_match_fields(table.classify(o)) for o in obs]
    nan = float("nan")
    if scene.origin_robot is None:
        hits = [n for n in named if n[0]]
        sym, dist = hits[0] if hits else ("", nan)
        return (sym, dist, bool(obs), len(hits) - (1 if hits else 0), False, nan), None
    best, best_d = None, _ASSOCIATE_M
    for i, o in enumerate(obs):
        d = float(np.hypot(*(o.origin_robot - scene.origin_robot)))
        if d < best_d:
            best, best_d = i, d
    spurious = sum(1 for i, n in enumerate(named) if n[0] and i != best)
    if best is None:
        return ("", nan, False, spurious, False, nan), None
    sym, dist = named[best]
    o = obs[best]
    true_d = table.distances(o).get(scene.truth, nan) if scene.truth in table.symbols else nan
    return (sym, dist, True, spurious, bool(o.complete), float(true_d)), o


def _recognise_aruco(frame, scene: _Scene, detector, params) -> tuple:
    ids, centres = detect_aruco(frame, detector)
    names = [SYMBOLS[i] if 0 <= i < len(SYMBOLS) else f"#{i}" for i in ids]
    if scene.origin_robot is None:
        return ((names[0] if names else ""), float("nan"), bool(names), max(len(names) - 1, 0),
                False, float("nan"))
    # the marker's centre is the card centre; the landmark origin is within a few mm of it
    truth_px = robot_to_pixel(scene.origin_robot, params)
    best, best_d = None, _ASSOCIATE_M / params.metres_per_pixel
    for i, c in enumerate(centres):
        d = float(np.hypot(*(c - truth_px)))
        if d < best_d:
            best, best_d = i, d
    spurious = len(names) - (0 if best is None else 1)
    if best is None:
        return "", float("nan"), False, spurious, False, float("nan")
    return names[best], float("nan"), True, spurious, True, float("nan")


def _row(scene: _Scene, fields: tuple) -> tuple:
    """One :class:`Trials` row from a scene and the fields of ``_recognise_*``."""
    sym, dist, det, spur, comp, td = fields
    return (scene.truth, sym, dist, det, scene.level, scene.orientation_rad, spur, comp, td)


def _recognition_trial(scene: _Scene, rng: np.random.Generator, *, method: str, tables: tuple,
                       params: RobotParams, vision=None) -> tuple:
    """One trial of :func:`ceilnav.studies.run_trials`: render, recognise, score.

    Parameters
    ----------
    scene : _Scene
        The config.
    rng : numpy.random.Generator
        The trial's generator; used for the noise only if the scene has no seed.
    method : {"ceilnav", "aruco"}
        This package's vision and template table, or ``cv2.aruco``.
    tables : tuple of TemplateTable
        ``tables[scene.table_index]`` recognises the scene (ceilnav only).
    params, vision
        Camera geometry and vision thresholds.

    Returns
    -------
    tuple
        The scene's :class:`~ceilnav.experiments.Trials` row (nine fields),
        then the alpha (eq. 7) of the observation taken as the landmark (NaN
        without one, and for ArUco).
    """
    frame = _capture(scene, rng)
    if method == "aruco":
        return (*_row(scene, _recognise_aruco(frame, scene, _aruco_detector(), params)),
                float("nan"))
    fields, o = _recognise_ours(frame, scene, tables[scene.table_index], params, vision)
    return (*_row(scene, fields), float("nan") if o is None else float(o.alpha_rad))


def _run(scenes, method: str, tables=(), params=None, vision=None, *, executor=None,
         workers=None, progress=False) -> tuple[Trials, np.ndarray]:
    """Run the scenes on :func:`~ceilnav.studies.run_trials`: their Trials and alphas (n,)."""
    trial = functools.partial(_recognition_trial, method=method, tables=tuple(tables),
                              params=params or RobotParams(), vision=vision)
    # every scene carries the seed of its noise, so the runner's streams are not drawn from
    # and its seed does not matter
    records = run_trials(trial, scenes, seed=0, executor=executor, workers=workers,
                         progress=progress)
    _camera.cache_clear()
    alpha = np.array([r[9] for r in records], dtype=float).reshape(-1)
    alpha.setflags(write=False)
    return _trials([r[:9] for r in records]), alpha
