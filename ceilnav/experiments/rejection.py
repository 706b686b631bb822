"""Rejection: what is not a landmark, or no longer one, must be rejected, not misnamed.

Blue and yellow things that are not cards (:data:`NON_LANDMARK_KINDS`),
damaged cards (occluders over part of the glyph) and cards the template table
does not know (:func:`unknown_landmark_experiment`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .. import validate
from ..camera import Disc, Rectangle, SceneColours, Stripe
from ..frames import rotation_matrix
from ..landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from ..recognition import TemplateTable, default_table
from ..robot import RobotParams
from ..vision import VisionParams
from .scenes import _CameraSpec, _run, _Scene, _scene_under
from .settings import REJECTION_PER_KIND, REJECTION_SEED
from .trials import (
    CORRECT,
    MISNAMED,
    REJECTED,
    Trials,
    _check_symbols,
    _per_level,
)

__all__ = ["NON_LANDMARK_KINDS", "RejectionResult", "rejection_experiment",
           "unknown_landmark_experiment", "RejectionCounts", "rejection_counts"]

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
    executor=None,
    workers: int | None = None,
    progress: bool = False,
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
    executor, workers, progress : optional
        Where the trials run and whether a progress bar shows, as in
        :func:`ceilnav.studies.run_trials` (default: serial, silent); the
        result does not depend on them.

    Returns
    -------
    RejectionResult

    Raises
    ------
    ValueError
        For a bad count, level, symbol or rng.
    """
    rng = validate.rng("rng", rng)
    symbols = _check_symbols(symbols, design)
    n_per_kind = validate.count("n_per_kind", n_per_kind)
    n_damaged_per_symbol = validate.count("n_damaged_per_symbol", n_damaged_per_symbol)
    levels = np.asarray(damage_levels, dtype=float)
    if levels.ndim != 1 or levels.size == 0 or np.any((levels <= 0) | (levels > 1)):
        raise ValueError(f"damage_levels must be fractions in (0, 1], got {damage_levels!r}")
    params = params or RobotParams()
    colours = colours or SceneColours()
    table = default_table() if table is None else table
    scenes, kinds = [], []
    for kind in NON_LANDMARK_KINDS:
        for _ in range(n_per_kind):
            cam = _CameraSpec((), params, colours,
                              distractors=tuple(_non_landmark_shapes(kind, rng, colours)))
            pose = np.array([0.0, 0.0, float(rng.uniform(-np.pi, np.pi))])
            scenes.append(_Scene(cam, pose, None, "", float("nan"), float("nan"), None,
                                 int(rng.integers(0, 2**31 - 1))))
            kinds.append(kind)
    run = dict(executor=executor, workers=workers, progress=progress)
    non, _ = _run(scenes, "ceilnav", (table,), params, vision, **run)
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
                cam = _CameraSpec((lm,), params, colours, occluders=(occ,))
                theta = float(rng.uniform(-np.pi, np.pi))
                dscenes.append(_scene_under(cam, lm, theta, None, level,
                                            rng.integers(0, 2**31 - 1)))
                ink.append(float(np.mean(np.hypot(*(blue_world - centre).T) < radius)))
                occl.append(name)
    dam, _ = _run(dscenes, "ceilnav", (table,), params, vision, **run)
    arrays = [np.array(kinds), np.array(ink), np.array(occl), levels.copy()]
    for a in arrays:
        a.setflags(write=False)
    return RejectionResult(non, arrays[0], dam, arrays[1], arrays[2], arrays[3])


