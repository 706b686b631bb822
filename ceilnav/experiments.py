"""Recognition experiments: the paper's 360 trials, its Table 1, and what lies beyond them.

The paper (section 5.1) tests every one of its 36 landmarks from 10 orientations
with the robot directly underneath, 360 trials, and reports 100 % accuracy;
Table 1 lists each landmark's nearest neighbour among the templates and the
1-norm distance to it. This module reruns that experiment on the package's
synthetic camera (:class:`ceilnav.camera.CeilingCamera`), then goes past it:

* **degradation sweeps** (:func:`degradation_sweep`) -- accuracy against sensor
  noise, defocus blur, illumination gain, ceiling height (image scale +-10 %),
  the landmark's offset from the image centre, and partial views (the card cut
  by the image border);
* the **same sweeps for an ArUco marker** (:func:`aruco_sweep`) of the same
  footprint (``cv2.aruco`` ``DICT_4X4_50``), rendered by the same camera with
  the same degradations (:func:`aruco_design`, :data:`ARUCO_COLOURS`);
* **rejection** (:func:`rejection_experiment`): blue and yellow things that are
  not landmarks, and damaged cards (occluders over part of the glyph), must be
  rejected, not misnamed.

Every trial ends in one of three outcomes: *correct* (the landmark is named
with its own symbol), *rejected* (nothing is named) or *misnamed* (another
symbol is named). Functions take a seeded :class:`numpy.random.Generator`,
return plain arrays in frozen dataclasses and never plot; the figures of
:mod:`ceilnav.figures.recognition` draw them.

References
----------
.. [1] Shih & Ku (2016), section 3 (eqs. 6-8), section 4.1 (theta = phi - alpha),
   section 4.2 (the distance delta), section 5.1 and Table 1.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import cv2
import numpy as np

from .camera import CeilingCamera, Degradation, Disc, Rectangle, SceneColours, Stripe
from .features import feature_points
from .frames import pixel_to_robot, robot_to_pixel, rotation_matrix, wrap_angle
from .landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from .recognition import TemplateTable
from .recognition import default_table as _recognition_default_table
from .robot import RobotParams
from .vision import Tracker, VisionParams, observe

__all__ = [
    "bench_vision",
    "format_bench",
    "CORRECT",
    "REJECTED",
    "MISNAMED",
    "PAPER_TABLE1",
    "Trials",
    "PaperResult",
    "SweepSpec",
    "SWEEPS",
    "SweepResult",
    "Table1",
    "InvarianceResult",
    "RejectionResult",
    "ARUCO_COLOURS",
    "ARUCO_DICTIONARY",
    "aruco_design",
    "aruco_glyph_mask",
    "detect_aruco",
    "default_table",
    "table1",
    "paper_experiment",
    "degradation_sweep",
    "aruco_sweep",
    "sweep_pair",
    "sweep_frames",
    "rejection_experiment",
    "unknown_landmark_experiment",
    "NON_LANDMARK_KINDS",
    "pose_invariance",
    "demo_camera",
    "demo_frame",
    "confusion_matrix",
    "format_table1",
    "format_sweep",
    "recognize_main",
]

#: Trial outcomes.
CORRECT, REJECTED, MISNAMED = "correct", "rejected", "misnamed"

#: The paper's Table 1: landmark -> (nearest neighbour, 1-norm distance). The paper does
#: not state the unit of its distances (most likely camera pixels of its own cards).
PAPER_TABLE1 = MappingProxyType(
    {
        sym: (nn, dist)
        for sym, nn, dist in zip(
            SYMBOLS,
            "ISQ5EGUCEEBJ" "7V4R526BSC9S" "XO2SKU6DDO9E",
            (207, 175, 74, 198, 60, 152, 95, 107, 107, 61, 173, 63,
             107, 64, 60, 89, 152, 85, 182, 63, 60, 110, 72, 63,
             67, 106, 74, 66, 60, 240, 95, 64, 129, 67, 158, 92),
            strict=True,
        )
    }
)


# -- per-trial logs ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Trials:
    """Per-trial log of a recognition experiment (plain arrays, one entry per trial).

    Attributes
    ----------
    truth : numpy.ndarray of str, shape (n,)
        Symbol of the landmark in the frame; ``""`` for a scene without one.
    predicted : numpy.ndarray of str, shape (n,)
        Symbol named for the landmark (the observation nearest its true
        position); ``""`` when nothing was named (rejected). For a scene without
        a landmark, the first symbol named anywhere in the frame.
    distance_m : numpy.ndarray of float, shape (n,)
        Template distance of the named symbol (metres, 1-norm over the eight
        feature coordinates); NaN when nothing was named or the detector has no
        distance (ArUco).
    detected : numpy.ndarray of bool, shape (n,)
        The detector found a candidate near the landmark (any candidate in the
        frame for a scene without a landmark), named or not.
    level : numpy.ndarray of float, shape (n,)
        The sweep level of the trial (NaN outside sweeps).
    orientation_rad : numpy.ndarray of float, shape (n,)
        Angle of the card's x-axis in the robot frame.
    n_spurious : numpy.ndarray of int, shape (n,)
        Symbols named elsewhere in the frame (not at the landmark).
    complete : numpy.ndarray of bool, shape (n,)
        The observation at the landmark was flagged ``complete`` by the vision
        (ArUco: detected).
    true_distance_m : numpy.ndarray of float, shape (n,)
        Template distance from the observation to the *true* symbol's template,
        named or not (NaN without an observation, for ArUco and non-landmarks):
        compare with the acceptance radius to see why a card was rejected.
    """

    truth: np.ndarray
    predicted: np.ndarray
    distance_m: np.ndarray
    detected: np.ndarray
    level: np.ndarray
    orientation_rad: np.ndarray
    n_spurious: np.ndarray
    complete: np.ndarray
    true_distance_m: np.ndarray

    @property
    def n(self) -> int:
        """Number of trials."""
        return int(self.truth.size)

    @property
    def outcome(self) -> np.ndarray:
        """Per trial :data:`CORRECT`, :data:`REJECTED` or :data:`MISNAMED`."""
        out = np.full(self.n, MISNAMED, dtype=object)
        out[self.rejected] = REJECTED
        out[self.correct] = CORRECT
        return out.astype(str)

    @property
    def correct(self) -> np.ndarray:
        """Boolean (n,): named with its own symbol."""
        return (self.predicted != "") & (self.predicted == self.truth)

    @property
    def rejected(self) -> np.ndarray:
        """Boolean (n,): nothing named."""
        return self.predicted == ""

    @property
    def misnamed(self) -> np.ndarray:
        """Boolean (n,): a wrong symbol named (for a non-landmark: any symbol)."""
        return (self.predicted != "") & (self.predicted != self.truth)

    @property
    def accuracy(self) -> float:
        """Fraction of trials named correctly."""
        return float(self.correct.mean()) if self.n else float("nan")

    def select(self, mask) -> Trials:
        """The trials where ``mask`` (boolean, (n,)) is True."""
        m = np.asarray(mask, dtype=bool)
        if m.shape != (self.n,):
            raise ValueError(f"mask must be a boolean array of shape ({self.n},), got {m.shape}")
        return Trials(*(getattr(self, f)[m] for f in _TRIAL_FIELDS))


_TRIAL_FIELDS = (
    "truth", "predicted", "distance_m", "detected", "level", "orientation_rad", "n_spurious",
    "complete", "true_distance_m",
)


def _per_level(mask: np.ndarray, level: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """Mean of ``mask`` over the trials at each of ``levels``, (k,)."""
    return np.array([mask[level == lv].mean() for lv in levels])


def _trials(rows: list[tuple]) -> Trials:
    cols = list(zip(*rows, strict=True)) if rows else [()] * len(_TRIAL_FIELDS)
    dtypes = (str, str, float, bool, float, float, int, bool, float)
    arrays = []
    for col, dt in zip(cols, dtypes, strict=True):
        a = np.array(col, dtype=dt) if col else np.zeros(0, dtype=dt)
        a.setflags(write=False)
        arrays.append(a)
    return Trials(*arrays)


def confusion_matrix(trials: Trials, symbols: str = SYMBOLS) -> np.ndarray:
    """Counts of (true symbol, named symbol), with a last column for "rejected".

    Parameters
    ----------
    trials : Trials
        A log whose ``truth`` values are in ``symbols``.
    symbols : str
        Row and column order.

    Returns
    -------
    numpy.ndarray of int, shape (len(symbols), len(symbols) + 1)
        ``m[i, j]`` trials of ``symbols[i]`` named ``symbols[j]``; ``m[i, -1]``
        rejected. Names outside ``symbols`` (e.g. an ArUco id >= 36) are not counted.

    Raises
    ------
    ValueError
        If a trial's true symbol is not in ``symbols``.
    """
    index = {s: i for i, s in enumerate(symbols)}
    m = np.zeros((len(symbols), len(symbols) + 1), dtype=int)
    for t, p in zip(trials.truth, trials.predicted, strict=True):
        if t not in index:
            raise ValueError(f"trial truth {t!r} is not one of the symbols {symbols!r}")
        if p == "":
            m[index[t], -1] += 1
        elif p in index:
            m[index[t], index[p]] += 1
    return m


# -- template tables -----------------------------------------------------------------------
def default_table():
    """The package's template table for its own 36 cards.

    See :func:`ceilnav.recognition.default_table`.
    """
    return _recognition_default_table()


def _match_fields(match) -> tuple[str, float]:
    """(symbol, distance in metres) of a recognition match; ("", nan) for None."""
    if match is None:
        return "", float("nan")
    return str(match.symbol), float(match.distance_m)


def _template_matrix(table) -> tuple[str, np.ndarray]:
    """Symbols and template feature points (n, 4, 2) of a template table."""
    syms = "".join(table.symbols)
    return syms, np.stack([np.asarray(t.points, dtype=float) for t in table.templates])


@dataclass(frozen=True, eq=False)
class Table1:
    """The paper's Table 1 for a template table: each landmark's nearest neighbour.

    Attributes
    ----------
    symbols : str
        The landmarks, in table order.
    nearest : tuple of str
        Nearest neighbour of each landmark among the others.
    distance_m : numpy.ndarray, shape (n,)
        The paper's distance delta to it (section 4.2): the sum of the 1-norms of
        the differences of F1, B1, F2 and B2, metres.
    distances_m : numpy.ndarray, shape (n, n)
        All pairwise distances (diagonal 0).
    """

    symbols: str
    nearest: tuple[str, ...]
    distance_m: np.ndarray
    distances_m: np.ndarray

    @property
    def min_distance_m(self) -> float:
        """Smallest nearest-neighbour distance: the table's recognition margin."""
        return float(self.distance_m.min())

    @property
    def closest_pair(self) -> tuple[str, str]:
        """The two landmarks closest to each other."""
        i = int(np.argmin(self.distance_m))
        return self.symbols[i], self.nearest[i]


