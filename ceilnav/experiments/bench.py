"""Benchmark: the vision's cost per frame against ``cv2.aruco`` on the same frames.

A script that prints numbers (``python -m ceilnav bench``), not a timed test.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from ..camera import CeilingCamera
from ..landmarks import SYMBOLS, Landmark
from ..recognition import default_table
from ..robot import RobotParams
from ..vision import Tracker, observe
from .aruco import ARUCO_COLOURS, _aruco_detector, aruco_design
from .trials import _check_count

__all__ = ["bench_vision", "format_bench"]

def bench_vision(
    n_frames: int = 40,
    rng: np.random.Generator | None = None,
    params: RobotParams | None = None,
    repeats: int = 5,
    degradation=None,
) -> dict:
    """Time observe + classify against ``cv2.aruco`` detectMarkers on the same frames.

    Frames: one card of the default design under a robot at a random pose
    near it (whole card in view), rendered by :class:`ceilnav.camera.CeilingCamera`;
    the ArUco frames put a DICT_4X4_50 marker of the card's footprint
    (:func:`aruco_design`, a square of the card's area) at the card's place on the
    same ceiling, rendered by the same camera. The tracked sequence is the robot driving past a card
    (0.1 m/s at 7 frames/s, turning slowly), observed through a
    :class:`~ceilnav.vision.Tracker`. Every timing runs on one OpenCV thread,
    the two methods interleaved frame by frame so that machine load hits both
    alike. Each frame is timed ``repeats`` times and its fastest run kept (the
    cost without preemption by other processes); each figure is the median of
    these over the frames.

    Parameters
    ----------
    n_frames : int
        Frames of each kind.
    rng : numpy.random.Generator, optional
        Draws symbols and poses; seed 0 if None.
    params : RobotParams, optional
        Camera geometry.
    repeats : int
        Timing passes over the frames.
    degradation : ceilnav.camera.Degradation, optional
        Applied to every frame (both kinds); clean frames if None.

    Returns
    -------
    dict
        ``observe_classify_ms``, ``tracked_ms``, ``aruco_ms``, ``ratio``
        (aruco / ours, full frames), ``tracked_ratio`` (aruco / tracked),
        ``recognised`` and ``aruco_detected`` (fractions of frames),
        ``n_frames``, ``repeats``.
    """
    params = params if params is not None else RobotParams()
    rng = rng if rng is not None else np.random.default_rng(0)
    _check_count("n_frames", n_frames)
    _check_count("repeats", repeats)
    table = default_table(params)
    detector = _aruco_detector()
    marker = aruco_design()
    ours, theirs, truth = [], [], []
    for _ in range(n_frames):
        sym = SYMBOLS[int(rng.integers(len(SYMBOLS)))]
        phi = float(rng.uniform(-np.pi, np.pi))
        lm = Landmark(sym, 0.0, 0.0, phi)
        cam = CeilingCamera([lm], params)
        # the same footprint at the same place: a square marker of the card's area
        aruco_cam = CeilingCamera(
            [Landmark(sym, *lm.card_pose_world[:2], phi, design=marker)], params, ARUCO_COLOURS
        )
        for _attempt in range(50):
            pose = np.array(
                [rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1), rng.uniform(-np.pi, np.pi)]
            )
            # both the card and the marker seen whole, so that both methods can succeed
            if cam.landmarks_in_view(pose, margin_px=4) and aruco_cam.landmarks_in_view(
                pose, margin_px=4
            ):
                break
        else:  # the card is smaller than the view, so this means a camera unlike the paper's
            raise ValueError(
                f"no robot pose within 0.2 m of card {sym!r} shows it and its ArUco "
                f"counterpart whole: the camera's field of view {params.field_of_view_m} m "
                "is too small for the card"
            )
        ours.append(cam.capture(pose, degradation, rng=rng))
        theirs.append(aruco_cam.capture(pose, degradation, rng=rng))
        truth.append(sym)
    # tracked sequence: drive past one card
    lm = Landmark("7", 0.0, 0.0, 0.3)
    cam = CeilingCamera([lm], params)
    speed = params.max_linear_speed_m_s / params.frame_rate_hz
    seq = [
        cam.capture(
            np.array([-0.15 + speed * k * 0.5, 0.02, 0.01 * k]), degradation, rng=rng
        )
        for k in range(n_frames)
    ]
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        t_ours = np.full((repeats, n_frames), np.inf)
        t_aruco = np.full((repeats, n_frames), np.inf)
        t_track = np.full((repeats, n_frames), np.inf)
        recognised = detected = 0
        for rep in range(repeats):
            for k, (frame, aruco_frame, sym) in enumerate(zip(ours, theirs, truth, strict=True)):
                t0 = time.perf_counter()
                obs = observe(frame, params)
                matches = [table.classify(o) for o in obs]
                t1 = time.perf_counter()
                corners, ids, _ = detector.detectMarkers(aruco_frame)
                t2 = time.perf_counter()
                t_ours[rep, k] = t1 - t0
                t_aruco[rep, k] = t2 - t1
                if rep == 0:
                    recognised += any(m is not None and m.symbol == sym for m in matches)
                    detected += ids is not None and SYMBOLS.index(sym) in ids.ravel().tolist()
            tracker = Tracker(params)
            for k, frame in enumerate(seq):
                t0 = time.perf_counter()
                obs = tracker.update(frame)
                for o in obs:
                    table.classify(o)
                t_track[rep, k] = time.perf_counter() - t0
    finally:
        cv2.setNumThreads(threads)
    ours_ms = 1e3 * float(np.median(t_ours.min(axis=0)))
    aruco_ms = 1e3 * float(np.median(t_aruco.min(axis=0)))
    track_ms = 1e3 * float(np.median(t_track.min(axis=0)))
    return {
        "observe_classify_ms": ours_ms,
        "tracked_ms": track_ms,
        "aruco_ms": aruco_ms,
        "ratio": aruco_ms / ours_ms,
        "tracked_ratio": aruco_ms / track_ms,
        "recognised": recognised / n_frames,
        "aruco_detected": detected / n_frames,
        "n_frames": n_frames,
        "repeats": repeats,
    }


def format_bench(result: dict) -> str:
    """Text report of :func:`bench_vision`."""
    return "\n".join(
        [
            f"{result['n_frames']} frames x {result['repeats']} repeats, 800 x 480, "
            "one OpenCV thread",
            f"observe + classify, full frame : {result['observe_classify_ms']:.3f} ms/frame "
            f"(recognised {100 * result['recognised']:.0f} %)",
            f"observe + classify, tracked    : {result['tracked_ms']:.3f} ms/frame",
            f"cv2.aruco detectMarkers        : {result['aruco_ms']:.3f} ms/frame "
            f"(detected {100 * result['aruco_detected']:.0f} %)",
            f"ratio aruco / ours             : {result['ratio']:.2f} (full), "
            f"{result['tracked_ratio']:.2f} (tracked)",
        ]
    )
