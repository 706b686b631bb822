"""Cards and ArUco markers read on the ceilings people have.

For every generator of :data:`ceilnav.ceilings.GENERATORS`,
:func:`ceiling_rates` draws one ceiling and a set of views
(:func:`ceilnav.ceilings.views`: whole cards anywhere on its pattern, cards
cut by the image border, the bare ceiling), puts this package's card and an
ArUco ``DICT_4X4_50`` marker of the same footprint (:func:`aruco_design`) at
the *same* poses with the *same* noise, and scores both
(:func:`ceilnav.ceilings.score`): the share of whole cards named, any
misnamed, half-seen and bare views with a name, and, for the cards, the
smallest margin between the true template and the nearest wrong one.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .. import validate
from ..camera import Degradation
from ..ceilings import (
    CLUTTER_GENERATORS,
    GENERATORS,
    Survey,
    recogniser,
    score,
    touching_views,
    views,
)
from ..landmarks import DEFAULT_DESIGN, SYMBOLS
from .aruco import ARUCO_COLOURS, _aruco_detector, aruco_design, detect_aruco
from .invariance import DEMO_DEGRADATION

__all__ = ["CEILING_DEGRADATION", "CEILING_SEED", "CEILING_VIEWS", "CeilingRates",
           "ceiling_rates", "aruco_recogniser", "clutter_rates"]

#: Notebook 03's degradations at their moderate levels (its demonstration frame: dim,
#: uneven light, a colour cast, defocus, the Bayer mosaic and sensor noise).
CEILING_DEGRADATION: Degradation = dataclasses.replace(DEMO_DEGRADATION, noise_bank=True)
#: Seed of the ceilings and their views in notebook 03 and its figure.
CEILING_SEED = 11
#: Whole-card views per ceiling in notebook 03 (36: every card once; 360 in all).
CEILING_VIEWS = 36


@dataclass(frozen=True, eq=False)
class CeilingRates:
    """Cards and ArUco markers read on every ceiling (see :func:`ceiling_rates`).

    Attributes
    ----------
    generators : tuple of str
        The ceilings, in order.
    ours : tuple of Survey
        This package's cards, one survey per ceiling.
    aruco : tuple of Survey
        ArUco markers at the same poses (no margin: NaN), or () if not run.
    degradation : Degradation or None
    """

    generators: tuple[str, ...]
    ours: tuple[Survey, ...]
    aruco: tuple[Survey, ...]
    degradation: Degradation | None

    def total(self, method: str = "ours") -> Survey:
        """All ceilings' counts summed (the margin: the smallest)."""
        rows = self.ours if method == "ours" else self.aruco
        if method not in ("ours", "aruco") or not rows:
            raise ValueError(f"method must be 'ours' or 'aruco' (if run), got {method!r}")
        fields = [f.name for f in dataclasses.fields(Survey)]
        sums = {f: sum(getattr(r, f) for r in rows) for f in fields if f != "min_margin_m"}
        margins = [r.min_margin_m for r in rows if np.isfinite(r.min_margin_m)]
        return Survey(**sums, min_margin_m=min(margins) if margins else float("nan"))

    def format(self) -> str:
        """A text table: per ceiling, named / misnamed / half / bare and margin, both methods."""
        head = f"{'ceiling':22s} {'ceilnav named':>14s} {'wrong':>5s} {'half':>5s} " \
               f"{'bare':>5s} {'margin':>9s}"
        if self.aruco:
            head += f"   {'ArUco named':>12s} {'wrong':>5s} {'half':>5s} {'bare':>5s}"
        lines = [head]
        rows = [*zip(self.generators, self.ours, self.aruco or [None] * len(self.ours),
                     strict=True), ("all", self.total("ours"),
                                    self.total("aruco") if self.aruco else None)]
        for name, o, a in rows:
            line = (f"{name:22s} {o.named:>5d}/{o.whole:<3d} {100 * o.named_share:5.1f}% "
                    f"{o.misnamed:>5d} {o.half_named:>5d} {o.bare_named:>5d} "
                    f"{o.min_margin_m * 1e3:6.2f} mm")
            if a is not None:
                line += (f"   {a.named:>4d}/{a.whole:<4d}{100 * a.named_share:5.1f}% "
                         f"{a.misnamed:>5d} {a.half_named:>5d} {a.bare_named:>5d}")
            lines.append(line)
        return "\n".join(lines)


def aruco_recogniser():
    """``recognise(frame, symbol)`` for :func:`ceilnav.ceilings.score`: ``cv2.aruco``.

    Marker id ``i`` names ``SYMBOLS[i]`` (ids beyond them name ``"#i"``); no margin.
    """
    det = _aruco_detector()

    def recognise(frame, symbol):
        ids, _ = detect_aruco(frame, det)
        return [SYMBOLS[i] if 0 <= i < len(SYMBOLS) else f"#{i}" for i in ids], float("nan")

    return recognise


