"""Coloured clutter on ceilings, and cards placed so that it touches their edges.

Real ceilings carry things of strong colour: warm wood with grain and knots,
posters and signs, warm light fittings, blue and orange ducts and cable trays.
A card glued beside one is touched by it along an edge, so the blob of
card-coloured pixels can run on into the clutter. Each generator here draws
one repeating tile of such a ceiling (like :mod:`.textures`) and marks the
clutter in :attr:`Ceiling.coloured`; :func:`touching_views` places whole cards
that the clutter touches (their outline within ``gap_m`` of it, never over it)
and bare views of the same ceiling, for :func:`ceilnav.ceilings.score`.

References
----------
.. [1] Shih & Ku (2016), section 5.1 (the camera's scale and view).
"""

from __future__ import annotations

import cv2
import numpy as np

from .. import validate
from .survey import View
from .textures import METRES_PER_PIXEL, Ceiling, _canvas, _done, _smooth_field

__all__ = [
    "warm_wood",
    "posters",
    "warm_lights",
    "ducts",
    "CLUTTER_GENERATORS",
    "touching_views",
]


def _plain(rng, period_m: float, metres_per_pixel: float):
    """The checked ``rng`` and the painted ceiling the clutter hangs on (off-white with a
    faint shade, float32 BGR), one period square.
    """
    rng = validate.rng("rng", rng)
    shape = _canvas(period_m, metres_per_pixel)
    img = np.empty(shape + (3,), np.float32)
    img[:] = (200.0, 203.0, 206.0)
    img += _smooth_field(rng, shape, 60.0, 3.0)[..., None]
    return rng, img