#: TemplateTable options carried over to the leave-one-out tables.
_TABLE_OPTIONS = ("norm", "reject_fraction", "scale_invariant", "mass_tolerance", "mass_shares")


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
    executor=None,
    workers: int | None = None,
    progress: bool = False,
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
        As :func:`paper_experiment`.
    executor, workers, progress : optional
        Where the trials run and whether a progress bar shows, as in
        :func:`ceilnav.studies.run_trials` (default: serial, silent); the
        result does not depend on them.

    Returns
    -------
    Trials
        ``truth`` is the unknown card's symbol; ``predicted`` what was named.

    Raises
    ------
    ValueError
        For a bad count or rng, or a symbol without a template.
    """
    rng = validate.rng("rng", rng)
    symbols = _check_symbols(symbols, design)
    n_per_symbol = validate.count("n_per_symbol", n_per_symbol)
    base = default_table() if base_table is None else base_table
    missing = [sym for sym in symbols if sym not in base.symbols]
    if missing:
        raise ValueError(f"symbols {missing} have no template in the base table")
    if make_table is None:
        options = {k: getattr(base, k) for k in _TABLE_OPTIONS if hasattr(base, k)}

        def make_table(templates):
            return TemplateTable(templates, **options)
    params = params or RobotParams()
    tables, scenes = [], []
    for sym in symbols:
        tables.append(make_table([t for t in base.templates if t.symbol != sym]))
        lm = Landmark(sym, 0.0, 0.0, float(rng.uniform(-np.pi, np.pi)), design=design)
        cam = _CameraSpec((lm,), params)
        for _ in range(n_per_symbol):
            theta = float(rng.uniform(-np.pi, np.pi))
            scenes.append(_scene_under(cam, lm, theta, None, float("nan"),
                                       rng.integers(0, 2**31 - 1), len(tables) - 1))
    trials, _ = _run(scenes, "ceilnav", tables, params, vision, executor=executor,
                     workers=workers, progress=progress)
    return trials


@dataclass(frozen=True)
class RejectionCounts:
    """What a results file keeps of a :class:`RejectionResult`: counts per non-landmark
    kind and per damage level (:func:`ceilnav.figures.recognition.plot_rejection` draws it).

    Attributes
    ----------
    kinds : tuple of str
        The non-landmark kinds, in :data:`NON_LANDMARK_KINDS` order.
    non_landmarks : dict of str to dict
        Per kind: ``n`` scenes, ``detected`` (passed the vision as a card candidate),
        ``rejected`` (nothing named) and ``misnamed`` (a symbol named).
    damage_levels : numpy.ndarray, shape (k,)
    damaged : dict of str to numpy.ndarray
        ``n``, ``correct``, ``rejected``, ``misnamed`` per damage level (int) and
        ``ink_fraction`` (the mean share of the glyph's ink covered).
    """

    kinds: tuple
    non_landmarks: dict
    damage_levels: np.ndarray
    damaged: dict

    @classmethod
    def of(cls, result: RejectionResult) -> RejectionCounts:
        """The counts of a :class:`RejectionResult`."""
        nl, kind = result.non_landmarks, result.non_landmark_kind
        kinds = tuple(k for k in NON_LANDMARK_KINDS if np.any(kind == k))
        per_kind = {}
        for k in kinds:
            mine = kind == k
            per_kind[k] = {"n": int(mine.sum()), **{name: int(getattr(nl, name)[mine].sum())
                                                    for name in ("detected", "rejected",
                                                                 "misnamed")}}
        d, lv = result.damaged, result.damage_levels
        damaged = {name: np.array([int(getattr(d, name)[d.level == v].sum()) for v in lv])
                   for name in ("correct", "rejected", "misnamed")}
        damaged["n"] = np.array([int(np.sum(d.level == v)) for v in lv])
        damaged["ink_fraction"] = np.array([float(result.ink_fraction[d.level == v].mean())
                                            for v in lv])
        return cls(kinds, per_kind, np.asarray(lv, float), damaged)

    @classmethod
    def from_record(cls, record: dict) -> RejectionCounts:
        """The counts in a results file's records (:meth:`to_record`)."""
        nl = {k: dict(v) for k, v in record["non_landmarks"].items()}
        damaged = {k: np.asarray(v, dtype=float if k == "ink_fraction" else int)
                   for k, v in record["damaged"].items()}
        return cls(tuple(nl), nl, np.asarray(record["damage_levels"], float), damaged)

    def to_record(self) -> dict:
        """JSON values: ``{"non_landmarks", "damage_levels", "damaged"}``."""
        return {"non_landmarks": self.non_landmarks,
                "damage_levels": [float(v) for v in self.damage_levels],
                "damaged": {k: v.tolist() for k, v in self.damaged.items()}}

    @property
    def n_non_landmarks(self) -> int:
        """Scenes without a landmark."""
        return sum(v["n"] for v in self.non_landmarks.values())

    @property
    def n_damaged(self) -> int:
        """Damaged cards shown."""
        return int(self.damaged["n"].sum())

    def damaged_rates(self) -> dict[str, np.ndarray]:
        """Correct / rejected / misnamed shares of damaged cards per damage level."""
        n = np.maximum(self.damaged["n"], 1)
        return {name: self.damaged[key] / n for name, key in
                ((CORRECT, "correct"), (REJECTED, "rejected"), (MISNAMED, "misnamed"))}


def rejection_counts(*, seed: int = REJECTION_SEED, n_per_kind: int = REJECTION_PER_KIND,
                     symbols: str | None = None, executor=None, workers: int | None = None,
                     progress: bool = False) -> dict:
    """The registered rejection experiment (:func:`rejection_experiment` from
    ``default_rng(seed)``) as the records of its results file (:meth:`RejectionCounts.to_record`).
    """
    kw = {} if symbols is None else {"symbols": symbols}
    res = rejection_experiment(np.random.default_rng(seed), n_per_kind=n_per_kind,
                               executor=executor, workers=workers, progress=progress, **kw)
    return RejectionCounts.of(res).to_record()