def ceiling_rates(seed: int = CEILING_SEED, n_views: int = CEILING_VIEWS, *,
                  degradation: Degradation | None = CEILING_DEGRADATION, generators=None,
                  n_half: int | None = None, n_bare: int | None = None, aruco: bool = True,
                  table=None, reader=None) -> CeilingRates:
    """Cards (and ArUco markers) on every ceiling generator, the same scenes for both.

    Ceiling ``k`` (in the order of ``generators``) is drawn from
    ``default_rng([seed, k])`` and its views from ``default_rng([seed, k, 1])``,
    so one ceiling's result does not depend on which others are run.

    Parameters
    ----------
    seed : int
    n_views : int
        Whole-card views per ceiling (cycling through the 36 cards).
    degradation : Degradation or None
        Moderate by default (:data:`CEILING_DEGRADATION`).
    generators : sequence of str, optional
        Names in :data:`ceilnav.ceilings.GENERATORS` (all, sorted, by default).
    n_half, n_bare : int, optional
        Half-seen and bare views per ceiling (``n_views // 4`` each by default).
    aruco : bool
        Also read ArUco markers of the same footprint at the same poses.
    table : TemplateTable, optional
    reader : callable, optional
        ``reader(frame, params) -> list of Observation`` in place of
        :func:`ceilnav.vision.observe` (:func:`ceilnav.ceilings.recogniser`).

    Returns
    -------
    CeilingRates
    """
    seed = validate.seed("seed", seed)
    n_views = validate.count("n_views", n_views)
    names = tuple(sorted(GENERATORS) if generators is None else generators)
    unknown = [n for n in names if n not in GENERATORS]
    if unknown:
        raise ValueError(f"unknown ceiling generators {unknown}; expected some of "
                         f"{sorted(GENERATORS)}")
    designs = (DEFAULT_DESIGN, aruco_design()) if aruco else (DEFAULT_DESIGN,)
    ours_rec = recogniser(table, reader=reader)
    aru_rec = aruco_recogniser() if aruco else None
    ours, aru = [], []
    for k, name in enumerate(names):
        ceiling = GENERATORS[name](np.random.default_rng([seed, k]))
        vs = views(ceiling, np.random.default_rng([seed, k, 1]), n_views,
                   n_half=n_half, n_bare=n_bare, designs=designs)
        ours.append(score(ceiling, vs, ours_rec, degradation=degradation))
        if aruco:
            aru.append(score(ceiling, vs, aru_rec, design_index=1, degradation=degradation,
                             colours=ARUCO_COLOURS))
    return CeilingRates(names, tuple(ours), tuple(aru), degradation)


def clutter_rates(seed: int = CEILING_SEED, n_views: int = CEILING_VIEWS, *,
                  degradation: Degradation | None = CEILING_DEGRADATION, generators=None,
                  n_bare: int | None = None, table=None, reader=None) -> CeilingRates:
    """Cards that coloured clutter touches, on every clutter generator.

    Ceiling ``k`` (in the order of ``generators``) is drawn from
    ``default_rng([seed, k, 2])`` and its views (:func:`ceilnav.ceilings.touching_views`:
    whole cards the clutter touches, and the bare ceiling) from
    ``default_rng([seed, k, 3])``.

    Parameters
    ----------
    seed : int
    n_views : int
        Whole-card views per ceiling.
    degradation : Degradation or None
        Moderate by default (:data:`CEILING_DEGRADATION`).
    generators : sequence of str, optional
        Names in :data:`ceilnav.ceilings.CLUTTER_GENERATORS` (all, in its order, by default).
    n_bare : int, optional
        Bare views per ceiling (``n_views // 4`` by default).
    table : TemplateTable, optional
    reader : callable, optional
        ``reader(frame, params) -> list of Observation`` in place of
        :func:`ceilnav.vision.observe` (:func:`ceilnav.ceilings.recogniser`).

    Returns
    -------
    CeilingRates
        Without ArUco (``aruco == ()``) and without half-seen cards.
    """
    seed = validate.seed("seed", seed)
    n_views = validate.count("n_views", n_views)
    names = tuple(CLUTTER_GENERATORS if generators is None else generators)
    unknown = [n for n in names if n not in CLUTTER_GENERATORS]
    if unknown:
        raise ValueError(f"unknown clutter generators {unknown}; expected some of "
                         f"{list(CLUTTER_GENERATORS)}")
    rec = recogniser(table, reader=reader)
    ours = []
    for k, name in enumerate(names):
        ceiling = CLUTTER_GENERATORS[name](np.random.default_rng([seed, k, 2]))
        vs = touching_views(ceiling, np.random.default_rng([seed, k, 3]), n_views,
                            n_bare=n_bare)
        ours.append(score(ceiling, vs, rec, degradation=degradation))
    return CeilingRates(names, tuple(ours), (), degradation)