def table1(table=None) -> Table1:
    """Nearest neighbour and 1-norm distance of every template (the paper's Table 1).

    Parameters
    ----------
    table : ceilnav.recognition.TemplateTable, optional
        The templates; :func:`default_table` if None.

    Returns
    -------
    Table1

    Raises
    ------
    ValueError
        If the table holds fewer than two templates.

    References
    ----------
    Shih & Ku (2016), Table 1 and the distance delta of section 4.2.
    """
    table = default_table() if table is None else table
    syms, feats = _template_matrix(table)
    if len(syms) < 2:
        raise ValueError(f"Table 1 needs at least two templates, got {len(syms)}")
    flat = feats.reshape(len(syms), 8)
    d = np.abs(flat[:, None, :] - flat[None, :, :]).sum(axis=2)
    masked = d + np.diag(np.full(len(syms), np.inf))
    j = np.argmin(masked, axis=1)
    dist = masked[np.arange(len(syms)), j]
    dist.setflags(write=False)
    d.setflags(write=False)
    return Table1(syms, tuple(syms[k] for k in j), dist, d)


def format_table1(result, per_row: int = 12, scale: float = 1000.0,
                  fmt: str = "{:.1f}") -> str:
    """Table 1 as text in the paper's layout: rows of ``per_row`` landmarks.

    Parameters
    ----------
    result : Table1 or mapping of str to (str, float)
        A :class:`Table1`, or ``{landmark: (nearest, distance)}`` such as
        :data:`PAPER_TABLE1` (then use ``scale=1``).
    per_row : int
        Landmarks per row block (the paper: 12).
    scale : float
        Multiplies the distances (1000: millimetres).
    fmt : str
        Format of one distance.

    Returns
    -------
    str
        Blocks of three lines ``Landmark`` / ``NN`` / ``Distance``.
    """
    if per_row < 1:
        raise ValueError(f"per_row must be >= 1, got {per_row!r}")
    if isinstance(result, Mapping):
        syms = "".join(result)
        result = Table1(syms, tuple(v[0] for v in result.values()),
                        np.array([float(v[1]) for v in result.values()]),
                        np.full((len(syms), len(syms)), np.nan))
    lines = []
    for a in range(0, len(result.symbols), per_row):
        idx = range(a, min(a + per_row, len(result.symbols)))
        cells = [[result.symbols[i], result.nearest[i], fmt.format(result.distance_m[i] * scale)]
                 for i in idx]
        w = max(max(len(c) for c in row) for row in cells)
        for k, head in enumerate(("Landmark", "NN", "Distance")):
            lines.append(f"{head:<9}" + "".join(f" {row[k]:>{w}}" for row in cells))
        lines.append("")
    return "\n".join(lines).rstrip("\n")


# -- ArUco, for comparison -----------------------------------------------------------------
#: The ArUco dictionary used for the comparison: 4x4 bits, 50 ids.
ARUCO_DICTIONARY = cv2.aruco.DICT_4X4_50

#: Printed ArUco colours: black ink on white paper (B, G, R), on the default ceiling.
ARUCO_COLOURS = SceneColours(blue_bgr=(32.0, 32.0, 32.0), yellow_bgr=(236.0, 236.0, 236.0))

_ARUCO_MODULES = 6  # 4 x 4 bits plus a one-module black border
_ARUCO_QUIET = 1  # white quiet zone, modules on each side


