"""Benchmark: the vision's cost per frame against ``cv2.aruco`` on the same frames.

A script that prints numbers (``python -m ceilnav bench``), not a timed test.
"""

from __future__ import annotations

import ctypes
import time

import cv2
import numpy as np

from .. import validate
from ..camera import REALISTIC_CAMERA, CeilingCamera
from ..features import HalfPlaneSums
from ..landmarks import SYMBOLS, Landmark
from ..recognition import default_table
from ..robot import RobotParams
from ..vision import Observation, Tracker, VisionParams, observe, validate_frame
from ..vision.fine import half_plane_mask, outline_shape, plane_moments
from ..vision.unmix import unmix_matrix
from .aruco import ARUCO_COLOURS, _aruco_detector, aruco_design

__all__ = ["bench_vision", "format_bench", "BENCH_TARGETS", "reference_reader", "frames_label",
           "opencv_version", "steady_heap"]

#: The vision's targets per kind of frame: observe + classify on a full frame (ms, and at
#: least ``ratio`` times faster than ArUco on the same frames) and a tracked frame (ms).
BENCH_TARGETS = {
    "realistic camera": {"full_ms": 0.45, "tracked_ms": 0.25, "ratio": 3.0},
    "noise-free": {"full_ms": 0.35, "tracked_ms": 0.2, "ratio": 3.0},
}


def opencv_version() -> str:
    """The version of the OpenCV the vision runs on (for a benchmark's header)."""
    return cv2.__version__


def frames_label(degradation) -> str:
    """The kind of frames a bench result was timed on, from its ``degradation``.

    ``"noise-free"`` (None), ``"realistic camera"``
    (:data:`ceilnav.camera.REALISTIC_CAMERA`) or ``"degraded"`` (any other).
    """
    if degradation is None:
        return "noise-free"
    return "realistic camera" if degradation == REALISTIC_CAMERA else "degraded"


