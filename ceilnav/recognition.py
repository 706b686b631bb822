"""Landmark recognition by nearest-neighbour templates, and pose from one landmark.

The paper builds a template table by driving the robot under each landmark,
turning it until its x-axis is aligned with the world x-axis and recording the
landmark's orientation phi_k (then equal to alpha, eq. 7) and its four feature
points F1, B1, F2, B2 (eqs. 6-8). A landmark seen later is the template with the
smallest distance

    delta = |oF1 - F1| + |oB1 - B1| + |oF2 - F2| + |oB2 - B2|

(section 4.2). The paper's Table 1 quotes "1-norm distances (sum of absolute
values)", so the default norm here is the 1-norm over all eight coordinates,
``sum |du| + |dv|``; ``norm="l2"`` gives the sum of the four Euclidean point
distances instead. Distances are in metres (Table 1 in millimetres).

Rejection
---------
The nearest template k is accepted only if its distance is at most
``reject_fraction`` (default 0.5) times its Table 1 distance (to its nearest
other template). With 0.5 these acceptance balls are disjoint: an accepted
observation could not be that close to any other template. The smallest radius,
half the table's minimum separation, is ``threshold_m`` (an explicit ``threshold_m`` gives every
template that one radius instead). An unknown symbol, a damaged card or a blob
that is not a landmark lands farther from every template and is rejected
(``classify`` returns None), and so is any observation whose ``complete`` flag
is False: a card not seen whole is never named.

Two checks go beyond the paper. A match within its radius is still rejected
when the observation's half-plane pixel shares (blue / yellow behind F1, B1,
F2, B2, :attr:`Template.mass_fractions`; by default each colour's split, which
blur leaves alone) differ from the template's by more than ``mass_tolerance``
(default 0.02) in the 1-norm: this rejects damaged cards whose feature points
happen to land near another template. With
``scale_invariant=True`` the observed points are first scaled by
``fb_k / |F - B|`` for each template k, so that a ceiling-height error (a change
of image scale) does not move an intact card out of its acceptance ball.

References
----------
.. [1] Shih & Ku (2016), section 3 (template table), section 4.1 (theta = phi - alpha),
   section 4.2 (nearest-neighbour classification), Table 1, section 5.1.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .features import FeaturePoints, feature_points
from .measurement import pose_from_landmark
from .robot import RobotParams
from .vision import Observation, VisionParams, observe

__all__ = ["Template", "Match", "TemplateTable", "default_table", "compute_default_table",
           "pose_from_landmark"]

_NORMS = ("l1", "l2")
_MASS_SHARES = ("total", "per_colour")


@dataclass(frozen=True, eq=False)
class Template:
    """One row of the template table.

    Attributes
    ----------
    symbol : str
        The landmark's name.
    points : numpy.ndarray, shape (4, 2)
        F1, B1, F2, B2 in the landmark frame, metres (eq. 8).
    phi_rad : float
        The landmark's world orientation recorded with the template (alpha of
        eq. 7 with the robot aligned with the world x-axis).
    fb_m : float
        |F - B| when the template was recorded.
    mass_fractions : numpy.ndarray of shape (4,), optional
        Shares of the card's pixels behind F1, B1, F2, B2 (blue / yellow in each
        half-plane; they sum to 1, whatever the scale). Beyond the paper: used
        by :meth:`TemplateTable.classify` as a consistency check that rejects
        damaged cards whose feature points happen to land near another template.
    """

    symbol: str
    points: np.ndarray
    phi_rad: float = 0.0
    fb_m: float = float("nan")
    mass_fractions: np.ndarray | None = None


@dataclass(frozen=True)
class Match:
    """Result of :meth:`TemplateTable.classify`.

    Attributes
    ----------
    symbol : str
        The nearest template's symbol.
    distance_m : float
        Its distance from the observation (the table's norm), metres.
    phi_rad : float
        The template's recorded orientation phi_k.
    second_symbol : str or None
        The second-nearest template (None for a one-template table).
    second_distance_m : float
        Its distance (inf for a one-template table).
    threshold_m : float
        The acceptance radius of the nearest template that was applied.
    """

    symbol: str
    distance_m: float
    phi_rad: float
    second_symbol: str | None
    second_distance_m: float
    threshold_m: float

    @property
    def distance(self) -> float:
        """Alias of :attr:`distance_m`."""
        return self.distance_m

    @property
    def margin(self) -> float:
        """``second_distance_m / distance_m``: how clearly the nearest template wins."""
        return self.second_distance_m / max(self.distance_m, 1e-12)


class TemplateTable:
    """The paper's landmark feature template table and nearest-neighbour classifier.

    Parameters
    ----------
    templates : iterable of Template
        One per symbol (symbols must be distinct).
    norm : {"l1", "l2"}
        ``"l1"`` (default): sum of absolute coordinate differences over the four
        points (the paper's Table 1); ``"l2"``: sum of Euclidean point distances.
    reject_fraction : float
        A template's acceptance radius is this fraction of its distance to its
        nearest other template (default 0.5; see the module notes).
    threshold_m : float, optional
        One explicit acceptance radius (metres) for all templates, overriding
        ``reject_fraction``.
    scale_invariant : bool
        Beyond the paper: before comparing with template k, scale the observed
        feature points by ``fb_k / |F - B|`` (observed), which removes a change
        of image scale (ceiling height) at the price of one degree of freedom.
        Off by default (the paper's metric comparison).
    mass_tolerance : float or None
        Beyond the paper: a match is also rejected when the observation's
        half-plane pixel shares (:attr:`Template.mass_fractions`) differ from the
        template's by more than this in the 1-norm (default 0.02, about twice
        the largest difference of intact cards under noise, blur, gain, colour
        cast and Bayer demosaicing; a cover over part of a glyph changes them
        more). None, or a template without mass fractions, skips the check.
    mass_shares : {"per_colour", "total"}
        What the check compares. ``"per_colour"`` (default): the blue masses
        behind F1 and F2 as shares of the blue, the yellow behind B1 and B2 as
        shares of the yellow (halved, so that the four sum to 1). ``"total"``:
        the four masses as shares of the card's whole mass. Defocus blur moves
        weight from the blue strokes to the yellow around them, which changes
        the blue/yellow ratio but hardly how each colour splits between the
        half-planes; damage to part of a glyph changes that split. Measured with
        ``mass_tolerance = 0.02`` (notebook 03's sweeps and rejection
        experiment, seeds of :mod:`ceilnav.experiments`), ``"per_colour"`` /
        ``"total"``: blurred cards named at sigma 4 px 99.1 % / 4.6 %, at 5 px
        49.1 % / 0 %; noisy frames at sigma 64 grey levels 90.7 % / 4.6 %;
        damaged cards 51 / 55 of 180 named, none misnamed; the same with either
        on the paper's 360 trials (all named), 96 non-landmarks, 108 unknown cards (none).

    Raises
    ------
    ValueError
        For no templates, duplicate symbols, malformed points, an unknown norm or
        a non-positive threshold.

    References
    ----------
    Shih & Ku (2016), sections 3 and 4.2, Table 1.
    """

    def __init__(
        self,
        templates,
        norm: str = "l1",
        reject_fraction: float = 0.5,
        threshold_m: float | None = None,
        scale_invariant: bool = False,
        mass_tolerance: float | None = 0.02,
        mass_shares: str = "per_colour",
    ) -> None:
        temps = list(templates)
        if not temps:
            raise ValueError("a TemplateTable needs at least one template")
        for t in temps:
            if not isinstance(t, Template):
                raise ValueError(f"templates must be Template objects, got {t!r}")
        symbols = [t.symbol for t in temps]
        if len(set(symbols)) != len(symbols):
            raise ValueError(f"template symbols must be distinct, got {symbols}")
        for t in temps:
            p = np.asarray(t.points, dtype=float)
            if p.shape != (4, 2) or not np.all(np.isfinite(p)):
                raise ValueError(
                    f"template {t.symbol!r} points must be finite with shape (4, 2) "
                    f"(F1, B1, F2, B2), got shape {p.shape}"
                )
        if norm not in _NORMS:
            raise ValueError(f"norm must be one of {_NORMS}, got {norm!r}")
        if not (math.isfinite(reject_fraction) and reject_fraction > 0):
            raise ValueError(
                f"reject_fraction must be a finite number > 0, got {reject_fraction!r}"
            )
        if threshold_m is not None and not (math.isfinite(threshold_m) and threshold_m > 0):
            raise ValueError(f"threshold_m must be a finite number > 0, got {threshold_m!r}")
        self.templates: tuple[Template, ...] = tuple(temps)
        self.symbols: tuple[str, ...] = tuple(symbols)
        self.norm = norm
        self.reject_fraction = float(reject_fraction)
        self._points = np.stack([np.asarray(t.points, dtype=float) for t in temps])  # (K, 4, 2)
        self._points.setflags(write=False)
        self._flat = self._points.reshape(len(temps), 8)
        self.scale_invariant = bool(scale_invariant)
        if mass_tolerance is not None and not (
            math.isfinite(mass_tolerance) and mass_tolerance > 0
        ):
            raise ValueError(
                f"mass_tolerance must be None or a finite number > 0, got {mass_tolerance!r}"
            )
        self.mass_tolerance = None if mass_tolerance is None else float(mass_tolerance)
        if mass_shares not in _MASS_SHARES:
            raise ValueError(f"mass_shares must be one of {_MASS_SHARES}, got {mass_shares!r}")
        self.mass_shares = mass_shares
        # each template's shares as the check compares them, worked out once (None: no check)
        self._expected_shares = tuple(
            None if t.mass_fractions is None
            else _per_colour(t.mass_fractions) if mass_shares == "per_colour"
            else t.mass_fractions
            for t in temps)
        fb = np.array([t.fb_m for t in temps], dtype=float)
        if self.scale_invariant and not np.all(np.isfinite(fb) & (fb > 0)):
            raise ValueError("a scale-invariant table needs every template's fb_m (|F - B| > 0)")
        self._fb = fb
        self._pairwise = self._pairwise_distances()
        if threshold_m is not None:
            radii = np.full(len(temps), float(threshold_m))
        elif len(temps) > 1:
            radii = self.reject_fraction * self._others().min(axis=1)
        else:
            # one template: no separation to take a fraction of; use its own size
            radii = np.array([self.reject_fraction * float(np.abs(self._flat).sum())])
        self._radii = radii
        self._radii.setflags(write=False)
        #: The smallest acceptance radius (metres): half the minimum separation by default.
        self.threshold_m = float(radii.min())

    # -- construction ---------------------------------------------------------------
    @classmethod
    def from_observations(cls, observations: Mapping[str, Observation], phi_rad=None, **kwargs):
        """Build a table from one observation per symbol.

        Parameters
        ----------
        observations : mapping of str to Observation
            Each taken with the robot under the landmark, its x-axis aligned with
            the world x-axis (the paper's procedure).
        phi_rad : mapping of str to float, optional
            The landmarks' world orientations; by default alpha of each
            observation (eq. 7), which equals phi for an aligned robot.
        **kwargs
            Passed to :class:`TemplateTable` (``norm``, ``reject_fraction``,
            ``threshold_m``, ``scale_invariant``, ``mass_tolerance``, ``mass_shares``).

        Returns
        -------
        TemplateTable
            With each template's |F - B| and half-plane pixel shares.

        References
        ----------
        Shih & Ku (2016), section 3 (the template table), eqs. (6)-(8).
        """
        temps = []
        for sym, obs in observations.items():
            fp = feature_points(obs)
            phi = fp.alpha_rad if phi_rad is None else float(phi_rad[sym])
            temps.append(
                Template(sym, fp.points.copy(), float(phi), fp.separation, _mass_fractions(fp))
            )
        return cls(temps, **kwargs)

    @classmethod
    def from_frames(
        cls,
        frames: Mapping[str, np.ndarray],
        params: RobotParams | None = None,
        vision: VisionParams | None = None,
        **kwargs,
    ) -> TemplateTable:
        """Build a table by the paper's procedure from one camera frame per landmark.

        Parameters
        ----------
        frames : mapping of str to numpy.ndarray
            ``{symbol: frame}``, each frame captured with the robot directly under
            that landmark and its x-axis aligned with the world x-axis. The
            complete landmark nearest the image centre is used.
        params : RobotParams, optional
            Camera geometry.
        vision : VisionParams, optional
            Pipeline thresholds.
        **kwargs
            Passed to :class:`TemplateTable`.

        Returns
        -------
        TemplateTable
            phi_k of each template is alpha (eq. 7) of its frame.

        Raises
        ------
        ValueError
            If ``frames`` is empty or a frame holds no complete landmark.

        References
        ----------
        Shih & Ku (2016), section 3 (building the landmark feature template table).
        """
        params = params if params is not None else RobotParams()
        if not frames:
            raise ValueError("from_frames needs at least one {symbol: frame} entry")
        observations = {}
        for sym, frame in frames.items():
            obs = [o for o in observe(frame, params, vision=vision) if o.complete]
            if not obs:
                raise ValueError(f"the frame for {sym!r} shows no complete landmark")
            observations[sym] = obs[0]  # observe sorts by distance from the robot origin
        return cls.from_observations(observations, **kwargs)

    @classmethod
    def from_design(cls, design, symbols: str | None = None, **kwargs) -> TemplateTable:
        """Templates computed from a card design's own raster (no camera involved).

        Parameters
        ----------
        design : ceilnav.landmarks.CardDesign
            A design with ``feature_points(symbol)`` and ``symbols``.
        symbols : str, optional
            The symbols to include; all of the design's by default.
        **kwargs
            Passed to :class:`TemplateTable`.

        Returns
        -------
        TemplateTable
            phi_k = 0 for every template and no mass fractions (the mass check is skipped).

        References
        ----------
        Shih & Ku (2016), section 3 and eqs. (6)-(8), on the design's raster.
        """
        syms = design.symbols if symbols is None else symbols
        return cls(
            [
                Template(
                    s, np.asarray(design.feature_points(s), float), 0.0, design.fb_distance_m(s)
                )
                for s in syms
            ],
            **kwargs,
        )

    @staticmethod
    def default(params: RobotParams | None = None) -> TemplateTable:
        """The table of the package's own 36 cards, see :func:`default_table`."""
        return default_table(params)

    # -- distances ----------------------------------------------------------------
    def _distance_rows(self, flat_points: np.ndarray) -> np.ndarray:
        """The distance delta of section 4.2 from (8,) or (K, 8) points to every template."""
        diff = self._flat - (flat_points if flat_points.ndim == 2 else flat_points[None, :])
        if self.norm == "l1":
            return np.abs(diff).sum(axis=1)
        return np.hypot(diff[:, 0::2], diff[:, 1::2]).sum(axis=1)

    def _pairwise_distances(self) -> np.ndarray:
        k = len(self.templates)
        d = np.empty((k, k))
        for i in range(k):
            d[i] = self._distance_rows(self._flat[i])
        return d

    def _others(self) -> np.ndarray:
        """A copy of the pairwise distances with inf on the diagonal (self excluded)."""
        d = self._pairwise.copy()
        np.fill_diagonal(d, np.inf)
        return d

    @property
    def min_separation_m(self) -> float:
        """Smallest distance between two templates (inf for a one-template table)."""
        if len(self.templates) < 2:
            return math.inf
        return float(self._others().min())

    def distances(self, observation) -> dict[str, float]:
        """Distance (metres, the table's norm) from an observation to every template.

        Parameters
        ----------
        observation : Observation, FeaturePoints or array_like of shape (4, 2)
            What to compare; feature points are computed for an Observation.

        Returns
        -------
        dict of str to float
            ``{symbol: delta}`` for every template (section 4.2).

        Raises
        ------
        ValueError
            For points of the wrong shape, or plain points given to a scale-invariant table.
        """
        d = self._distance_rows(self._features(observation)[0])
        return {s: float(v) for s, v in zip(self.symbols, d, strict=True)}

    def _features(self, observation) -> tuple[np.ndarray, np.ndarray | None]:
        """Flat (8,) or, scale-invariant, (K, 8) points, and the mass fractions if known."""
        fp = feature_points(observation) if isinstance(observation, Observation) else observation
        if isinstance(fp, FeaturePoints):
            pts, masses = fp.points, _mass_fractions(fp)
        else:
            pts, masses = np.asarray(observation, dtype=float), None
        if pts.shape != (4, 2):
            raise ValueError(
                "expected an Observation, FeaturePoints or a (4, 2) array of F1, B1, F2, B2, "
                f"got shape {pts.shape}"
            )
        flat = pts.reshape(8)
        if self.scale_invariant:
            if not isinstance(fp, FeaturePoints):
                raise ValueError(
                    "a scale-invariant table needs an Observation or FeaturePoints (for |F - B|)"
                )
            return flat[None, :] * (self._fb[:, None] / fp.separation), masses
        return flat, masses

    def classify(self, observation) -> Match | None:
        """Name the landmark of an observation, or None.

        Parameters
        ----------
        observation : Observation, FeaturePoints or array_like of shape (4, 2)
            For an :class:`~ceilnav.vision.Observation` whose ``complete`` is
            False the answer is None: a card not seen whole is never named.

        Returns
        -------
        Match or None
            The nearest template, or None if it is farther than its acceptance radius
            or its half-plane pixel shares disagree (see ``mass_tolerance``).

        References
        ----------
        Shih & Ku (2016), section 4.2 (nearest-neighbour classification).
        """
        if observation is None:
            raise ValueError("classify needs an Observation or feature points, got None")
        if isinstance(observation, Observation) and not observation.complete:
            return None
        flat, masses = self._features(observation)
        d = self._distance_rows(flat)
        i = int(d.argmin())
        if not d[i] <= self._radii[i]:
            return None
        expected = self._expected_shares[i]
        if (self.mass_tolerance is not None and masses is not None
                and self.templates[i].mass_fractions is not None):
            if self.mass_shares == "per_colour":
                masses = _per_colour(masses)
            if masses is None or expected is None or (
                float(np.abs(masses - expected).sum()) > self.mass_tolerance
            ):
                return None
        j = None
        if len(d) > 1:
            d2 = d.copy()
            d2[i] = np.inf
            j = int(d2.argmin())
        return Match(
            symbol=self.symbols[i],
            distance_m=float(d[i]),
            phi_rad=float(self.templates[i].phi_rad),
            second_symbol=None if j is None else self.symbols[j],
            second_distance_m=math.inf if j is None else float(d[j]),
            threshold_m=float(self._radii[i]),
        )

    def acceptance_radii_m(self) -> dict[str, float]:
        """Acceptance radius (metres) of every template, see the module notes."""
        return {s: float(r) for s, r in zip(self.symbols, self._radii, strict=True)}

    def nearest_neighbours(self) -> dict[str, tuple[str, float]]:
        """The paper's Table 1: each symbol's nearest other template and the distance in mm.

        Returns
        -------
        dict of str to (str, float)
            ``{symbol: (nearest other symbol, distance_mm)}`` in the table's norm.

        References
        ----------
        Shih & Ku (2016), Table 1.
        """
        if len(self.templates) < 2:
            raise ValueError(
                f"nearest_neighbours needs at least two templates, got {len(self.templates)}"
            )
        d = self._others()
        out = {}
        for i, s in enumerate(self.symbols):
            j = int(np.argmin(d[i]))
            out[s] = (self.symbols[j], float(d[i, j]) * 1e3)
        return out

    def __len__(self) -> int:
        return len(self.templates)

    def __contains__(self, symbol) -> bool:
        return symbol in self.symbols

    def __getitem__(self, symbol: str) -> Template:
        try:
            return self.templates[self.symbols.index(symbol)]
        except ValueError:
            raise KeyError(f"no template for symbol {symbol!r}") from None

    def __repr__(self) -> str:
        return (
            f"TemplateTable({len(self)} templates, norm={self.norm!r}, "
            f"threshold={self.threshold_m * 1e3:.1f} mm)"
        )


def _per_colour(shares: np.ndarray) -> np.ndarray | None:
    """Shares of the total mass (F1, B1, F2, B2) as halved shares of each colour's own mass."""
    s0, s1, s2, s3 = np.asarray(shares, dtype=float).tolist()  # in floats: four numbers
    blue, yellow = s0 + s2, s1 + s3
    if not (blue > 0 and yellow > 0):
        return None
    return np.array([s0 / blue / 2.0, s1 / yellow / 2.0, s2 / blue / 2.0, s3 / yellow / 2.0])


def _mass_fractions(fp: FeaturePoints) -> np.ndarray | None:
    """Shares of the pixel mass behind F1, B1, F2, B2 (sum 1), or None for an empty card."""
    m = fp.masses
    total = float(m[0] + m[1] + m[2] + m[3])
    return m / total if total > 0 else None


@functools.lru_cache(maxsize=8)
def _default_table_cached(params: RobotParams) -> TemplateTable:
    from .template_store import load_templates

    stored = load_templates(params)  # the shipped table, if it was made for these inputs
    if stored is not None:
        return TemplateTable([Template(**t) for t in stored])
    return compute_default_table(params)


def compute_default_table(params: RobotParams | None = None) -> TemplateTable:
    """The table of :func:`default_table` computed afresh (never the shipped file).

    ``python -m ceilnav.cli.template_table`` ships it for the paper's camera.
    """
    from .template_store import aligned_frames

    params = params if params is not None else RobotParams()
    return TemplateTable.from_frames(aligned_frames(params), params)


def default_table(params: RobotParams | None = None) -> TemplateTable:
    """Template table of the package's 36 cards, built from rendered camera frames.

    Each card is rendered by :class:`ceilnav.camera.CeilingCamera` with the robot
    directly under it and aligned with the world x-axis (the paper's procedure),
    and the table is built with :meth:`TemplateTable.from_frames`; for the paper's
    camera it is shipped (:mod:`ceilnav.template_store`). Cached per ``params``
    (``functools.lru_cache``); treat it as read-only.

    Parameters
    ----------
    params : RobotParams, optional
        Camera geometry; the paper's by default.

    Returns
    -------
    TemplateTable
    """
    params = params if params is not None else RobotParams()
    if not isinstance(params, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {params!r}")
    return _default_table_cached(params)