def aruco_glyph_mask(symbol: str, height_px: int, width_px: int) -> np.ndarray:
    """Black modules of the ``DICT_4X4_50`` marker with id ``SYMBOLS.index(symbol)``.

    A :class:`ceilnav.landmarks.CardDesign` ``glyph_mask``: True where the
    marker is black, resampled (nearest module) to ``height_px x width_px``.
    """
    if symbol not in SYMBOLS:
        raise ValueError(f"symbol must be one of {SYMBOLS!r}, got {symbol!r}")
    bits = _aruco_bits(SYMBOLS.index(symbol))
    last = _ARUCO_MODULES - 1
    rows = np.minimum((np.arange(height_px) + 0.5) * _ARUCO_MODULES // height_px, last).astype(int)
    cols = np.minimum((np.arange(width_px) + 0.5) * _ARUCO_MODULES // width_px, last).astype(int)
    return bits[np.ix_(rows, cols)]


def _aruco_bits(marker_id: int) -> np.ndarray:
    d = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY)
    img = cv2.aruco.generateImageMarker(d, int(marker_id), _ARUCO_MODULES, borderBits=1)
    return img == 0


def aruco_design(footprint_m: float | None = None) -> CardDesign:
    """A square ArUco card (``DICT_4X4_50``) as a :class:`~ceilnav.landmarks.CardDesign`.

    The marker (6 x 6 modules including its black border) sits in a white
    quiet zone one module wide, 8 x 8 modules in all. Symbol ``SYMBOLS[i]`` is
    marker id ``i``. Render it with :data:`ARUCO_COLOURS` (black "glyph" on a
    white "card").

    Parameters
    ----------
    footprint_m : float, optional
        Side of the square card. Default: the side of a square with the area of
        :data:`~ceilnav.landmarks.DEFAULT_DESIGN` (the same footprint).

    Returns
    -------
    CardDesign
    """
    side = (math.sqrt(DEFAULT_DESIGN.width_m * DEFAULT_DESIGN.height_m)
            if footprint_m is None else float(footprint_m))
    if not (math.isfinite(side) and side > 0):
        raise ValueError(f"footprint_m must be a positive number, got {footprint_m!r}")
    marker = side * _ARUCO_MODULES / (_ARUCO_MODULES + 2 * _ARUCO_QUIET)
    return CardDesign(
        width_m=side, height_m=side, glyph_box_m=(marker, marker), glyph_centre_m=(0.0, 0.0),
        stroke_m=marker / 10, glyph_mask=aruco_glyph_mask,
    )


def _aruco_detector():
    d = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY)
    return cv2.aruco.ArucoDetector(d, cv2.aruco.DetectorParameters())


def detect_aruco(frame: np.ndarray, detector=None) -> tuple[np.ndarray, np.ndarray]:
    """ArUco markers in a BGR frame: ids (k,) and centres (k, 2) in pixels (c, r).

    Parameters
    ----------
    frame : numpy.ndarray of uint8, shape (rows, cols, 3)
    detector : cv2.aruco.ArucoDetector, optional
        Default: ``DICT_4X4_50`` with OpenCV's default parameters.
    """
    det = _aruco_detector() if detector is None else detector
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    corners, ids, _ = det.detectMarkers(grey)
    if ids is None or len(ids) == 0:
        return np.zeros(0, int), np.zeros((0, 2))
    centres = np.array([np.asarray(c).reshape(4, 2).mean(axis=0) for c in corners])
    return np.asarray(ids).ravel().astype(int), centres


# -- scenes ----------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class _Scene:
    camera: CeilingCamera
    pose_world: np.ndarray
    degradation: Degradation | None
    truth: str
    level: float
    orientation_rad: float
    origin_robot: np.ndarray | None  # where the landmark origin is seen (robot frame), or None
    seed: int


def _pose_showing(lm: Landmark, origin_robot, theta_rad: float) -> np.ndarray:
    """Robot world pose with heading ``theta_rad`` that sees ``lm``'s origin at ``origin_robot``."""
    p = np.asarray(origin_robot, dtype=float)
    t = lm.origin - rotation_matrix(theta_rad) @ p
    return np.array([t[0], t[1], theta_rad])


def _card_angle_robot(lm: Landmark, theta_rad: float) -> float:
    """Angle of the card's x-axis in the frame of a robot with heading ``theta_rad``."""
    return float(wrap_angle(lm.card_pose_world[2] - theta_rad))


def _scene_under(cam, lm: Landmark, theta_rad: float, degradation, level: float,
                 seed: int) -> _Scene:
    """The robot directly under ``lm`` (its origin at the robot origin), heading ``theta_rad``."""
    return _Scene(cam, _pose_showing(lm, (0.0, 0.0), theta_rad), degradation, lm.symbol,
                  float(level), _card_angle_robot(lm, theta_rad), np.zeros(2), int(seed))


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


@dataclass(frozen=True)
class SweepSpec:
    """One degradation sweep: what changes and at which levels.

    Parameters
    ----------
    kind : str
        A key of :data:`SWEEPS`.
    levels : tuple of float
        Default levels.
    label : str
        Axis label of the level.
    description : str
        What one level means.
    """

    kind: str
    levels: tuple[float, ...]
    label: str
    description: str


#: The sweeps of :func:`degradation_sweep` with their default levels.
SWEEPS = MappingProxyType({
    "noise": SweepSpec(
        "noise", (0.0, 12.0, 24.0, 36.0, 48.0, 64.0), "sensor noise sigma [grey levels]",
        "additive Gaussian noise of this standard deviation on 8-bit frames",
    ),
    "blur": SweepSpec(
        "blur", (0.0, 2.0, 3.0, 4.0, 5.0, 6.5), "defocus blur sigma [px]",
        "Gaussian defocus of this sigma in pixels",
    ),
    "gain": SweepSpec(
        "gain", (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 3.0), "illumination gain",
        "the whole frame times this gain (1 = as rendered; > 1.25 saturates the ceiling)",
    ),
    "scale": SweepSpec(
        "scale", (0.9, 0.95, 0.98, 0.99, 1.0, 1.01, 1.02, 1.05, 1.1),
        "true / assumed metres per pixel",
        "ceiling height error: the image is formed at this multiple of 1.225 mm/px",
    ),
    "offset": SweepSpec(
        "offset", (0.0, 0.2, 0.4, 0.6, 0.8, 0.95), "offset [fraction of the way to the border]",
        "the landmark moved from the image centre towards the border along a random "
        "direction; 1 = the card touches the border",
    ),
    "partial": SweepSpec(
        "partial", (0.0, 0.05, 0.1, 0.2, 0.35, 0.5), "card cut off by the border [fraction]",
        "fraction of the card's extent beyond one image border (0 = touching it)",
    ),
})


def _check_kind(kind: str) -> SweepSpec:
    if kind not in SWEEPS:
        raise ValueError(f"kind must be one of {sorted(SWEEPS)}, got {kind!r}")
    return SWEEPS[kind]


def _check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {rng!r}")
    return rng


def _check_count(name: str, value) -> int:
    if not (isinstance(value, int) and value >= 1):
        raise ValueError(f"{name} must be an int >= 1, got {value!r}")
    return value


def _check_symbols(symbols: str, design: CardDesign) -> str:
    if not isinstance(symbols, str) or not symbols:
        raise ValueError(f"symbols must be a non-empty string of SYMBOLS, got {symbols!r}")
    for s in symbols:
        design.check_symbol(s)
    return symbols


