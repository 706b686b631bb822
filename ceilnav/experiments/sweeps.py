"""Degradation sweeps: accuracy of the cards, and of ArUco markers, against one degradation.

Sensor noise, defocus blur, illumination gain, ceiling height (image scale
+-10 %), the landmark's offset from the image centre and partial views (the
card cut by the image border), each at the levels of :data:`SWEEPS`. The
scenes of a sweep are drawn from the caller's generator before any frame is
rendered, so a card sweep and an ArUco sweep from equal generators see the
same headings, directions and noise (:func:`sweep_pair`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .. import validate
from ..camera import Degradation, SceneColours
from ..frames import wrap_angle
from ..landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from ..recognition import TemplateTable, default_table
from ..robot import RobotParams
from ..vision import VisionParams
from .aruco import ARUCO_COLOURS, aruco_design
from .scenes import (
    _camera,
    _CameraSpec,
    _capture,
    _card_angle_robot,
    _card_corners_robot,
    _free_travel,
    _pose_showing,
    _run,
    _Scene,
)
from .settings import SWEEP_ORIENTATIONS, SWEEP_SEED
from .trials import Trials, _check_symbols, _per_level

__all__ = ["SweepSpec", "SWEEPS", "SweepResult", "degradation_sweep", "aruco_sweep",
           "sweep_pair", "sweep_frames", "format_sweep", "scale_invariant_sweep", "SweepCounts",
           "sweep_counts", "sweeps_from_records", "SCALE_INVARIANT"]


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
    unit : str
        Short unit of a level for tables (``"grey lvl"``, ``"px"``; ``"x"`` for a
        factor, ``"frac"`` for a fraction).
    """

    kind: str
    levels: tuple[float, ...]
    label: str
    description: str
    unit: str = ""


#: The sweeps of :func:`degradation_sweep` with their default levels.
SWEEPS = MappingProxyType({
    "noise": SweepSpec(
        "noise", (0.0, 12.0, 24.0, 36.0, 48.0, 64.0), "sensor noise sigma [grey levels]",
        "additive Gaussian noise of this standard deviation on 8-bit frames",
        "grey lvl",
    ),
    "blur": SweepSpec(
        "blur", (0.0, 2.0, 3.0, 4.0, 5.0, 6.5), "defocus blur sigma [px]",
        "Gaussian defocus of this sigma in pixels",
        "px",
    ),
    "gain": SweepSpec(
        "gain", (0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 3.0), "illumination gain",
        "the whole frame times this gain (1 = as rendered; > 1.25 saturates the ceiling)",
        "x",
    ),
    "scale": SweepSpec(
        "scale", (0.9, 0.95, 0.98, 0.99, 1.0, 1.01, 1.02, 1.05, 1.1),
        "true / assumed metres per pixel",
        "ceiling height error: the image is formed at this multiple of 1.225 mm/px",
        "x",
    ),
    "offset": SweepSpec(
        "offset", (0.0, 0.2, 0.4, 0.6, 0.8, 0.95), "offset [fraction of the way to the border]",
        "the landmark moved from the image centre towards the border along a random "
        "direction; 1 = the card touches the border",
        "frac",
    ),
    "partial": SweepSpec(
        "partial", (0.0, 0.05, 0.1, 0.2, 0.35, 0.5), "card cut off by the border [fraction]",
        "fraction of the card's extent beyond one image border (0 = touching it)",
        "frac",
    ),
})


def _check_kind(kind: str) -> SweepSpec:
    if kind not in SWEEPS:
        raise ValueError(f"kind must be one of {sorted(SWEEPS)}, got {kind!r}")
    return SWEEPS[kind]


