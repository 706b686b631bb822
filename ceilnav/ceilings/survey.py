"""Cards placed on a ceiling at random poses, read by a method, and scored.

:func:`views` draws the scenes (whole cards anywhere on the ceiling's
pattern, half-seen cards, the bare ceiling), for one or several card designs
at the same poses; :func:`score` renders them with
:class:`ceilnav.camera.CeilingCamera` and counts what a recogniser names;
:func:`survey` does both with this package's vision and template table.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import validate
from .textures import Ceiling, card_clear_of_colour

__all__ = ["Survey", "View", "views", "score", "recogniser", "survey"]


@dataclass(frozen=True)
class Survey:
    """Cards read on one ceiling (see :func:`survey`).

    Attributes
    ----------
    whole : int
        Views with one whole card in the image.
    named, misnamed : int
        Of those, named with the right symbol, and named with a wrong one.
    half : int
        Views with a card cut by the image border.
    half_named : int
        Of those, views in which any name was given (should be 0).
    bare : int
        Views of the bare ceiling (no card).
    bare_named : int
        Of those, views in which any name was given (should be 0).
    min_margin_m : float
        Smallest (nearest wrong template's distance - true template's distance)
        over the whole-card views, metres (negative: a wrong template was nearer).
    """

    whole: int
    named: int
    misnamed: int
    half: int
    half_named: int
    bare: int
    bare_named: int
    min_margin_m: float

    @property
    def named_share(self) -> float:
        """``named / whole``."""
        return self.named / max(self.whole, 1)


def _card_pose(rng, robot, lm_symbol, params, half: bool, ceiling, designs):
    """Landmarks (one per design, same pose) in the robot's view: whole, or cut by the border.

    A pose is kept only if the card of *every* design is whole in view (or, for
    ``half``, cut by the border but at least a third in view) and clear of the
    ceiling's coloured parts, so the designs are compared on the same scenes.
    """
    from ..camera import card_whole_in_view
    from ..frames import robot_to_world
    from ..landmarks import Landmark

    half_w = 0.5 * params.image_width_px * params.metres_per_pixel
    for _ in range(200):
        if half:
            x_r = float(rng.choice([-1.0, 1.0]) * (half_w + rng.uniform(-0.06, 0.02)))
            y_r = float(rng.uniform(-0.1, 0.1))
        else:
            x_r, y_r = float(rng.uniform(-0.25, 0.25)), float(rng.uniform(-0.06, 0.06))
        p = robot_to_world(np.array([x_r, y_r]), robot)
        phi = float(rng.uniform(-np.pi, np.pi))
        lms = tuple(Landmark(lm_symbol, float(p[0]), float(p[1]), phi, design=d)
                    for d in designs)
        if any(card_whole_in_view(lm, robot, params, 4.0) == half for lm in lms):
            continue
        if half and any(card_whole_in_view(lm, robot, params, -60.0) is False for lm in lms):
            continue  # mostly outside: keep the half-seen cards at least a third in view
        if all(card_clear_of_colour(ceiling, lm.corners_world()) for lm in lms):
            return lms
    return None


@dataclass(frozen=True, eq=False)
class View:
    """One view of :func:`views`: what is on the ceiling and where the robot stands.

    Attributes
    ----------
    kind : {"whole", "half", "bare"}
    symbol : str
        The card's symbol ("" for a bare view).
    robot_pose_world : numpy.ndarray, shape (3,)
    landmarks : tuple of Landmark
        The card in each design asked for, at one pose (empty for a bare view).
    seed : int
        Seed of the frame's noise.
    """

    kind: str
    symbol: str
    robot_pose_world: np.ndarray
    landmarks: tuple
    seed: int


def views(ceiling: Ceiling, rng, n_views: int = 36, *, symbols=None, n_half: int | None = None,
          n_bare: int | None = None, designs=None, params=None) -> list[View]:
    """Random views of ``ceiling``: whole cards, half-seen cards and the bare ceiling.

    Each whole-card view puts one card (cycling through ``symbols``) at a
    random position and heading fully inside the image of a robot at a random
    pose, so it falls anywhere on the ceiling's pattern (across a bar, at a
    tile corner); half views cut a card by the image border; bare views show
    the ceiling alone. With several ``designs`` every view holds for all of
    them (see :func:`_card_pose`): the same scenes for each.

    Parameters
    ----------
    ceiling : Ceiling
    rng : numpy.random.Generator
        Draws the poses and the seeds of the frames' noise.
    n_views : int
        Whole-card views.
    symbols : sequence of str, optional
        The cards (all 36 by default).
    n_half, n_bare : int, optional
        Half-seen and bare views (``n_views // 4`` each by default).
    designs : sequence of CardDesign, optional
        ``(DEFAULT_DESIGN,)`` by default.
    params : RobotParams, optional

    Returns
    -------
    list of View
    """
    from ..landmarks import DEFAULT_DESIGN, SYMBOLS
    from ..robot import RobotParams

    rng = validate.rng("rng", rng)
    syms = tuple(SYMBOLS if symbols is None else symbols)
    designs = (DEFAULT_DESIGN,) if designs is None else tuple(designs)
    params = RobotParams() if params is None else params
    n_half = n_views // 4 if n_half is None else n_half
    n_bare = n_views // 4 if n_bare is None else n_bare
    period = np.array(ceiling.image_bgr.shape[1::-1]) * ceiling.metres_per_pixel

    def robot_pose():
        return np.array([*(rng.random(2) * period), rng.uniform(-np.pi, np.pi)])

    def placed(kind, sym):
        for _ in range(50):
            robot = robot_pose()
            lms = _card_pose(rng, robot, sym, params, kind == "half", ceiling, designs)
            if lms is not None:
                return View(kind, sym, robot, lms, int(rng.integers(2**31)))
        raise ValueError("could not place a card clear of the ceiling's coloured parts; "
                         "the ceiling is too busy")

    out = [placed("whole", syms[i % len(syms)]) for i in range(n_views)]
    out += [placed("half", syms[i % len(syms)]) for i in range(n_half)]
    out += [View("bare", "", robot_pose(), (), int(rng.integers(2**31))) for _ in range(n_bare)]
    return out


def score(ceiling: Ceiling, views_: list[View], recognise, *, design_index: int = 0,
          degradation=None, colours=None, params=None) -> Survey:
    """Render ``views_`` on ``ceiling`` and score the names ``recognise`` gives.

    Parameters
    ----------
    ceiling : Ceiling
    views_ : list of View
    recognise : callable
        ``recognise(frame, symbol) -> (names, margin_m)``: the symbols named
        in the frame and how much nearer the true template of ``symbol`` (the
        view's card, "" for a bare view) is than the nearest wrong one (NaN
        when the method has no templates, or for a bare view).
    design_index : int
        Which of each view's landmarks (designs) to render.
    degradation : ceilnav.camera.Degradation, optional
    colours : ceilnav.camera.SceneColours, optional
        Printed colours of the cards.
    params : RobotParams, optional

    Returns
    -------
    Survey
    """
    from ..robot import RobotParams

    params = RobotParams() if params is None else params
    tally = _Tally()
    for v in views_:
        frame = _render(ceiling, v, params, degradation, colours, design_index)
        tally.add(v, *recognise(frame, v.symbol))
    return tally.survey()


def _render(ceiling: Ceiling, view: View, params, degradation=None, colours=None,
            design_index: int = 0) -> np.ndarray:
    """The camera frame of ``view`` on ``ceiling`` (its card in design ``design_index``)."""
    from ..camera import CeilingCamera

    lms = [view.landmarks[design_index]] if view.landmarks else []
    cam = CeilingCamera(lms, params, colours, ceiling_image=ceiling.image_bgr,
                        ceiling_metres_per_pixel=ceiling.metres_per_pixel)
    return cam.capture(view.robot_pose_world, degradation, np.random.default_rng(view.seed))


def _true_margin_m(table, obs, symbol: str) -> float:
    """How much nearer ``symbol``'s template is to the first observation than the nearest
    wrong one, metres (NaN without an observation or for a symbol not in ``table``).
    """
    if not obs or symbol not in table.symbols:
        return float("nan")
    d = table.distances(obs[0])
    return min(v for k, v in d.items() if k != symbol) - d[symbol]


class _Tally:
    """The counts of a :class:`Survey`, view by view (:func:`score`, :func:`~.diagnose`)."""

    def __init__(self) -> None:
        self._counts = {"whole": [0, 0, 0], "half": [0, 0], "bare": [0, 0]}  # views, named, wrong
        self._margin = np.inf

    def __len__(self) -> int:
        """The views counted so far."""
        return sum(c[0] for c in self._counts.values())

    def add(self, view: View, names, margin_m: float) -> None:
        """Count one view: the names given in it and the true template's margin."""
        c = self._counts[view.kind]
        c[0] += 1
        if view.kind == "whole":
            c[1] += view.symbol in names
            c[2] += any(n != view.symbol for n in names)
            if np.isfinite(margin_m):
                self._margin = min(self._margin, margin_m)
        else:
            c[1] += bool(names)

    def survey(self) -> Survey:
        """The :class:`Survey` of the views counted so far."""
        (whole, named, wrong), half, bare = (self._counts[k] for k in ("whole", "half", "bare"))
        margin = float(self._margin) if np.isfinite(self._margin) else float("nan")
        return Survey(whole, named, wrong, *half, *bare, margin)


def recogniser(table=None, params=None, vision=None, reader=None):
    """``recognise(frame, symbol)`` for :func:`score`: this package's vision and templates.

    The margin is that of the first observation (the nearest wrong
    template's distance minus the true one's), NaN without one; observe's
    first is the one nearest the robot origin.
    ``reader(frame, params) -> list of Observation`` replaces
    :func:`ceilnav.vision.observe` (with ``vision``) when given: another reader
    of the cards, such as the bench's
    :func:`~ceilnav.experiments.bench.reference_reader`, scored on the same
    views with the same templates.
    """
    from ..recognition import TemplateTable
    from ..robot import RobotParams
    from ..vision import observe

    if reader is not None and not callable(reader):
        raise ValueError(f"reader must be a callable reader(frame, params) -> list of "
                         f"Observation, got {validate.shown(reader)}")
    if reader is not None and vision is not None:
        raise ValueError("give vision (observe's parameters) or a reader, not both")
    t = table if table is not None else TemplateTable.default()
    params = RobotParams() if params is None else params

    def recognise(frame, symbol):
        obs = (observe(frame, params, vision=vision) if reader is None
               else list(reader(frame, params)))
        names = [m.symbol for m in (t.classify(o) for o in obs) if m is not None]
        return names, _true_margin_m(t, obs, symbol)

    return recognise


def survey(ceiling: Ceiling, rng, n_views: int = 36, *, degradation=None, symbols=None,
           n_half: int | None = None, n_bare: int | None = None, table=None) -> Survey:
    """Place cards on ``ceiling`` at random poses, run the vision and the recognition.

    The views are those of :func:`views` (whole cards anywhere on the
    ceiling's pattern, half-seen cards, the bare ceiling), scored by
    :func:`score` with :func:`recogniser`.

    Parameters
    ----------
    ceiling : Ceiling
    rng : numpy.random.Generator
        Draws the poses and the seeds of the degradation's noise.
    n_views : int
        Whole-card views.
    degradation : ceilnav.camera.Degradation, optional
    symbols : sequence of str, optional
        The cards (all 36 by default).
    n_half, n_bare : int, optional
        Half-seen and bare views (``n_views // 4`` each by default).
    table : TemplateTable, optional
        The default table by default.

    Returns
    -------
    Survey
    """
    vs = views(ceiling, rng, n_views, symbols=symbols, n_half=n_half, n_bare=n_bare)
    return score(ceiling, vs, recogniser(table), degradation=degradation)