def _sweep_scenes(kind, levels, symbols, design, colours, n_orientations, rng, params):
    """The scenes of a sweep; paired across levels (same symbols, angles, directions)."""
    spec = _check_kind(kind)
    levels = np.asarray(spec.levels if levels is None else levels, dtype=float)
    if levels.ndim != 1 or levels.size == 0 or not np.all(np.isfinite(levels)):
        raise ValueError(f"levels must be a non-empty 1-D sequence of numbers, got {levels!r}")
    _check_count("n_orientations", n_orientations)
    _check_validity(kind, levels)
    n_sym = len(symbols)
    phase = rng.uniform(0, 2 * np.pi / n_orientations, size=n_sym)
    thetas = phase[:, None] + 2 * np.pi * np.arange(n_orientations)[None, :] / n_orientations
    dir_angle = rng.uniform(0, 2 * np.pi, size=(n_sym, n_orientations))
    border = rng.integers(0, 4, size=(n_sym, n_orientations))
    seeds = rng.integers(0, 2**31 - 1, size=(levels.size, n_sym, n_orientations))
    cams: dict = {}
    scenes = []
    for li, level in enumerate(levels):
        mpp = params.metres_per_pixel * (level if kind == "scale" else 1.0)
        deg = None
        if kind == "noise" and level > 0:
            deg = Degradation(noise_sigma=level)
        elif kind == "blur" and level > 0:
            deg = Degradation(defocus_sigma_px=level)
        elif kind == "gain" and level != 1.0:
            deg = Degradation(gain=level)
        for si, sym in enumerate(symbols):
            key = (sym, mpp)
            if key not in cams:
                lm = Landmark(sym, 0.0, 0.0, 0.0, design=design)
                cams[key] = CeilingCamera([lm], params, colours, true_metres_per_pixel=mpp)
            cam = cams[key]
            lm = cam.landmarks[0]
            for k in range(n_orientations):
                theta = float(wrap_angle(thetas[si, k]))
                origin = np.zeros(2)
                if kind in ("offset", "partial"):
                    corners = _card_corners_robot(lm, theta)
                    if kind == "offset":
                        a = dir_angle[si, k]
                        d = np.array([math.cos(a), math.sin(a)])
                        origin = level * _free_travel(corners, d, params) * d
                    else:
                        d = np.array(((1, 0), (0, 1), (-1, 0), (0, -1))[border[si, k]], float)
                        extent = float(np.ptp(corners @ d))
                        origin = (_free_travel(corners, d, params) + level * extent) * d
                pose = _pose_showing(lm, origin, theta)
                psi_robot = _card_angle_robot(lm, theta)
                scenes.append(_Scene(cam, pose, deg, sym, float(level), psi_robot,
                                     origin * (mpp / params.metres_per_pixel),
                                     int(seeds[li, si, k])))
    return levels, scenes


def _check_validity(kind: str, levels: np.ndarray) -> None:
    if kind in ("noise", "blur") and np.any(levels < 0):
        raise ValueError(f"{kind} levels must be >= 0, got {levels.tolist()}")
    if kind in ("gain", "scale") and np.any(levels <= 0):
        raise ValueError(f"{kind} levels must be > 0, got {levels.tolist()}")
    if kind == "offset" and np.any((levels < 0) | (levels > 1)):
        raise ValueError(f"offset levels must be fractions in [0, 1], got {levels.tolist()}")
    if kind == "partial" and np.any((levels < 0) | (levels >= 1)):
        raise ValueError(f"partial levels must be fractions in [0, 1), got {levels.tolist()}")


# -- running trials ------------------------------------------------------------------------
_ASSOCIATE_M = 0.08  # an observation within this distance of the true origin is "the" landmark


def _capture(scene: _Scene) -> np.ndarray:
    rng = np.random.default_rng(scene.seed)
    return scene.camera.capture(scene.pose_world, scene.degradation, rng)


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


def _run(scenes, method: str, table=None, params=None, vision=None) -> Trials:
    params = params or RobotParams()
    detector = _aruco_detector() if method == "aruco" else None
    rows = []
    for sc in scenes:
        frame = _capture(sc)
        if method == "aruco":
            fields = _recognise_aruco(frame, sc, detector, params)
        else:
            fields, _ = _recognise_ours(frame, sc, table, params, vision)
        rows.append(_row(sc, fields))
    return _trials(rows)


# -- the paper's experiment ----------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PaperResult:
    """The paper's experiment: every landmark from several orientations, robot underneath.

    Attributes
    ----------
    trials : Trials
        One entry per (landmark, orientation).
    theta_rad : numpy.ndarray, shape (n,)
        True robot heading of each trial.
    theta_error_rad : numpy.ndarray, shape (n,)
        Heading from the landmark, theta = phi - alpha (section 4.1), minus the
        truth, wrapped to [-pi, pi); NaN where nothing was observed.
    symbols : str
        The landmarks tested.
    """

    trials: Trials
    theta_rad: np.ndarray
    theta_error_rad: np.ndarray
    symbols: str

    @property
    def accuracy(self) -> float:
        """Fraction of trials named correctly."""
        return self.trials.accuracy

    @property
    def confusion(self) -> np.ndarray:
        """:func:`confusion_matrix` of the trials over :attr:`symbols`."""
        return confusion_matrix(self.trials, self.symbols)


def paper_experiment(
    table=None,
    n_orientations: int = 10,
    rng: np.random.Generator | None = None,
    symbols: str = SYMBOLS,
    design: CardDesign = DEFAULT_DESIGN,
    degradation: Degradation | None = None,
    params: RobotParams | None = None,
    colours: SceneColours | None = None,
    vision: VisionParams | None = None,
) -> PaperResult:
    """Every landmark from ``n_orientations`` robot headings, robot directly underneath.

    The paper's section 5.1: "We had tested each landmark 10 times from
    different orientations (a total of 360 landmarks)". Here the headings of one
    landmark are evenly spaced with a random common phase; the robot stands at
    the landmark's origin (its F-B midpoint), where the paper recognises after
    the approach of eq. (11).

    Parameters
    ----------
    table : ceilnav.recognition.TemplateTable, optional
        The templates (default: :func:`default_table`, the package's own cards).
    n_orientations : int
        Headings per landmark (the paper: 10).
    rng : numpy.random.Generator
        Draws the headings' phases and the noise seeds. Required.
    symbols : str
        Landmarks to test (default all 36).
    design : CardDesign
        Card design of the landmarks shown.
    degradation : Degradation, optional
        Applied to every frame (default: clean frames).
    params, colours, vision : optional
        Camera geometry, printed colours and vision thresholds.

    Returns
    -------
    PaperResult
        ``len(symbols) * n_orientations`` trials, their headings and the heading
        error of theta = phi - alpha.

    Raises
    ------
    ValueError
        For a missing rng, a bad count or an unknown symbol.

    References
    ----------
    Shih & Ku (2016), section 5.1; section 4.1, theta = phi_i - alpha.
    """
    rng = _check_rng(rng)
    _check_count("n_orientations", n_orientations)
    symbols = _check_symbols(symbols, design)
    params = params or RobotParams()
    table = default_table() if table is None else table
    rows, thetas, errs = [], [], []
    for sym in symbols:
        phi = float(rng.uniform(-np.pi, np.pi))
        lm = Landmark(sym, float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), phi,
                      design=design)
        cam = CeilingCamera([lm], params, colours)
        phase = rng.uniform(0, 2 * np.pi / n_orientations)
        for k in range(n_orientations):
            theta = float(wrap_angle(phase + 2 * np.pi * k / n_orientations))
            sc = _scene_under(cam, lm, theta, degradation, float("nan"),
                              rng.integers(0, 2**31 - 1))
            fields, o = _recognise_ours(_capture(sc), sc, table, params, vision)
            err = float("nan") if o is None else float(wrap_angle((phi - o.alpha_rad) - theta))
            rows.append(_row(sc, fields))
            thetas.append(theta)
            errs.append(err)
    th = np.array(thetas)
    er = np.array(errs)
    th.setflags(write=False)
    er.setflags(write=False)
    return PaperResult(_trials(rows), th, er, symbols)


