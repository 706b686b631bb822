"""Why a ceiling defeats the vision: which views are lost, the cause in words, where, what to do.

:func:`diagnose` runs the views of :func:`ceilnav.ceilings.views` on a ceiling
(a generator's or a user's photo, :func:`ceilnav.ceiling_photos.from_photo`)
through this package's vision and templates, as :func:`ceilnav.ceilings.survey`
does, and keeps what happened to every lost card: the vision's verdict, the
nearest card-coloured part of the ceiling, and the place on the photo. The
:class:`Diagnosis` sums it up in sentences (``python -m ceilnav check-ceiling``
prints them).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from .. import validate
from .survey import Survey, View, _render, _Tally, _true_margin_m, views
from .textures import Ceiling, card_coloured

__all__ = ["LostCard", "Diagnosis", "diagnose", "recognition_margin_m"]

#: A card-coloured region this close to a lost card's outline (metres) is taken as the cause.
_NEAR_M = 0.03


def recognition_margin_m(table=None) -> float:
    """The recognition margin: the smallest distance between two templates, metres.

    Of the default template table (the cards as the camera renders them) unless
    ``table`` is given; a card is named only if it is nearer than half of it to
    its template (the default acceptance radius), so this is the one figure that
    says how far apart the cards are for the recognition (eqs. 6-8, Table 1).

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(8) (the feature points the templates hold) and Table 1.
    """
    from ..recognition import default_table

    t = default_table() if table is None else table
    return t.min_separation_m


@dataclass(frozen=True)
class LostCard:
    """A whole card in view that was not named (or was named wrongly).

    Attributes
    ----------
    symbol : str
    cause : str
        ``"not found"`` (no card-like blob), ``"joined"`` (its blob ran into
        something card-coloured and was rejected), ``"not whole"`` (its outline
        was cut or bent), ``"off its template"`` (seen whole, but its features
        were too far from its template) or ``"misnamed"``.
    detail : str
        The vision's own words (the blob's rejection reason, the distance).
    photo_px : tuple of float
        The card's centre on the photo (column, row), in the photo's pixels.
    colour_gap_m : float
        Distance from the card's outline to the nearest card-coloured pixel of
        the ceiling, metres (inf if there is none).
    """

    symbol: str
    cause: str
    detail: str
    photo_px: tuple[float, float]
    colour_gap_m: float


@dataclass(frozen=True)
class Diagnosis:
    """What :func:`diagnose` found on one ceiling.

    Attributes
    ----------
    survey : Survey
        The counts, as :func:`ceilnav.ceilings.survey` gives them.
    lost : tuple of LostCard
        Every whole card not named, or misnamed.
    false_px : tuple of (float, float)
        Where on the photo a bare view gave a name (its centre).
    coloured_share : float
        Share of the ceiling that looks like a card's blue or yellow.
    margin_m : float
        :func:`recognition_margin_m`.
    """

    survey: Survey
    lost: tuple[LostCard, ...]
    false_px: tuple[tuple[float, float], ...]
    coloured_share: float
    margin_m: float

    @property
    def lost_share(self) -> float:
        """Share of the whole-card views lost (not named or misnamed)."""
        return len(self.lost) / max(self.survey.whole, 1)

    def sentences(self) -> list[str]:
        """The diagnosis in words: the share lost, the causes, where, what to do."""
        s = self.survey
        out = [f"lost {len(self.lost)} of {s.whole} whole-card views "
               f"({100 * self.lost_share:.1f} %)"]
        if not self.lost and not self.false_px and s.half_named == 0:
            out.append("nothing on this ceiling defeats the vision")
            return out
        by_cause = Counter(c.cause for c in self.lost)
        near = [c for c in self.lost if c.colour_gap_m <= _NEAR_M]
        words = {
            "not found": "the card's colours were not found",
            "joined": "the card's blob ran on into something card-coloured beside it",
            "not whole": "something touching the card cut or bent its outline",
            "off its template": "the card was seen whole but its features were off its "
                                "template",
            "misnamed": "the card was named as another card",
        }
        for cause, n in by_cause.most_common():
            details = Counter(c.detail for c in self.lost if c.cause == cause).most_common(2)
            out.append(f"{n} lost because {words[cause]} ("
                       + "; ".join(f"{d} x{k}" if k > 1 else d for d, k in details) + ")")
        if near:
            gap = max(c.colour_gap_m for c in near)
            out.append(f"{len(near)} of the lost cards were within {max(1e3 * gap, 1.0):.0f} mm"
                       " of a card-coloured region (outlined on --plot)")
        if self.lost:
            where = ", ".join(f"{c.symbol} at ({c.photo_px[0]:.0f}, {c.photo_px[1]:.0f})"
                              for c in self.lost[:6])
            more = f" and {len(self.lost) - 6} more" if len(self.lost) > 6 else ""
            out.append(f"where on the photo (column, row in its pixels): {where}{more}")
        if self.false_px:
            where = ", ".join(f"({c:.0f}, {r:.0f})" for c, r in self.false_px[:6])
            out.append(f"{len(self.false_px)} bare views named a card, at {where}")
        out.extend(self._advice(near))
        return out

    def _advice(self, near) -> list[str]:
        advice = []
        if near or self.false_px:
            keep = max([c.colour_gap_m for c in near] + [0.0]) + 0.02
            advice.append(f"what to do: put the cards at least {1e3 * keep:.0f} mm from the "
                          "card-coloured regions, or move those things")
        if self.coloured_share > 0.05:
            advice.append(f"what to do: {100 * self.coloured_share:.0f} % of this ceiling looks "
                          "like a card's blue or yellow; cards of another colour pair "
                          "(SceneColours, with VisionParams hue ranges to match) suit it better")
        far = [c for c in self.lost if c.colour_gap_m > _NEAR_M]
        if far:
            advice.append(f"what to do: {len(far)} lost cards had no card colour near them; "
                          "move the cards off the places listed above (texture, bars or light "
                          "there), or light the ceiling more evenly")
        return advice


def _photo_px(ceiling: Ceiling, p_world, photo_shape) -> tuple[float, float]:
    """The photo pixel under world point ``p_world``.

    The texture is the photo at the camera's scale mirrored into a 2 x 2 block
    (:func:`ceilnav.ceiling_photos.from_photo`); a generator's texture is its own
    photo (``photo_shape`` its shape).
    """
    th, tw = ceiling.image_bgr.shape[:2]
    u = (p_world[0] / ceiling.metres_per_pixel) % tw
    v = (-p_world[1] / ceiling.metres_per_pixel) % th
    ph, pw = photo_shape[:2]
    if (th, tw) == (ph, pw):
        return float(u), float(v)
    half_w, half_h = tw / 2.0, th / 2.0
    u = u if u < half_w - 0.5 else tw - 1 - u  # the mirrored copies: column tw - 1 - u
    v = v if v < half_h - 0.5 else th - 1 - v
    return float(u * pw / half_w), float(v * ph / half_h)


def _colour_gap_m(ceiling: Ceiling, mask: np.ndarray, corners_world) -> float:
    """Distance from the card's outline to the nearest pixel of ``mask`` (within 0.1 m), metres.

    Pixels under the card do not count (the card covers them).
    """
    s = ceiling.metres_per_pixel
    h, w = mask.shape
    reach = int(np.ceil(0.1 / s))
    px = np.column_stack([corners_world[:, 0] / s, -corners_world[:, 1] / s])
    lo = np.floor(px.min(axis=0)).astype(int) - reach
    hi = np.ceil(px.max(axis=0)).astype(int) + reach
    rows = np.arange(lo[1], hi[1] + 1) % h
    cols = np.arange(lo[0], hi[0] + 1) % w
    r, c = np.nonzero(mask[np.ix_(rows, cols)])
    if r.size == 0:
        return float("inf")
    p = np.column_stack([c + lo[0], r + lo[1]]).astype(float)
    # distance to each side of the (convex) card, and whether the pixel is inside all four
    a, b = px, np.roll(px, -1, axis=0)
    d = np.full(len(p), np.inf)
    side = []
    for k in range(4):
        ab = b[k] - a[k]
        t = np.clip(((p - a[k]) @ ab) / float(ab @ ab), 0.0, 1.0)
        d = np.minimum(d, np.hypot(*(p - a[k] - t[:, None] * ab).T))
        side.append(np.sign(ab[0] * (p[:, 1] - a[k][1]) - ab[1] * (p[:, 0] - a[k][0])))
    side = np.array(side)
    inside = np.all(side >= 0, axis=0) | np.all(side <= 0, axis=0)
    d = d[~inside]
    return float(d.min()) * s if d.size else float("inf")


def diagnose(ceiling: Ceiling, rng, n_views: int = 36, *, symbols=None, degradation=None,
             table=None, params=None, photo_shape=None, progress=None) -> Diagnosis:
    """Run cards on ``ceiling`` and say why the lost ones were lost.

    The views, counts and names are those of :func:`ceilnav.ceilings.survey`
    (whole cards, half-seen cards and the bare ceiling, :func:`views`); for every
    whole card not named the vision's verdict (:func:`ceilnav.vision.blob_verdicts`),
    the distance to the nearest card-coloured part of the ceiling and the place
    on the photo are kept.

    Parameters
    ----------
    ceiling : Ceiling
    rng : numpy.random.Generator
    n_views : int
        Whole-card views (``n_views // 4`` half-seen and bare views besides).
    symbols : sequence of str, optional
    degradation : ceilnav.camera.Degradation, optional
    table : TemplateTable, optional
        The default table by default.
    params : RobotParams, optional
    photo_shape : tuple, optional
        Shape of the photo the ceiling was made from (its texture is the photo
        mirrored 2 x 2), for the places on the photo; the texture's own if None.
    progress : callable, optional
        ``progress(views_done, views_total)``, called after each view, whole, half-seen
        or bare (``check-ceiling``'s progress bar).

    Returns
    -------
    Diagnosis
    """
    from ..recognition import TemplateTable
    from ..robot import RobotParams
    from ..vision import blob_verdicts, observe

    rng = validate.rng("rng", rng)
    t = table if table is not None else TemplateTable.default()
    params = RobotParams() if params is None else params
    shape = ceiling.image_bgr.shape if photo_shape is None else photo_shape
    mask = card_coloured(np.ascontiguousarray(ceiling.image_bgr))  # the vision's colour masks
    vs: list[View] = views(ceiling, rng, n_views, symbols=symbols, params=params)
    tally, lost, false_px = _Tally(), [], []
    for v in vs:  # as score() with recogniser(t) counts them, keeping what the lost ones show
        frame = _render(ceiling, v, params, degradation)
        obs = observe(frame, params)
        names = [m.symbol for m in (t.classify(o) for o in obs) if m is not None]
        tally.add(v, names, _true_margin_m(t, obs, v.symbol))
        if progress is not None:
            progress(len(tally), len(vs))
        if v.kind != "whole":
            if v.kind == "bare" and names:
                false_px.append(_photo_px(ceiling, v.robot_pose_world[:2], shape))
            continue
        named, wrong = v.symbol in names, any(n != v.symbol for n in names)
        if named and not wrong:
            continue
        lm = v.landmarks[0]
        if wrong:
            cause, detail = "misnamed", f"named {', '.join(n for n in names if n != v.symbol)}"
        elif any(o.complete for o in obs):
            o = next(o for o in obs if o.complete)
            d = t.distances(o).get(v.symbol, float("nan"))
            cause = "off its template"
            detail = f"{1e3 * d:.1f} mm from it, accepted within {1e3 * t.threshold_m:.1f} mm"
        elif obs:
            cause, detail = "not whole", "outline not card-like"
        else:
            reasons = [b.verdict for b in blob_verdicts(frame, params) if b.rejected]
            rejected = [r for r in reasons if r != "area"] or reasons
            cause = "joined" if rejected else "not found"
            detail = f"blob rejected: {Counter(rejected).most_common(1)[0][0]}" if rejected \
                else "no blue and yellow blob"
        lost.append(LostCard(v.symbol, cause, detail,
                             _photo_px(ceiling, lm.card_to_world(np.zeros(2)), shape),
                             _colour_gap_m(ceiling, mask, lm.corners_world())))
    coloured = float(np.count_nonzero(mask)) / mask.size
    return Diagnosis(tally.survey(), tuple(lost), tuple(false_px), coloured,
                     recognition_margin_m(t))