def _frames(n_frames, rng, params, degradation, ceiling):
    """Matching card / ArUco frames at random poses, and a drive-past sequence."""
    scene = ({} if ceiling is None else
             {"ceiling_image": ceiling.image_bgr,
              "ceiling_metres_per_pixel": ceiling.metres_per_pixel})
    marker = aruco_design()
    ours, theirs, truth = [], [], []
    for _ in range(n_frames):
        sym = SYMBOLS[int(rng.integers(len(SYMBOLS)))]
        phi = float(rng.uniform(-np.pi, np.pi))
        lm = Landmark(sym, 0.0, 0.0, phi)
        cam = CeilingCamera([lm], params, **scene)
        # the same footprint at the same place: a square marker of the card's area
        aruco_cam = CeilingCamera(
            [Landmark(sym, *lm.card_pose_world[:2], phi, design=marker)], params,
            ARUCO_COLOURS, **scene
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
    cam = CeilingCamera([Landmark("7", 0.0, 0.0, 0.3)], params, **scene)
    speed = params.max_linear_speed_m_s / params.frame_rate_hz
    seq = [
        cam.capture(np.array([-0.15 + speed * k * 0.5, 0.02, 0.01 * k]), degradation, rng=rng)
        for k in range(n_frames)
    ]
    return ours, theirs, truth, seq


#: The reference reader's colour range for the card's yellow (BGR, inclusive): the default
#: scene colours (:class:`~ceilnav.camera.SceneColours`) under the bench's degradations (gain
#: 0.9, the realistic camera's cast) fall inside; its ceiling and blue do not.
_REFERENCE_YELLOW = ((0, 110, 120), (150, 255, 255))
_REFERENCE_BLUE = ((110, 0, 0), (255, 170, 140))
_REFERENCE_FIND_FACTOR = 8


def reference_reader(frame: np.ndarray, params: RobotParams | None = None,
                     vision: VisionParams | None = None) -> list:
    """The smallest complete card reader we could build, timed by the bench as a reference.

    What every reader of these cards must do, and nothing else: find the card
    (every 8th pixel of every 8th row, one BGR range for its yellow, external
    contours), take its reference colours from that image (the means of its
    yellow, of its blue by a second range and of a frame of ceiling around it;
    one spread to decide on the noise filter), then in its box at full
    resolution the unmixing transform, the blue and yellow moments from
    reductions of the weights split into planes
    (:func:`ceilnav.vision.fine.plane_moments`), the
    half-plane moments of eqs. (6)-(8) by the same split as
    :func:`ceilnav.vision.observe` and the outline's hull and rectangle. It
    returns observations that
    :meth:`ceilnav.recognition.TemplateTable.classify` names.

    No blob checks, no ceiling ring, no illumination plane, no colour gate, no
    clutter split: on the bench's plain and tile-grid frames it names the cards
    and puts F and B within about 0.15 px of the pipeline's (a test checks),
    while on a textured ceiling such as acoustic tiles its ceiling colour is
    wrong and F and B land pixels off (the pipeline's checks are what it
    leaves out). Its colour ranges suit the default scene colours only. It is
    a timing of the essential work, for the bench to print beside the vision
    and ArUco; not a bound, and not for guidance.

    Parameters
    ----------
    frame : numpy.ndarray
        uint8 BGR camera frame.
    params : RobotParams, optional
        Camera geometry (eq. 2).
    vision : VisionParams, optional
        The box margin, the ramp, the smallest card side and the outline's
        solidity and rectangle-fill bounds are taken from it.

    Returns
    -------
    list of ceilnav.vision.Observation
        One per card found, unsorted.

    Raises
    ------
    ValueError
        If the frame is not a uint8 BGR image of the camera's size.

    References
    ----------
    Shih & Ku (2016), eqs. (2) and (6)-(8).
    """
    params = params if params is not None else RobotParams()
    validate_frame(frame, params)  # as observe does: a clear error for a wrong frame
    vp = vision if vision is not None else VisionParams()
    f = _REFERENCE_FIND_FACTOR
    h, w = frame.shape[:2]
    small = cv2.resize(np.ascontiguousarray(frame[::f]), (w // f, -(-h // f)),
                       interpolation=cv2.INTER_NEAREST)
    yellow = cv2.inRange(small, *_REFERENCE_YELLOW)
    contours, _ = cv2.findContours(yellow, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    s = params.metres_per_pixel
    min_px = (vp.card_side_m[0] / (s * f)) ** 2 * 0.5
    found = [b for b in map(cv2.boundingRect, contours) if b[2] * b[3] >= min_px]
    out = []
    for x, y, bw, bh in found:
        if any(b != (x, y, bw, bh) and b[0] <= x and b[1] <= y and x + bw <= b[0] + b[2]
               and y + bh <= b[1] + b[3] for b in found):
            continue  # a part of a card's yellow field that its glyph cuts off at this scale
        xa, ya = max(x - 2, 0), max(y - 2, 0)
        xb, yb = min(x + bw + 2, small.shape[1]), min(y + bh + 2, small.shape[0])
        sub = np.ascontiguousarray(small[ya:yb, xa:xb])
        y_mask = yellow[ya:yb, xa:xb]
        ring = np.full(y_mask.shape, 255, np.uint8)
        ring[y - ya:y - ya + bh, x - xa:x - xa + bw] = 0
        mean_y, sd_y = cv2.meanStdDev(sub, mask=y_mask)
        refs = np.array([cv2.mean(sub, cv2.inRange(sub, *_REFERENCE_BLUE))[:3],
                         mean_y.ravel(), cv2.mean(sub, ring)[:3]]).T
        unmix = unmix_matrix(refs, vp.ramp)
        if unmix is None:
            continue
        m = vp.box_margin_px
        c0, r0 = max(x * f - m, 0), max(y * f - m, 0)
        c1, r1 = min((x + bw) * f + m, w), min((y + bh) * f + m, h)
        roi = frame[r0:r1, c0:c1]
        # sensor noise on the card's yellow: the box filter the pipeline uses
        roi = cv2.blur(roi, (3, 3)) if float(sd_y.max()) > 1.0 else roi.copy()
        weights = cv2.transform(roi, unmix)  # blue, yellow, card
        hh, ww = weights.shape[:2]
        planes = np.empty((3, hh, ww), np.uint8)
        cv2.split(weights, [planes[0], planes[1], planes[2]])
        (bm, bcs, brs), (ym, ycs, yrs) = plane_moments(planes[:2].reshape(2 * hh, ww), 2, c0, r0)
        if bm < 4.0 or ym < 4.0:
            continue
        fc, bc, fr, br = bcs / bm, ycs / ym, brs / bm, yrs / ym
        d = np.array([bc - fc, br - fr])
        norm = float(np.hypot(*d))
        if norm < 1e-6:
            continue
        halves = half_plane_mask((hh, ww), (0.5 * (fc + bc), 0.5 * (fr + br)), d / norm,
                                 lo=(c0, r0), copies=2)
        blue_pos, yellow_pos = plane_moments(
            cv2.multiply(planes[:2].reshape(2 * hh, ww), halves, scale=1.0 / 255.0), 2, c0, r0)
        card = cv2.threshold(planes[2], 127, 255, cv2.THRESH_BINARY)[1]
        shape = outline_shape(card, bm + ym)
        if shape is None:
            continue
        _, _, solidity, rect_fill = shape
        touches = bool((r0 == 0 and card[0].any()) or (r1 == h and card[-1].any())
                       or (c0 == 0 and card[:, 0].any()) or (c1 == w and card[:, -1].any()))

        sums = HalfPlaneSums.from_pixel_moments(
            ((bm, bcs, brs), (ym, ycs, yrs), blue_pos, yellow_pos), params)
        out.append(Observation(
            F=sums.blue_first / bm, B=sums.yellow_first / ym, F_px=np.array([fc, fr]),
            B_px=np.array([bc, br]), n_blue=int(round(bm)), n_yellow=int(round(ym)),
            complete=bool(solidity >= vp.min_solidity and rect_fill >= vp.min_rect_fill
                          and not touches),
            touches_border=touches, box_px=(c0, r0, c1, r1), sums=sums,
            area_px=int(round(bm + ym)), solidity=solidity, rect_fill=rect_fill))
    return out


#: glibc's mallopt parameters: free memory kept at the heap's top before it is returned to
#: the system, and the extra asked for whenever the heap grows.
_M_TRIM_THRESHOLD, _M_TOP_PAD = -1, -2


def steady_heap() -> bool:
    """Let this process keep the memory it frees (glibc), so that no timing pays page faults.

    By default glibc returns the top of its heap to the system whenever more
    than 128 kB lie free there (a threshold it raises only after freeing a
    larger block it had mapped on its own). Both readers allocate and free
    images of a few hundred kB per frame, so whether a pass pays for faulting
    them in again depends on what the process did before: with the same code
    and frames, ArUco took 0.8-0.9 or 1.6-1.8 ms per noise-free plain-ceiling
    frame and the vision 0.66-0.69 or 0.91-1.07 ms per realistic tile-grid
    frame, run to run (a 2-core machine under a load of 9-11). A camera loop, which
    frees a frame-sized buffer every frame, raises the threshold past what
    either reader frees; this call sets it so (32 MB kept, the heap grown
    4 MB at a time). It changes only how much freed memory the process holds.

    Returns
    -------
    bool
        Whether it was set (False where the C library is not glibc).
    """
    try:
        mallopt = ctypes.CDLL("libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    return bool(mallopt(_M_TRIM_THRESHOLD, 32 << 20)) and bool(mallopt(_M_TOP_PAD, 4 << 20))


def _median_ms(t: np.ndarray) -> float:
    return 1e3 * float(np.median(t.min(axis=0)))


def bench_vision(
    n_frames: int = 40,
    rng: np.random.Generator | None = None,
    params: RobotParams | None = None,
    repeats: int = 5,
    degradation=None,
    ceiling=None,
) -> dict:
    """Time observe + classify against ``cv2.aruco`` detectMarkers on the same frames.

    Frames: one card of the default design under a robot at a random pose
    near it (whole card in view), rendered by :class:`ceilnav.camera.CeilingCamera`;
    the ArUco frames put a DICT_4X4_50 marker of the card's footprint
    (:func:`aruco_design`, a square of the card's area) at the card's place on the
    same ceiling, rendered by the same camera. The tracked sequence is the robot driving past a card
    (0.1 m/s at 7 frames/s, turning slowly), observed through a
    :class:`~ceilnav.vision.Tracker` (the default one, which carries quiet cards, and
    ``Tracker(carry=False)``, which runs the region search on every tracked frame).
    Every timing runs on one OpenCV thread, in a process that keeps the memory it
    frees (:func:`steady_heap`, as a camera loop's does).
    Each pass runs one method over all its frames in turn, as a camera loop
    does (each frame new, the method's code warm), and the passes of the two
    methods alternate so that machine load hits both alike; each frame's
    fastest of ``repeats`` passes is kept (the cost without preemption by other
    processes) and each figure is the median of these over the frames. The
    ``cold_`` figures time the methods interleaved frame by frame instead, so
    that each call finds its code and data evicted by the other method's.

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
        Applied to every frame (both kinds); noise-free frames if None.
        :data:`ceilnav.camera.REALISTIC_CAMERA` is what a good camera gives.
    ceiling : ceilnav.ceilings.Ceiling, optional
        The ceiling under the cards and markers (its texture tiles the world);
        the plain ceiling of :class:`~ceilnav.camera.SceneColours` if None.

    Returns
    -------
    dict
        ``observe_classify_ms``, ``tracked_ms``, ``aruco_ms``, ``ratio``
        (aruco / ours, full frames), ``tracked_ratio`` (aruco / tracked),
        ``carried_ms`` and ``carried_ratio`` (the same sequence through
        ``Tracker(carry=True)``),
        ``cold_observe_classify_ms``, ``cold_aruco_ms``, ``cold_ratio``, ``reference_ms``,
        ``reference_ratio`` and ``reference_named`` (:func:`reference_reader` + classify on
        the same frames, for reference),
        ``recognised`` and ``aruco_detected`` (fractions of frames), ``ceiling``
        (its name), ``frames`` (:func:`frames_label` of ``degradation``), ``n_frames``,
        ``repeats``.
    """
    params = params if params is not None else RobotParams()
    rng = rng if rng is not None else np.random.default_rng(0)
    n_frames = validate.count("n_frames", n_frames)
    repeats = validate.count("repeats", repeats)
    table = default_table(params)
    detector = _aruco_detector()
    ours, theirs, truth, seq = _frames(n_frames, rng, params, degradation, ceiling)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    steady_heap()
    clock = time.perf_counter
    t = {k: np.full((repeats, n_frames), np.inf)
         for k in ("ours", "aruco", "track", "carry", "cold_ours", "cold_aruco", "reference")}
    recognised = detected = reference_named = 0
    try:
        for rep in range(repeats):
            for k, frame in enumerate(ours):
                t0 = clock()
                matches = [table.classify(o) for o in observe(frame, params)]
                t["ours"][rep, k] = clock() - t0
                if rep == 0:
                    recognised += any(m is not None and m.symbol == truth[k] for m in matches)
            for k, frame in enumerate(ours):
                t0 = clock()
                matches = [table.classify(o) for o in reference_reader(frame, params)]
                t["reference"][rep, k] = clock() - t0
                if rep == 0:
                    reference_named += any(m is not None and m.symbol == truth[k]
                                           for m in matches)
            for k, frame in enumerate(theirs):
                t0 = clock()
                _, ids, _ = detector.detectMarkers(frame)
                t["aruco"][rep, k] = clock() - t0
                if rep == 0:
                    detected += ids is not None and SYMBOLS.index(truth[k]) in ids.ravel().tolist()
            for key, carry in (("track", False), ("carry", True)):
                tracker = Tracker(params, carry=carry)
                for k, frame in enumerate(seq):
                    t0 = clock()
                    for o in tracker.update(frame):
                        table.classify(o)
                    t[key][rep, k] = clock() - t0
            for k, (frame, aruco_frame) in enumerate(zip(ours, theirs, strict=True)):
                t0 = clock()
                for o in observe(frame, params):
                    table.classify(o)
                t1 = clock()
                detector.detectMarkers(aruco_frame)
                t["cold_ours"][rep, k] = t1 - t0
                t["cold_aruco"][rep, k] = clock() - t1
    finally:
        cv2.setNumThreads(threads)
    ms = {k: _median_ms(v) for k, v in t.items()}
    return {
        "observe_classify_ms": ms["ours"],
        "tracked_ms": ms["track"],
        "aruco_ms": ms["aruco"],
        "ratio": ms["aruco"] / ms["ours"],
        "tracked_ratio": ms["aruco"] / ms["track"],
        "carried_ms": ms["carry"],
        "carried_ratio": ms["aruco"] / ms["carry"],
        "cold_observe_classify_ms": ms["cold_ours"],
        "cold_aruco_ms": ms["cold_aruco"],
        "cold_ratio": ms["cold_aruco"] / ms["cold_ours"],
        "reference_ms": ms["reference"],
        "reference_ratio": ms["aruco"] / ms["reference"],
        "reference_named": reference_named / n_frames,
        "recognised": recognised / n_frames,
        "aruco_detected": detected / n_frames,
        "ceiling": "plain" if ceiling is None else ceiling.name,
        "frames": frames_label(degradation),
        "n_frames": n_frames,
        "repeats": repeats,
    }


def _verdict(r) -> str:
    """Whether a result meets the targets of its kind of frames (:data:`BENCH_TARGETS`)."""
    tg = BENCH_TARGETS.get(r["frames"])
    if tg is None:
        return ""
    misses = []
    if r["observe_classify_ms"] > tg["full_ms"]:
        misses.append(f"full > {tg['full_ms']:g} ms")
    if r["ratio"] < tg["ratio"]:
        misses.append(f"< {tg['ratio']:g}x")
    if r["carried_ms"] > tg["tracked_ms"]:
        misses.append(f"tracked > {tg['tracked_ms']:g} ms")
    return "meets" if not misses else "misses: " + ", ".join(misses)


def format_bench(results) -> str:
    """Text report of :func:`bench_vision`: one result or a list of them (frames x ceilings).

    The table's tracked column is the default :class:`~ceilnav.vision.Tracker` (``carried_ms``,
    what guidance runs); the region search (``tracked_ms``) follows on its own line. Each
    row says whether it meets the targets of its kind of frames (:data:`BENCH_TARGETS`).
    """
    results = [results] if isinstance(results, dict) else list(results)
    r0 = results[0]
    lines = [
        f"{r0['n_frames']} frames x {r0['repeats']} passes, 800 x 480, one OpenCV thread, freed "
        "memory kept (steady_heap); ms per frame, median over the frames of each frame's "
        "fastest pass",
        f"{'frames':17s} {'ceiling':22s} {'full':>6s} {'tracked':>8s} {'aruco':>7s}  "
        f"{'ratio aruco / ours':>18s}  {'named':>5s} {'aruco':>5s}  targets",
    ]
    for r in results:
        lines.append(
            f"{r['frames']:17s} {r['ceiling']:22s} {r['observe_classify_ms']:6.3f} "
            f"{r['carried_ms']:8.3f} {r['aruco_ms']:7.3f}  {r['ratio']:8.2f} full "
            f"{r['carried_ratio']:4.1f} tr  {100 * r['recognised']:4.0f}% "
            f"{100 * r['aruco_detected']:4.0f}%  {_verdict(r)}"
        )
    lines.append("tracked: the default Tracker(), as guidance uses it (a quiet card skips the "
                 "coarse stage); with the region search on every tracked frame "
                 "(Tracker(carry=False)): "
                 + "; ".join(f"{r['frames']}, {r['ceiling']} {r['tracked_ms']:.3f} ms "
                             f"({r['tracked_ratio']:.1f}x)" for r in results))
    lines.append("targets (one OpenCV thread): " + "; ".join(
        f"{kind}: full <= {tg['full_ms']:g} ms and >= {tg['ratio']:g}x aruco, tracked <= "
        f"{tg['tracked_ms']:g} ms" for kind, tg in BENCH_TARGETS.items()))
    lines.append("reference reader, not a bound (reference_reader: the least a complete reader "
                 "does, find on 1/8 scale by one colour range, unmix, moments, half-planes, "
                 "outline, classify; no checks, no gate; default card colours only): " + "; ".join(
                     f"{r['frames']}, {r['ceiling']} {r['reference_ms']:.3f} ms "
                     f"({r['reference_ratio']:.2f}x aruco, {100 * r['reference_named']:.0f}% "
                     "named)" for r in results))
    lines.append("interleaved frame by frame with aruco (each call's code and data evicted by "
                 "the other's): " + "; ".join(
                     f"{r['frames']}, {r['ceiling']} {r['cold_observe_classify_ms']:.3f} vs "
                     f"{r['cold_aruco_ms']:.3f} ms ({r['cold_ratio']:.2f}x)" for r in results))
    return "\n".join(lines)