# -- sweeps --------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SweepResult:
    """Outcome rates of one detector over the levels of one sweep.

    Attributes
    ----------
    kind : str
        A key of :data:`SWEEPS`.
    method : str
        ``"ceilnav"`` (this package's cards and pipeline) or ``"aruco"``.
    levels : numpy.ndarray, shape (k,)
        The levels swept.
    trials : Trials
        Every trial; ``trials.level`` says its level.
    """

    kind: str
    method: str
    levels: np.ndarray
    trials: Trials

    def _rate(self, mask: np.ndarray) -> np.ndarray:
        return _per_level(mask, self.trials.level, self.levels)

    @property
    def n_per_level(self) -> np.ndarray:
        """Trials at each level, (k,)."""
        return np.array([int(np.sum(self.trials.level == lv)) for lv in self.levels])

    @property
    def correct_rate(self) -> np.ndarray:
        """Accuracy (named correctly) at each level, (k,)."""
        return self._rate(self.trials.correct)

    @property
    def rejected_rate(self) -> np.ndarray:
        """Fraction rejected (nothing named) at each level, (k,)."""
        return self._rate(self.trials.rejected)

    @property
    def misnamed_rate(self) -> np.ndarray:
        """Fraction misnamed at each level, (k,)."""
        return self._rate(self.trials.misnamed)

    @property
    def spec(self) -> SweepSpec:
        """The :class:`SweepSpec` of :attr:`kind`."""
        return SWEEPS[self.kind]


def degradation_sweep(
    kind: str,
    levels: Sequence[float] | None = None,
    *,
    rng: np.random.Generator,
    n_orientations: int = 2,
    table=None,
    symbols: str = SYMBOLS,
    design: CardDesign = DEFAULT_DESIGN,
    params: RobotParams | None = None,
    colours: SceneColours | None = None,
    vision: VisionParams | None = None,
) -> SweepResult:
    """Recognition of this package's cards against one degradation.

    For every level, every symbol is shown at ``n_orientations`` headings
    (evenly spaced, random phase); the same symbols, headings, directions and
    noise seeds are used at every level, so the curves are paired. Everything
    but the swept quantity is clean; see :data:`SWEEPS` for the kinds.

    Parameters
    ----------
    kind : str
        ``"noise"``, ``"blur"``, ``"gain"``, ``"scale"``, ``"offset"`` or ``"partial"``.
    levels : sequence of float, optional
        Levels (default ``SWEEPS[kind].levels``).
    rng : numpy.random.Generator
        Draws headings, directions and noise seeds.
    n_orientations : int
        Headings per symbol and level.
    table : ceilnav.recognition.TemplateTable, optional
        Templates (default :func:`default_table`).
    symbols : str
        Symbols shown.
    design, params, colours, vision : optional
        Card design, camera geometry, printed colours, vision thresholds.

    Returns
    -------
    SweepResult
        ``method == "ceilnav"``, ``len(levels) * len(symbols) * n_orientations`` trials.

    Raises
    ------
    ValueError
        For an unknown kind, levels out of range, a bad count, symbol or rng.
    """
    rng = _check_rng(rng)
    symbols = _check_symbols(symbols, design)
    params = params or RobotParams()
    table = default_table() if table is None else table
    lv, scenes = _sweep_scenes(kind, levels, symbols, design, colours, n_orientations, rng, params)
    lv.setflags(write=False)
    return SweepResult(kind, "ceilnav", lv, _run(scenes, "ours", table, params, vision))


def aruco_sweep(
    kind: str,
    levels: Sequence[float] | None = None,
    *,
    rng: np.random.Generator,
    n_orientations: int = 2,
    symbols: str = SYMBOLS,
    footprint_m: float | None = None,
    params: RobotParams | None = None,
) -> SweepResult:
    """The same sweep as :func:`degradation_sweep` for ArUco markers of the same footprint.

    The marker of symbol ``SYMBOLS[i]`` is ``DICT_4X4_50`` id ``i``
    (:func:`aruco_design`, :data:`ARUCO_COLOURS`), detected with
    ``cv2.aruco.ArucoDetector`` (default parameters) on the grey frame; a
    trial is correct when the marker is detected with its own id. With the same
    ``rng`` state the headings, directions and noise seeds equal those of
    :func:`degradation_sweep`.

    Parameters
    ----------
    kind, levels, rng, n_orientations, symbols, params
        As :func:`degradation_sweep`.
    footprint_m : float, optional
        Side of the square marker card (default: the area of the default card).

    Returns
    -------
    SweepResult
        ``method == "aruco"``.
    """
    rng = _check_rng(rng)
    design = aruco_design(footprint_m)
    symbols = _check_symbols(symbols, design)
    params = params or RobotParams()
    lv, scenes = _sweep_scenes(kind, levels, symbols, design, ARUCO_COLOURS, n_orientations, rng,
                               params)
    lv.setflags(write=False)
    return SweepResult(kind, "aruco", lv, _run(scenes, "aruco", params=params))


def sweep_frames(
    kind: str,
    levels: Sequence[float],
    *,
    symbol: str = "7",
    rng: np.random.Generator,
    method: str = "ceilnav",
    params: RobotParams | None = None,
) -> np.ndarray:
    """The frames one symbol is seen in at the levels of a sweep (for display).

    Parameters
    ----------
    kind, levels
        As :func:`degradation_sweep`.
    symbol : str
        The card (or ArUco id ``SYMBOLS.index(symbol)``) shown.
    rng : numpy.random.Generator
        Draws the heading, direction and noise (as the sweeps do).
    method : {"ceilnav", "aruco"}
        This package's card or the ArUco marker of the same footprint.
    params : RobotParams, optional

    Returns
    -------
    numpy.ndarray of uint8, shape (len(levels), rows, cols, 3)
    """
    rng = _check_rng(rng)
    if method not in ("ceilnav", "aruco"):
        raise ValueError(f"method must be 'ceilnav' or 'aruco', got {method!r}")
    design = DEFAULT_DESIGN if method == "ceilnav" else aruco_design()
    colours = None if method == "ceilnav" else ARUCO_COLOURS
    symbols = _check_symbols(symbol, design)
    params = params or RobotParams()
    _, scenes = _sweep_scenes(kind, levels, symbols, design, colours, 1, rng, params)
    return np.stack([_capture(sc) for sc in scenes])


def sweep_pair(
    kind: str,
    levels: Sequence[float] | None = None,
    *,
    seed: int = 0,
    n_orientations: int = 2,
    table=None,
    symbols: str = SYMBOLS,
) -> tuple[SweepResult, SweepResult]:
    """:func:`degradation_sweep` and :func:`aruco_sweep` with paired draws from one seed.

    Parameters
    ----------
    kind, levels, n_orientations, table, symbols
        As :func:`degradation_sweep` (``table`` is used for the ceilnav cards only).
    seed : int
        Seeds one fresh generator per method, so both see the same headings and noise.

    Returns
    -------
    (SweepResult, SweepResult)
        This package's cards, then ArUco, over the same levels, headings and noise.
    """
    ours = degradation_sweep(kind, levels, rng=np.random.default_rng(seed),
                             n_orientations=n_orientations, table=table, symbols=symbols)
    aru = aruco_sweep(kind, levels, rng=np.random.default_rng(seed),
                      n_orientations=n_orientations, symbols=symbols)
    return ours, aru


def format_sweep(ours: SweepResult, aruco: SweepResult | None = None) -> str:
    """A sweep as a text table: level, correct / rejected / misnamed of each method (%)."""
    head = f"{ours.spec.label:>38} | ceilnav: correct rejected misnamed"
    if aruco is not None:
        head += " | ArUco: correct misnamed"
    lines = [head]
    for i, level in enumerate(ours.levels):
        row = (f"{level:>38.4g} | {100 * ours.correct_rate[i]:>15.1f} "
               f"{100 * ours.rejected_rate[i]:>8.1f} {100 * ours.misnamed_rate[i]:>8.1f}")
        if aruco is not None:
            row += f" | {100 * aruco.correct_rate[i]:>14.1f} {100 * aruco.misnamed_rate[i]:>8.1f}"
        lines.append(row)
    return "\n".join(lines)