def _sweep_scenes(kind, levels, symbols, design, colours, n_orientations, rng, params):
    """The scenes of a sweep; paired across levels (same symbols, angles, directions)."""
    spec = _check_kind(kind)
    levels = np.asarray(spec.levels if levels is None else levels, dtype=float)
    if levels.ndim != 1 or levels.size == 0 or not np.all(np.isfinite(levels)):
        raise ValueError(f"levels must be a non-empty 1-D sequence of numbers, got {levels!r}")
    n_orientations = validate.count("n_orientations", n_orientations)
    _check_validity(kind, levels)
    n_sym = len(symbols)
    phase = rng.uniform(0, 2 * np.pi / n_orientations, size=n_sym)
    thetas = phase[:, None] + 2 * np.pi * np.arange(n_orientations)[None, :] / n_orientations
    dir_angle = rng.uniform(0, 2 * np.pi, size=(n_sym, n_orientations))
    border = rng.integers(0, 4, size=(n_sym, n_orientations))
    seeds = rng.integers(0, 2**31 - 1, size=(levels.size, n_sym, n_orientations))
    cams: dict = {}  # one spec per card and scale, so the workers' camera memo hits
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
                cams[key] = _CameraSpec((lm,), params, colours, true_metres_per_pixel=mpp)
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
    executor=None,
    workers: int | None = None,
    progress: bool = False,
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
    executor, workers, progress : optional
        Where the trials run and whether a progress bar shows, as in
        :func:`ceilnav.studies.run_trials` (default: serial, silent); the
        result does not depend on them.

    Returns
    -------
    SweepResult
        ``method == "ceilnav"``, ``len(levels) * len(symbols) * n_orientations`` trials.

    Raises
    ------
    ValueError
        For an unknown kind, levels out of range, a bad count, symbol or rng.
    """
    rng = validate.rng("rng", rng)
    symbols = _check_symbols(symbols, design)
    params = params or RobotParams()
    table = default_table() if table is None else table
    lv, scenes = _sweep_scenes(kind, levels, symbols, design, colours, n_orientations, rng, params)
    lv.setflags(write=False)
    trials, _ = _run(scenes, "ceilnav", (table,), params, vision, executor=executor,
                     workers=workers, progress=progress)
    return SweepResult(kind, "ceilnav", lv, trials)


def aruco_sweep(
    kind: str,
    levels: Sequence[float] | None = None,
    *,
    rng: np.random.Generator,
    n_orientations: int = 2,
    symbols: str = SYMBOLS,
    footprint_m: float | None = None,
    params: RobotParams | None = None,
    executor=None,
    workers: int | None = None,
    progress: bool = False,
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
    kind, levels, rng, n_orientations, symbols, params, executor, workers, progress
        As :func:`degradation_sweep`.
    footprint_m : float, optional
        Side of the square marker card (default: the area of the default card).

    Returns
    -------
    SweepResult
        ``method == "aruco"``.
    """
    rng = validate.rng("rng", rng)
    design = aruco_design(footprint_m)
    symbols = _check_symbols(symbols, design)
    params = params or RobotParams()
    lv, scenes = _sweep_scenes(kind, levels, symbols, design, ARUCO_COLOURS, n_orientations, rng,
                               params)
    lv.setflags(write=False)
    trials, _ = _run(scenes, "aruco", params=params, executor=executor, workers=workers,
                     progress=progress)
    return SweepResult(kind, "aruco", lv, trials)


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
    rng = validate.rng("rng", rng)
    if method not in ("ceilnav", "aruco"):
        raise ValueError(f"method must be 'ceilnav' or 'aruco', got {method!r}")
    design = DEFAULT_DESIGN if method == "ceilnav" else aruco_design()
    colours = None if method == "ceilnav" else ARUCO_COLOURS
    symbols = _check_symbols(symbol, design)
    params = params or RobotParams()
    _, scenes = _sweep_scenes(kind, levels, symbols, design, colours, 1, rng, params)
    frames = np.stack([_capture(sc) for sc in scenes])
    _camera.cache_clear()
    return frames


def sweep_pair(
    kind: str,
    levels: Sequence[float] | None = None,
    *,
    seed: int = 0,
    n_orientations: int = 2,
    table=None,
    symbols: str = SYMBOLS,
    executor=None,
    workers: int | None = None,
    progress: bool = False,
) -> tuple[SweepResult, SweepResult]:
    """:func:`degradation_sweep` and :func:`aruco_sweep` with paired draws from one seed.

    Parameters
    ----------
    kind, levels, n_orientations, table, symbols, executor, workers, progress
        As :func:`degradation_sweep` (``table`` is used for the ceilnav cards only).
    seed : int
        Seeds one fresh generator per method, so both see the same headings and noise.

    Returns
    -------
    (SweepResult, SweepResult)
        This package's cards, then ArUco, over the same levels, headings and noise.
    """
    run = dict(executor=executor, workers=workers, progress=progress)
    ours = degradation_sweep(kind, levels, rng=np.random.default_rng(seed),
                             n_orientations=n_orientations, table=table, symbols=symbols, **run)
    aru = aruco_sweep(kind, levels, rng=np.random.default_rng(seed),
                      n_orientations=n_orientations, symbols=symbols, **run)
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


def scale_invariant_sweep(table=None, *, seed: int = SWEEP_SEED,
                          n_orientations: int = SWEEP_ORIENTATIONS, symbols: str | None = None,
                          executor=None, workers: int | None = None,
                          progress: bool = False) -> SweepResult:
    """The scale sweep with ``TemplateTable(..., scale_invariant=True)`` templates.

    Parameters
    ----------
    table : ceilnav.recognition.TemplateTable, optional
        Whose templates to use (default: :func:`ceilnav.recognition.default_table`);
        the new table has the default options apart from ``scale_invariant``.
    seed, n_orientations : int
        As :func:`sweep_pair` (default: the figures' :data:`SWEEP_SEED` and
        :data:`SWEEP_ORIENTATIONS`), so the result is paired with the ``scale``
        sweep of :func:`sweep_pair` for the same seed.
    symbols : str, optional
        As :func:`degradation_sweep` (all of the table's by default).
    executor, workers, progress : optional
        As :func:`degradation_sweep`.

    Returns
    -------
    SweepResult
    """
    base = default_table() if table is None else table
    si = TemplateTable(base.templates, scale_invariant=True)
    kw = {} if symbols is None else {"symbols": symbols}
    return degradation_sweep("scale", rng=np.random.default_rng(seed),
                             n_orientations=n_orientations, table=si, executor=executor,
                             workers=workers, progress=progress, **kw)