def warm_wood(rng, *, period_m: float = 1.2,
              metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Bands of warm wood panelling (honey to orange, hue 18-30 deg) with grain and dark knots.

    The wood covers about half the ceiling in panels 0.3-0.5 m wide separated
    by painted strips; its grain runs along the panel, and its knots are
    dark-ringed ellipses 10-40 mm across.
    """
    rng, img = _plain(rng, period_m, metres_per_pixel)
    shape = h, w = img.shape[:2]
    s = metres_per_pixel
    coloured = np.zeros(shape, np.uint8)
    r = int(rng.integers(0, h // 4))
    while r < h:
        width = int(round(rng.uniform(0.3, 0.5) / s))
        rows = slice(r, min(r + width, h))
        n = rows.stop - rows.start
        base = np.array([rng.uniform(40, 80), rng.uniform(105, 140), rng.uniform(175, 215)])
        # grain along the panel: fine lines across it, wavering over tens of centimetres
        wobble = _smooth_field(rng, (n, w), 40.0, 1.0)
        across = np.arange(n, dtype=np.float32)[:, None] * float(rng.uniform(0.6, 1.0))
        grain = np.sin(across + 3.0 * wobble)
        img[rows] = base.astype(np.float32) * (1.0 + 0.1 * grain[..., None])
        coloured[rows] = 255
        for _ in range(int(rng.integers(2, 6))):
            c = (int(rng.integers(0, w)), int(rng.integers(rows.start, rows.stop)))
            ax = (int(rng.uniform(0.005, 0.02) / s), int(rng.uniform(0.004, 0.012) / s))
            cv2.ellipse(img, c, (ax[0] + 3, ax[1] + 3), 0.0, 0, 360, (25.0, 45.0, 80.0), -1,
                        cv2.LINE_AA)
            cv2.ellipse(img, c, ax, 0.0, 0, 360, tuple(0.7 * base), -1, cv2.LINE_AA)
        img[rows.start:rows.start + 2] *= 0.5  # the panel's edge joint
        r += width + int(round(rng.uniform(0.15, 0.4) / s))
    return _done("warm wood", img, s, coloured)


#: Saturated poster and sign colours (BGR): red, orange, green, magenta, blue, cyan.
_POSTER_BGR = ((40.0, 40.0, 210.0), (20.0, 120.0, 240.0), (50.0, 170.0, 40.0),
               (170.0, 50.0, 200.0), (200.0, 100.0, 20.0), (210.0, 190.0, 30.0))


def posters(rng, *, period_m: float = 1.2,
            metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Posters and signs 0.2-0.5 m across in saturated red, orange, green, magenta, blue, cyan.

    Each carries blocks of white or black print; none is a blue glyph inside a
    yellow field.
    """
    rng, img = _plain(rng, period_m, metres_per_pixel)
    shape = h, w = img.shape[:2]
    s = metres_per_pixel
    coloured = np.zeros(shape, np.uint8)
    for k in range(6):
        bg = _POSTER_BGR[k % len(_POSTER_BGR)]
        pw, ph = int(rng.uniform(0.2, 0.5) / s), int(rng.uniform(0.2, 0.45) / s)
        x0, y0 = int(rng.integers(0, w - pw)), int(rng.integers(0, h - ph))
        img[y0:y0 + ph, x0:x0 + pw] = bg
        ink = (240.0, 240.0, 240.0) if k % 2 else (25.0, 25.0, 25.0)
        for t in range(int(rng.integers(2, 5))):
            ty = y0 + (t + 1) * ph // 6
            img[ty:ty + max(ph // 14, 2), x0 + pw // 8:x0 + 7 * pw // 8] = ink
        coloured[y0:y0 + ph, x0:x0 + pw] = 255
    return _done("posters", img, s, coloured)


def warm_lights(rng, *, period_m: float = 1.2,
                metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Warm light fittings: round and long lamps of a warm white to amber glow with a halo.

    The lamp faces are clipped warm white at their centres and amber (hue 30-40
    deg, saturation 0.4-0.6, the card's yellow range) towards their rims; a
    halo warms the ceiling around them over about 40 mm.
    """
    rng, img = _plain(rng, period_m, metres_per_pixel)
    shape = h, w = img.shape[:2]
    s = metres_per_pixel
    lamp = np.zeros(shape, np.float32)
    edge = int(0.6 / s)  # lamps and halos stay inside the tile, so that it repeats
    for k in range(5):
        c = (int(rng.integers(edge // 2, w - edge // 2)),
             int(rng.integers(edge // 2, h - edge // 2)))
        if k % 2:
            cv2.circle(lamp, c, int(rng.uniform(0.08, 0.15) / s), 1.0, -1, cv2.LINE_AA)
        else:
            half = (int(rng.uniform(0.25, 0.5) / s), int(rng.uniform(0.04, 0.08) / s))
            cv2.ellipse(lamp, c, half, float(rng.uniform(0, 180)), 0, 360, 1.0, -1, cv2.LINE_AA)
    core = cv2.erode(lamp, np.ones((15, 15), np.uint8))
    halo = cv2.GaussianBlur(lamp, (0, 0), 0.04 / s / 2)
    amber = np.array([90.0, 190.0, 250.0], np.float32)
    white = np.array([225.0, 245.0, 255.0], np.float32)
    face = amber + (white - amber) * cv2.GaussianBlur(core, (0, 0), 6.0)[..., None]
    tint = np.array([-0.1, 0.0, 0.05], np.float32)  # the halo's light is warm
    warm = img * (1 + 0.2 * halo[..., None]) * (1 + halo[..., None] * tint)
    img = warm * (1 - lamp[..., None]) + face * lamp[..., None]
    coloured = np.where(cv2.dilate(lamp, np.ones((5, 5), np.uint8)) > 0.02, 255, 0)
    return _done("warm lights", img, s, coloured.astype(np.uint8))


def ducts(rng, *, period_m: float = 1.2,
          metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Blue and orange ducts and cable trays crossing the ceiling, shaded as cylinders.

    Two or three runs 0.1-0.3 m wide along either axis, painted blue or safety
    orange, darker towards their sides.
    """
    rng, img = _plain(rng, period_m, metres_per_pixel)
    shape = h, w = img.shape[:2]
    s = metres_per_pixel
    coloured = np.zeros(shape, np.uint8)
    paints = ((190.0, 110.0, 30.0), (20.0, 110.0, 235.0))
    for k in range(int(rng.integers(2, 4))):
        width = int(rng.uniform(0.1, 0.3) / s)
        paint = np.array(paints[k % 2], np.float32)
        t = np.linspace(-1.0, 1.0, width, dtype=np.float32)
        shade = (0.6 + 0.4 * np.sqrt(1.0 - t * t))[:, None] * paint  # (width, 3)
        if k % 2 == 0:
            r0 = int(rng.integers(0, h - width))
            img[r0:r0 + width] = shade[:, None, :]
            coloured[r0:r0 + width] = 255
        else:
            c0 = int(rng.integers(0, w - width))
            img[:, c0:c0 + width] = shade[None, :, :]
            coloured[:, c0:c0 + width] = 255
    return _done("ducts", img, s, coloured)


#: Every clutter generator by name, each ``f(rng) -> Ceiling``.
CLUTTER_GENERATORS = {
    "warm wood": warm_wood,
    "posters": posters,
    "warm lights": warm_lights,
    "ducts": ducts,
}


def _footprint(ceiling: Ceiling, corners_world: np.ndarray, grow_m: float):
    """The card's outline grown by ``grow_m``, rasterised on the texture (rows, cols, mask)."""
    s = ceiling.metres_per_pixel
    h, w = ceiling.coloured.shape
    # texture pixel (j, i) lies at world (j s, -i s), repeating
    px = np.column_stack([corners_world[:, 0] / s, -corners_world[:, 1] / s])
    lo = np.floor(px.min(axis=0) - grow_m / s - 2).astype(int)
    hi = np.ceil(px.max(axis=0) + grow_m / s + 2).astype(int)
    mask = np.zeros((hi[1] - lo[1] + 1, hi[0] - lo[0] + 1), np.uint8)
    cv2.fillConvexPoly(mask, np.round(px - lo).astype(np.int32), 255)
    if grow_m > 0:
        k = 2 * int(np.ceil(grow_m / s)) + 1
        mask = cv2.dilate(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
    rows = np.arange(lo[1], hi[1] + 1) % h
    cols = np.arange(lo[0], hi[0] + 1) % w
    return rows, cols, mask > 0


def touching_views(ceiling: Ceiling, rng, n_views: int = 36, *, gap_m: float = 0.005,
                   n_bare: int | None = None, symbols=None, params=None) -> list[View]:
    """Views of whole cards that the ceiling's clutter touches, and bare views.

    Each card (cycling through ``symbols``) is put at a random pose fully in
    the view of a robot at a random pose, clear of the clutter
    (:attr:`Ceiling.coloured`) but with clutter within ``gap_m`` of its
    outline: the clutter touches an edge or a corner of it.

    Parameters
    ----------
    ceiling : Ceiling
        A ceiling with clutter marked in ``coloured``.
    rng : numpy.random.Generator
    n_views : int
        Whole-card views.
    gap_m : float
        Largest gap between the card's outline and the clutter, metres.
    n_bare : int, optional
        Views of the bare ceiling (``n_views // 4`` by default).
    symbols : sequence of str, optional
        The cards (all 36 by default).
    params : RobotParams, optional

    Returns
    -------
    list of View

    Raises
    ------
    ValueError
        If the ceiling has no clutter, or no touching pose is found for a card.
    """
    from ..camera import card_whole_in_view
    from ..frames import robot_to_world
    from ..landmarks import SYMBOLS, Landmark
    from ..robot import RobotParams

    rng = validate.rng("rng", rng)
    if not ceiling.coloured.any():
        raise ValueError(f"ceiling {ceiling.name!r} has no clutter marked in its coloured mask")
    syms = tuple(SYMBOLS if symbols is None else symbols)
    params = RobotParams() if params is None else params
    n_bare = n_views // 4 if n_bare is None else n_bare
    period = np.array(ceiling.image_bgr.shape[1::-1]) * ceiling.metres_per_pixel
    clutter = ceiling.coloured > 0

    def robot_pose():
        return np.array([*(rng.random(2) * period), rng.uniform(-np.pi, np.pi)])

    def touched(sym):
        for _ in range(4000):
            robot = robot_pose()
            x_r, y_r = float(rng.uniform(-0.25, 0.25)), float(rng.uniform(-0.06, 0.06))
            p = robot_to_world(np.array([x_r, y_r]), robot)
            lm = Landmark(sym, float(p[0]), float(p[1]), float(rng.uniform(-np.pi, np.pi)))
            if not card_whole_in_view(lm, robot, params, 4.0):
                continue
            corners = lm.corners_world()
            rows, cols, inside = _footprint(ceiling, corners, 0.0)
            if clutter[np.ix_(rows, cols)][inside].any():
                continue
            rows, cols, near = _footprint(ceiling, corners, gap_m)
            if clutter[np.ix_(rows, cols)][near].any():
                return View("whole", sym, robot, (lm,), int(rng.integers(2**31)))
        raise ValueError(f"found no pose of card {sym!r} that the clutter of "
                         f"{ceiling.name!r} touches")

    out = [touched(syms[i % len(syms)]) for i in range(n_views)]
    out += [View("bare", "", robot_pose(), (), int(rng.integers(2**31))) for _ in range(n_bare)]
    return out