# -- rejection -----------------------------------------------------------------------------
#: Non-landmark scenes of :func:`rejection_experiment`.
NON_LANDMARK_KINDS = (
    "blue rectangle",
    "yellow rectangle",
    "blue stripe",
    "yellow disc",
    "yellow card, blue disc",
    "yellow card, blue bar",
    "blue card, yellow disc",
    "blue and yellow stripes",
)

#: Occluder colours of damaged cards (B, G, R): paint in the card's yellow, white tape, grey.
_OCCLUDER_COLOURS = (("yellow paint", None), ("white tape", (240.0, 240.0, 240.0)),
                     ("grey tape", (150.0, 150.0, 150.0)))


def _non_landmark_shapes(kind: str, rng: np.random.Generator, colours: SceneColours):
    """World shapes of one non-landmark scene, around the world origin."""
    blue, yellow = colours.blue_bgr, colours.yellow_bgr
    ang = float(rng.uniform(0, np.pi))
    cx, cy = rng.uniform(-0.12, 0.12, size=2)
    if kind == "blue rectangle":
        return [Rectangle(cx, cy, *rng.uniform(0.06, 0.3, size=2), ang, blue)]
    if kind == "yellow rectangle":
        return [Rectangle(cx, cy, *rng.uniform(0.06, 0.3, size=2), ang, yellow)]
    if kind == "blue stripe":
        half = rng.uniform(0.15, 0.4)
        d = half * np.array([math.cos(ang), math.sin(ang)])
        return [Stripe(cx - d[0], cy - d[1], cx + d[0], cy + d[1], rng.uniform(0.01, 0.04), blue)]
    if kind == "yellow disc":
        return [Disc(cx, cy, rng.uniform(0.03, 0.14), yellow)]
    w, h = rng.uniform(0.12, 0.22, size=2)
    e = rotation_matrix(ang)
    if kind == "yellow card, blue disc":
        off = e @ (rng.uniform(-0.3, 0.3, size=2) * (w, h))
        return [Rectangle(cx, cy, w, h, ang, yellow),
                Disc(cx + off[0], cy + off[1], rng.uniform(0.15, 0.3) * min(w, h), blue)]
    if kind == "yellow card, blue bar":
        off = e @ (rng.uniform(-0.25, 0.25, size=2) * (w, h))
        bar = Rectangle(cx + off[0], cy + off[1], 0.6 * w, rng.uniform(0.1, 0.25) * h,
                        ang + rng.uniform(-0.5, 0.5), blue)
        return [Rectangle(cx, cy, w, h, ang, yellow), bar]
    if kind == "blue card, yellow disc":
        return [Rectangle(cx, cy, w, h, ang, blue),
                Disc(cx, cy, rng.uniform(0.15, 0.3) * min(w, h), yellow)]
    if kind == "blue and yellow stripes":
        out = []
        for col, a in ((blue, ang), (yellow, ang + rng.uniform(0.5, 2.5))):
            d = 0.3 * np.array([math.cos(a), math.sin(a)])
            out.append(Stripe(cx - d[0], cy - d[1], cx + d[0], cy + d[1],
                              rng.uniform(0.02, 0.05), col))
        return out
    raise ValueError(f"unknown non-landmark kind {kind!r}; expected one of {NON_LANDMARK_KINDS}")


@dataclass(frozen=True, eq=False)
class RejectionResult:
    """Non-landmarks and damaged cards shown to the recogniser.

    Attributes
    ----------
    non_landmarks : Trials
        Scenes without any landmark (``truth == ""``); any symbol named is a misnaming.
    non_landmark_kind : numpy.ndarray of str, shape (n,)
        Which of :data:`NON_LANDMARK_KINDS` each scene shows.
    damaged : Trials
        Cards with an occluder over part of the glyph, robot underneath;
        ``damaged.level`` is the occluder's diameter over the glyph box height.
    ink_fraction : numpy.ndarray, shape (m,)
        Fraction of the glyph's ink under the occluder, per damaged trial.
    occluder : numpy.ndarray of str, shape (m,)
        Occluder material per damaged trial.
    damage_levels : numpy.ndarray
        The occluder sizes tried.
    """

    non_landmarks: Trials
    non_landmark_kind: np.ndarray
    damaged: Trials
    ink_fraction: np.ndarray
    occluder: np.ndarray
    damage_levels: np.ndarray

    @property
    def non_landmark_rejected_rate(self) -> float:
        """Fraction of non-landmark scenes in which nothing was named."""
        return float(self.non_landmarks.rejected.mean())

    def damaged_rates(self) -> dict[str, np.ndarray]:
        """Correct / rejected / misnamed fractions of damaged cards per damage level."""
        t = self.damaged
        return {name: _per_level(mask, t.level, self.damage_levels)
                for name, mask in ((CORRECT, t.correct), (REJECTED, t.rejected),
                                   (MISNAMED, t.misnamed))}


def rejection_experiment(
    rng: np.random.Generator,
    *,
    n_per_kind: int = 12,
    damage_levels: Sequence[float] = (0.1, 0.2, 0.3, 0.45, 0.6),
    symbols: str = SYMBOLS,
    n_damaged_per_symbol: int = 1,
    table=None,
    design: CardDesign = DEFAULT_DESIGN,
    params: RobotParams | None = None,
    colours: SceneColours | None = None,
    vision: VisionParams | None = None,
) -> RejectionResult:
    """Show non-landmarks and damaged cards; count what is rejected and what is misnamed.

    Non-landmarks are blue and yellow things on the ceiling (posters, lamps,
    cables and card-like composites of a yellow rectangle with a blue disc or
    bar, :data:`NON_LANDMARK_KINDS`), randomly sized and placed in view, with no
    card present. Damaged cards are the landmarks with a disc of yellow paint,
    white or grey tape over a random point of the glyph's ink.

    Parameters
    ----------
    rng : numpy.random.Generator
        Draws every scene.
    n_per_kind : int
        Scenes per non-landmark kind.
    damage_levels : sequence of float
        Occluder diameters as fractions of the glyph box height, each in (0, 1].
    symbols : str
        Cards damaged.
    n_damaged_per_symbol : int
        Damaged views per symbol and level.
    table, design, params, colours, vision : optional
        As :func:`paper_experiment`.

    Returns
    -------
    RejectionResult

    Raises
    ------
    ValueError
        For a bad count, level, symbol or rng.
    """
    rng = _check_rng(rng)
    symbols = _check_symbols(symbols, design)
    _check_count("n_per_kind", n_per_kind)
    _check_count("n_damaged_per_symbol", n_damaged_per_symbol)
    levels = np.asarray(damage_levels, dtype=float)
    if levels.ndim != 1 or levels.size == 0 or np.any((levels <= 0) | (levels > 1)):
        raise ValueError(f"damage_levels must be fractions in (0, 1], got {damage_levels!r}")
    params = params or RobotParams()
    colours = colours or SceneColours()
    table = default_table() if table is None else table
    scenes, kinds = [], []
    for kind in NON_LANDMARK_KINDS:
        for _ in range(n_per_kind):
            cam = CeilingCamera([], params, colours, distractors=_non_landmark_shapes(kind, rng,
                                                                                      colours))
            pose = np.array([0.0, 0.0, float(rng.uniform(-np.pi, np.pi))])
            scenes.append(_Scene(cam, pose, None, "", float("nan"), float("nan"), None,
                                 int(rng.integers(0, 2**31 - 1))))
            kinds.append(kind)
    non = _run(scenes, "ours", table, params, vision)
    dscenes, ink, occl = [], [], []
    box_h = design.glyph_box_m[1]
    for sym in symbols:
        lm = Landmark(sym, 0.0, 0.0, float(rng.uniform(-np.pi, np.pi)), design=design)
        blue_card = design.pixel_sets(sym)[0]
        blue_world = lm.card_to_world(blue_card)
        for level in levels:
            for _ in range(n_damaged_per_symbol):
                centre = blue_world[int(rng.integers(0, len(blue_world)))]
                radius = 0.5 * level * box_h
                name, col = _OCCLUDER_COLOURS[int(rng.integers(0, len(_OCCLUDER_COLOURS)))]
                col = colours.yellow_bgr if col is None else col
                occ = Disc(float(centre[0]), float(centre[1]), radius, col)
                cam = CeilingCamera([lm], params, colours, occluders=[occ])
                theta = float(rng.uniform(-np.pi, np.pi))
                dscenes.append(_scene_under(cam, lm, theta, None, level,
                                            rng.integers(0, 2**31 - 1)))
                ink.append(float(np.mean(np.hypot(*(blue_world - centre).T) < radius)))
                occl.append(name)
    dam = _run(dscenes, "ours", table, params, vision)
    arrays = [np.array(kinds), np.array(ink), np.array(occl), levels.copy()]
    for a in arrays:
        a.setflags(write=False)
    return RejectionResult(non, arrays[0], dam, arrays[1], arrays[2], arrays[3])