#: The label of the scale-invariant templates' curve in the scale sweep's records.
SCALE_INVARIANT = "ceilnav, scale-invariant templates"


@dataclass(frozen=True)
class SweepCounts:
    """Outcome counts per level of one detector over one sweep: what a results file keeps
    of a :class:`SweepResult`, with the same rates (so :func:`ceilnav.figures.recognition.
    plot_sweep` draws either).

    Attributes
    ----------
    kind : str
        A key of :data:`SWEEPS`.
    method : str
        ``"ceilnav"`` or ``"aruco"``.
    levels : numpy.ndarray, shape (k,)
    n_per_level, correct, rejected, misnamed : numpy.ndarray of int, shape (k,)
        Trials, and trials of each outcome, per level.
    """

    kind: str
    method: str
    levels: np.ndarray
    n_per_level: np.ndarray
    correct: np.ndarray
    rejected: np.ndarray
    misnamed: np.ndarray

    @classmethod
    def of(cls, result: SweepResult) -> SweepCounts:
        """The counts of a :class:`SweepResult`."""
        t = result.trials
        count = [np.array([int(np.sum(m & (t.level == lv))) for lv in result.levels])
                 for m in (t.correct, t.rejected, t.misnamed)]
        return cls(result.kind, result.method, np.asarray(result.levels, float),
                   result.n_per_level, *count)

    @classmethod
    def from_record(cls, kind: str, method: str, levels, record: dict) -> SweepCounts:
        """The counts of one method in a sweep's records (:func:`sweep_counts`)."""
        arr = {k: np.asarray(record[k], dtype=int) for k in ("n", "correct", "rejected",
                                                             "misnamed")}
        return cls(kind, method, np.asarray(levels, float), arr["n"], arr["correct"],
                   arr["rejected"], arr["misnamed"])

    def to_record(self) -> dict:
        """The JSON record of :meth:`from_record`."""
        return {"n": self.n_per_level.tolist(), "correct": self.correct.tolist(),
                "rejected": self.rejected.tolist(), "misnamed": self.misnamed.tolist()}

    def _rate(self, k: np.ndarray) -> np.ndarray:
        return k / np.maximum(self.n_per_level, 1)

    @property
    def correct_rate(self) -> np.ndarray:
        """Share named correctly at each level, (k,)."""
        return self._rate(self.correct)

    @property
    def rejected_rate(self) -> np.ndarray:
        """Share rejected at each level, (k,)."""
        return self._rate(self.rejected)

    @property
    def misnamed_rate(self) -> np.ndarray:
        """Share misnamed at each level, (k,)."""
        return self._rate(self.misnamed)

    @property
    def spec(self) -> SweepSpec:
        """The :class:`SweepSpec` of :attr:`kind`."""
        return SWEEPS[self.kind]


def sweep_counts(kind: str, *, seed: int = SWEEP_SEED, n_orientations: int = SWEEP_ORIENTATIONS,
                 symbols: str | None = None, executor=None, workers: int | None = None,
                 progress: bool = False) -> dict:
    """The registered sweep of ``kind`` (:func:`sweep_pair`, and for ``"scale"`` also
    :func:`scale_invariant_sweep`) as the records of its results file.

    Returns
    -------
    dict
        ``{"kind", "levels": [...], "methods": {"ceilnav": counts, "aruco": counts[,
        SCALE_INVARIANT: counts]}}``, each ``counts`` a :meth:`SweepCounts.to_record`.
    """
    kw = {} if symbols is None else {"symbols": symbols}
    run = dict(executor=executor, workers=workers, progress=progress)
    ours, aru = sweep_pair(kind, seed=seed, n_orientations=n_orientations, **kw, **run)
    methods = {"ceilnav": SweepCounts.of(ours), "aruco": SweepCounts.of(aru)}
    if kind == "scale":
        methods[SCALE_INVARIANT] = SweepCounts.of(scale_invariant_sweep(
            seed=seed, n_orientations=n_orientations, symbols=symbols, **run))
    return {"kind": kind, "levels": [float(v) for v in ours.levels],
            "methods": {k: c.to_record() for k, c in methods.items()}}


def sweeps_from_records(records: dict) -> dict[str, SweepCounts]:
    """The :class:`SweepCounts` of each method in a sweep's records (:func:`sweep_counts`)."""
    kind, levels = records["kind"], records["levels"]
    return {m: SweepCounts.from_record(kind, "aruco" if m == "aruco" else "ceilnav", levels, r)
            for m, r in records["methods"].items()}