#: TemplateTable options carried over to the leave-one-out tables.
_TABLE_OPTIONS = ("norm", "reject_fraction", "scale_invariant", "mass_tolerance")


def unknown_landmark_experiment(
    rng: np.random.Generator,
    *,
    n_per_symbol: int = 3,
    symbols: str = SYMBOLS,
    base_table=None,
    make_table=None,
    design: CardDesign = DEFAULT_DESIGN,
    params: RobotParams | None = None,
    vision: VisionParams | None = None,
) -> Trials:
    """Leave one out: show each card to a table that does not know it; it must be rejected.

    For every symbol, a table is made from all templates of ``base_table``
    except that symbol's, and the card is shown from ``n_per_symbol`` headings
    with the robot underneath. A correct answer is a rejection; any symbol
    named is a misnaming (``Trials.misnamed``).

    Parameters
    ----------
    rng : numpy.random.Generator
    n_per_symbol : int
        Views of each unknown card.
    symbols : str
        Cards left out in turn (each must have a template in ``base_table``).
    base_table : ceilnav.recognition.TemplateTable, optional
        Default :func:`default_table`.
    make_table : callable, optional
        ``make_table(templates) -> TemplateTable``; default: a
        :class:`~ceilnav.recognition.TemplateTable` with the base table's
        options (norm, reject fraction, scale invariance, mass tolerance).
    design, params, vision : optional

    Returns
    -------
    Trials
        ``truth`` is the unknown card's symbol; ``predicted`` what was named.

    Raises
    ------
    ValueError
        For a bad count or rng, or a symbol without a template.
    """
    rng = _check_rng(rng)
    symbols = _check_symbols(symbols, design)
    _check_count("n_per_symbol", n_per_symbol)
    base = default_table() if base_table is None else base_table
    missing = [sym for sym in symbols if sym not in base.symbols]
    if missing:
        raise ValueError(f"symbols {missing} have no template in the base table")
    if make_table is None:
        options = {k: getattr(base, k) for k in _TABLE_OPTIONS if hasattr(base, k)}

        def make_table(templates):
            return TemplateTable(templates, **options)
    params = params or RobotParams()
    scenes_by_symbol = []
    for sym in symbols:
        table = make_table([t for t in base.templates if t.symbol != sym])
        lm = Landmark(sym, 0.0, 0.0, float(rng.uniform(-np.pi, np.pi)), design=design)
        cam = CeilingCamera([lm], params)
        for _ in range(n_per_symbol):
            theta = float(rng.uniform(-np.pi, np.pi))
            sc = _scene_under(cam, lm, theta, None, float("nan"), rng.integers(0, 2**31 - 1))
            scenes_by_symbol.append((sc, table))
    rows = []
    for sc, table in scenes_by_symbol:
        fields, _ = _recognise_ours(_capture(sc), sc, table, params, vision)
        rows.append(_row(sc, fields))
    return _trials(rows)


# -- invariance (notebook 02) ---------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class InvarianceResult:
    """One card seen from several robot poses: the feature points do not move.

    Attributes
    ----------
    symbol : str
    poses_world : numpy.ndarray, shape (n, 3)
        Robot poses of the views.
    points : numpy.ndarray, shape (n, 4, 2)
        Observed F1, B1, F2, B2 in the landmark frame (eqs. 6-8), metres.
    design_points : numpy.ndarray, shape (4, 2)
        The design's feature points (:meth:`CardDesign.feature_points`).
    alpha_rad : numpy.ndarray, shape (n,)
        Observed alpha (eq. 7) of each view.
    alpha_true_rad : numpy.ndarray, shape (n,)
        phi - theta: the alpha a perfect observation would give.
    origin_robot : numpy.ndarray, shape (n, 2)
        Where the landmark origin was seen in each view (robot frame).
    landmark : Landmark
        The card on the ceiling.
    """

    symbol: str
    poses_world: np.ndarray
    points: np.ndarray
    design_points: np.ndarray
    alpha_rad: np.ndarray
    alpha_true_rad: np.ndarray
    origin_robot: np.ndarray
    landmark: Landmark

    @property
    def spread_m(self) -> float:
        """Largest deviation of any observed coordinate from its mean over the views."""
        return float(np.max(np.abs(self.points - self.points.mean(axis=0))))

    @property
    def alpha_error_rad(self) -> np.ndarray:
        """Observed minus true alpha, wrapped, (n,)."""
        return wrap_angle(self.alpha_rad - self.alpha_true_rad)


def pose_invariance(
    symbol: str = "7",
    n_poses: int = 8,
    *,
    rng: np.random.Generator,
    max_offset: float = 0.7,
    design: CardDesign = DEFAULT_DESIGN,
    degradation: Degradation | None = None,
    params: RobotParams | None = None,
) -> InvarianceResult:
    """Observe one card from ``n_poses`` rotated and translated robot poses.

    Headings are evenly spaced over a full turn (random phase); the card's
    origin is moved a random fraction (up to ``max_offset``) of the way from the
    image centre to the border, so that rotation and translation change
    together.

    Parameters
    ----------
    symbol : str
    n_poses : int
    rng : numpy.random.Generator
    max_offset : float
        Largest offset, as a fraction of the free travel to the border, in [0, 1).
    design, degradation, params : optional

    Returns
    -------
    InvarianceResult

    Raises
    ------
    ValueError
        For a bad symbol, count, offset or rng; RuntimeError if a view sees no card.

    References
    ----------
    Shih & Ku (2016), section 3: the features are invariant to rotation and translation.
    """
    rng = _check_rng(rng)
    design.check_symbol(symbol)
    _check_count("n_poses", n_poses)
    if not 0 <= max_offset < 1:
        raise ValueError(f"max_offset must be in [0, 1), got {max_offset!r}")
    params = params or RobotParams()
    phi = float(rng.uniform(-np.pi, np.pi))
    lm = Landmark(symbol, 0.4, -0.3, phi, design=design)
    cam = CeilingCamera([lm], params)
    phase = rng.uniform(0, 2 * np.pi)
    poses, pts, alphas, alpha_true, origins = [], [], [], [], []
    for k in range(n_poses):
        theta = float(wrap_angle(phase + 2 * np.pi * k / n_poses))
        a = rng.uniform(0, 2 * np.pi)
        d = np.array([math.cos(a), math.sin(a)])
        origin = rng.uniform(0, max_offset) * _free_travel(_card_corners_robot(lm, theta), d,
                                                           params) * d
        pose = _pose_showing(lm, origin, theta)
        frame = cam.capture(pose, degradation, np.random.default_rng(int(rng.integers(2**31))))
        obs = [o for o in observe(frame, params) if o.complete]
        if not obs:
            raise RuntimeError(f"no complete card seen from pose {pose.tolist()}")
        fp = feature_points(obs[0])
        poses.append(pose)
        pts.append(np.asarray(fp))
        alphas.append(fp.alpha_rad)
        alpha_true.append(float(wrap_angle(phi - theta)))
        origins.append(obs[0].origin_robot)
    arrays = [np.array(poses), np.array(pts), design.feature_points(symbol), np.array(alphas),
              np.array(alpha_true), np.array(origins)]
    for x in arrays:
        x.setflags(write=False)
    return InvarianceResult(symbol, *arrays, lm)


def demo_camera(params: RobotParams | None = None) -> tuple[CeilingCamera, np.ndarray]:
    """A busy ceiling for showing the pipeline: two cards, a blue poster, a yellow lamp.

    Returns
    -------
    camera : CeilingCamera
    pose_world : numpy.ndarray, shape (3,)
        A robot pose that sees both cards whole and the distractors.
    """
    params = params or RobotParams()
    cards = [Landmark("7", 0.12, 0.05, np.radians(35.0)), Landmark("K", -0.27, -0.08,
                                                                 np.radians(-100.0))]
    distractors = [Rectangle(0.36, -0.13, 0.16, 0.09, 0.4, (190.0, 105.0, 40.0)),
                   Disc(-0.05, -0.21, 0.05, (70.0, 200.0, 230.0)),
                   Stripe(-0.5, 0.24, 0.1, 0.26, 0.018, (175.0, 95.0, 45.0))]
    return CeilingCamera(cards, params, distractors=distractors), np.array([0.0, 0.0, 0.15])


#: The degradation of :func:`demo_frame`: dim, uneven light, warm cast, noise, Bayer sensor.
DEMO_DEGRADATION = Degradation(noise_sigma=6.0, gain=0.8, gradient=0.7, gradient_angle_rad=2.4,
                               defocus_sigma_px=0.8, colour_cast=(0.92, 1.0, 1.08), bayer=True)


def demo_frame(seed: int = 0, degradation: Degradation | None = DEMO_DEGRADATION) -> np.ndarray:
    """A real-looking degraded frame of :func:`demo_camera` (uint8 BGR, 480 x 800)."""
    cam, pose = demo_camera()
    return cam.capture(pose, degradation, np.random.default_rng(seed))


# -- the command line ----------------------------------------------------------------------
_QUICK_SYMBOLS = "0O8BX7QI"


def recognize_main(stream=None, seed: int = 0, quick: bool = False) -> int:
    """Run the recognition experiments and print their table (``python -m ceilnav recognize``).

    Prints the margin of the template table (the paper's Table 1 in brief), the
    paper's experiment (every landmark from 10 orientations, 360 trials), a
    compact version of every degradation sweep for this package's cards beside
    ArUco, and the rejection of non-landmarks and damaged cards.

    Parameters
    ----------
    stream : file-like, optional
        Where to print (default ``sys.stdout``).
    seed : int
        Seed of every random draw.
    quick : bool
        A much smaller run (a few symbols and levels; for tests), not the paper's 360.

    Returns
    -------
    int
        0 when the paper's experiment is 100 % correct and no non-landmark is
        named, 1 otherwise.

    References
    ----------
    Shih & Ku (2016), section 5.1 and Table 1.
    """
    out = sys.stdout if stream is None else stream
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    table = default_table()
    t1 = table1(table)
    a, b = t1.closest_pair
    mode = "quick" if quick else "full"
    print(f"ceilnav recognize (seed {seed}, {mode} run)", file=out)
    print(f"templates: {len(t1.symbols)}; smallest nearest-neighbour distance "
          f"{t1.min_distance_m * 1000:.2f} mm ({a}-{b}); paper's smallest: "
          f"{min(v[1] for v in PAPER_TABLE1.values())} (its own unit)", file=out)
    syms = _QUICK_SYMBOLS if quick else SYMBOLS
    n_or = 2 if quick else 10
    paper = paper_experiment(table, n_or, rng, symbols=syms)
    tr = paper.trials
    err = np.degrees(np.nanmax(np.abs(paper.theta_error_rad)))
    print(f"paper's experiment: {len(syms)} landmarks x {n_or} orientations = {tr.n} trials: "
          f"{int(tr.correct.sum())} correct ({100 * tr.accuracy:.1f} %), "
          f"{int(tr.rejected.sum())} rejected, {int(tr.misnamed.sum())} misnamed; "
          f"heading theta = phi - alpha within {err:.2f} deg", file=out)
    sweep_syms = _QUICK_SYMBOLS[:4] if quick else SYMBOLS
    print("accuracy under degradations (ceilnav cards vs ArUco DICT_4X4_50, same footprint):",
          file=out)
    print(f"  {'sweep':<8} {'level':>7} {'ceilnav':>8} {'rejected':>9} {'misnamed':>9} "
          f"{'aruco':>7}", file=out)
    for kind, spec in SWEEPS.items():
        lv = spec.levels[:: 3 if quick else 2] + ((spec.levels[-1],) if not quick else ())
        lv = tuple(dict.fromkeys(lv))
        sub = int(rng.integers(2**31))
        ours, aru = sweep_pair(kind, lv, seed=sub, n_orientations=1, table=table,
                               symbols=sweep_syms)
        for i, level in enumerate(ours.levels):
            print(f"  {kind:<8} {level:>7.3g} {100 * ours.correct_rate[i]:>7.1f}% "
                  f"{100 * ours.rejected_rate[i]:>8.1f}% {100 * ours.misnamed_rate[i]:>8.1f}% "
                  f"{100 * aru.correct_rate[i]:>6.1f}%", file=out)
    rej = rejection_experiment(rng, n_per_kind=2 if quick else 6,
                               damage_levels=(0.2, 0.45) if quick else (0.1, 0.3, 0.6),
                               symbols=_QUICK_SYMBOLS[:4] if quick else SYMBOLS, table=table)
    nl = rej.non_landmarks
    print(f"non-landmarks: {nl.n} scenes, {int(nl.rejected.sum())} rejected "
          f"({100 * rej.non_landmark_rejected_rate:.1f} %), {int(nl.misnamed.sum())} named",
          file=out)
    unk = unknown_landmark_experiment(rng, n_per_symbol=1 if quick else 3,
                                      symbols=_QUICK_SYMBOLS[:4] if quick else SYMBOLS,
                                      base_table=table)
    print(f"unknown landmarks (left out of the table): {unk.n} views, "
          f"{int(unk.rejected.sum())} rejected, {int(unk.misnamed.sum())} named"
          + (": " + ", ".join(sorted({f"{t}->{p}" for t, p in zip(
              unk.truth[unk.misnamed], unk.predicted[unk.misnamed], strict=True)}))
             if unk.misnamed.any() else ""), file=out)
    rates = rej.damaged_rates()
    for i, level in enumerate(rej.damage_levels):
        print(f"damaged cards, occluder {level:.2f} x glyph height: "
              f"{100 * rates[CORRECT][i]:.1f} % correct, {100 * rates[REJECTED][i]:.1f} % "
              f"rejected, {100 * rates[MISNAMED][i]:.1f} % misnamed", file=out)
    print(f"done in {time.perf_counter() - t0:.1f} s", file=out)
    ok = tr.accuracy == 1.0 and not nl.misnamed.any()
    return 0 if ok else 1


# -- benchmark (a script that prints numbers, not a timed test) ---------------------------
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
    table = _recognition_default_table(params)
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
