"""Ceilings people have, as seeded textures for :class:`ceilnav.camera.CeilingCamera`.

Each generator draws one repeating tile of a ceiling (1.2 m x 1.2 m by
default, two 600 mm tiles each way) at the camera's scale (1.225 mm/px, so
the camera resamples nothing) from an explicit ``numpy.random.Generator``,
and returns a :class:`Ceiling`: the BGR image, its scale and a mask of the
parts that are coloured like a card's blue or yellow (signs), which
:func:`card_clear_of_colour` uses to keep test cards off them. Use one as

>>> import numpy as np
>>> from ceilnav.camera import CeilingCamera
>>> c = tile_grid(np.random.default_rng(0))
>>> cam = CeilingCamera([], ceiling_image=c.image_bgr,
...                     ceiling_metres_per_pixel=c.metres_per_pixel)

The ceilings (:data:`GENERATORS`): a suspended grid of 600 mm tiles on light
or on dark T-bars, speckled acoustic tiles, plaster with stains and cracks,
wood and metal panels, recessed light panels (saturated, with glare and
bloom), vents and sprinkler heads, cable trays, and coloured signs (hazard
yellow, blue, green) that are not cards.

References
----------
.. [1] Shih & Ku (2016), section 5.1 (the camera's scale and view).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .. import validate

__all__ = [
    "Ceiling",
    "tile_grid",
    "acoustic_tiles",
    "plaster",
    "panels",
    "light_panels",
    "vents_and_sprinklers",
    "cable_trays",
    "signs",
    "GENERATORS",
    "card_clear_of_colour",
    "card_coloured",
]

#: The camera's scale (1.225 mm/px, section 2 of the paper): the textures are drawn at it.
METRES_PER_PIXEL = 0.001225
#: Side of a suspended-ceiling tile, metres.
TILE_M = 0.6


@dataclass(frozen=True, eq=False)
class Ceiling:
    """One repeating tile of a ceiling.

    Attributes
    ----------
    name : str
        The generator's name.
    image_bgr : numpy.ndarray of uint8, shape (rows, cols, 3)
        The texture; it repeats in both directions.
    metres_per_pixel : float
        Ceiling size of one texture pixel.
    coloured : numpy.ndarray of uint8, shape (rows, cols)
        255 where the ceiling carries something card-coloured (a sign), else 0.
    """

    name: str
    image_bgr: np.ndarray = field(repr=False)
    metres_per_pixel: float
    coloured: np.ndarray = field(repr=False)


def _canvas(period_m: float, mpp: float) -> tuple[int, int]:
    n = int(round(period_m / mpp))
    if n < 16:
        raise ValueError(f"period_m / metres_per_pixel must be >= 16 pixels, got {n}")
    return n, n


def _smooth_field(rng, shape, scale_px: float, amplitude: float) -> np.ndarray:
    """Periodic low-frequency noise (float32, zero mean, about +-amplitude)."""
    h, w = shape
    small = rng.standard_normal((max(h // int(scale_px), 2), max(w // int(scale_px), 2)))
    small = small.astype(np.float32)
    big = cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)
    big = cv2.GaussianBlur(big, (0, 0), scale_px / 2, borderType=cv2.BORDER_REFLECT)
    sd = float(big.std()) or 1.0
    return big * np.float32(amplitude / sd)


def _base(shape, bgr, rng, variation: float) -> np.ndarray:
    img = np.empty(shape + (3,), np.float32)
    img[:] = np.asarray(bgr, np.float32)
    if variation > 0:
        img += _smooth_field(rng, shape, 60.0, variation)[..., None]
    return img


def _speckle(img: np.ndarray, rng, density: float, sigma: float) -> None:
    img += rng.normal(0.0, sigma, img.shape[:2]).astype(np.float32)[..., None] * (
        rng.random(img.shape[:2]) < density
    )[..., None]


def _grid(img: np.ndarray, mpp: float, bar_bgr, bar_m: float = 0.024) -> None:
    """T-bars every 600 mm, centred on multiples of 600 mm (they wrap across the period)."""
    h, w = img.shape[:2]
    tile = TILE_M / mpp
    half = int(round(bar_m / mpp / 2))
    for n, axis in ((w, 1), (h, 0)):
        for k in range(int(round(n / tile)) + 1):
            c = int(round(k * tile))
            idx = np.arange(c - half, c + half) % n
            if axis == 1:
                img[:, idx] = bar_bgr
            else:
                img[idx, :] = bar_bgr


def _drawn_over(generator, rng, period_m: float, mpp: float):
    """The checked ``rng`` and a float32 copy of ``generator``'s ceiling, to draw more on."""
    rng = validate.rng("rng", rng)
    base = generator(rng, period_m=period_m, metres_per_pixel=mpp)
    return rng, base.image_bgr.astype(np.float32)


def _done(name, img, mpp, coloured=None) -> Ceiling:
    out = np.clip(np.rint(img), 0, 255).astype(np.uint8)
    if coloured is None:
        coloured = np.zeros(out.shape[:2], np.uint8)
    out.setflags(write=False)
    coloured.setflags(write=False)
    return Ceiling(name, out, mpp, coloured)


def tile_grid(rng, *, dark_bars: bool = False, period_m: float = 1.2,
              metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """A suspended ceiling: 600 x 600 mm mineral tiles on 24 mm T-bars.

    Tiles are off-white with fine fissures and a slight tile-to-tile shade;
    the bars are white enamel (``dark_bars=False``) or black (``True``).
    """
    rng = validate.rng("rng", rng)
    shape = _canvas(period_m, metres_per_pixel)
    img = _base(shape, (205.0, 208.0, 210.0), rng, 3.0)
    _speckle(img, rng, 0.05, 14.0)
    tile = int(round(TILE_M / metres_per_pixel))
    for r in range(0, shape[0], tile):
        for c in range(0, shape[1], tile):
            img[r:r + tile, c:c + tile] += float(rng.normal(0.0, 4.0))
    bar = (40.0, 40.0, 42.0) if dark_bars else (236.0, 238.0, 238.0)
    _grid(img, metres_per_pixel, bar)
    return _done("tile grid, dark bars" if dark_bars else "tile grid, light bars", img,
                 metres_per_pixel)


def acoustic_tiles(rng, *, period_m: float = 1.2,
                   metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Speckled acoustic tiles: dense dark pits (1-3 mm) on grey-white, light T-bars."""
    rng = validate.rng("rng", rng)
    shape = _canvas(period_m, metres_per_pixel)
    img = _base(shape, (190.0, 192.0, 194.0), rng, 4.0)
    n = int(0.004 * shape[0] * shape[1])
    xs = rng.integers(0, shape[1], n)
    ys = rng.integers(0, shape[0], n)
    rs = rng.integers(1, 3, n)
    grey = rng.uniform(70.0, 150.0, n)
    for x, y, r, g in zip(xs, ys, rs, grey, strict=True):
        cv2.circle(img, (int(x), int(y)), int(r), (g, g, g + 2), -1, cv2.LINE_AA)
    _speckle(img, rng, 0.3, 10.0)
    _grid(img, metres_per_pixel, (228.0, 230.0, 231.0), 0.015)
    return _done("acoustic tiles", img, metres_per_pixel)


def plaster(rng, *, period_m: float = 1.2,
            metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Painted plaster: uneven shade, brownish water stains with darker rims, thin cracks."""
    rng = validate.rng("rng", rng)
    shape = _canvas(period_m, metres_per_pixel)
    img = _base(shape, (200.0, 204.0, 208.0), rng, 6.0)
    for _ in range(int(rng.integers(2, 5))):
        mask = np.zeros(shape, np.float32)
        c = (int(rng.integers(0, shape[1])), int(rng.integers(0, shape[0])))
        axes = (int(rng.integers(40, 160)), int(rng.integers(30, 120)))
        cv2.ellipse(mask, c, axes, float(rng.uniform(0, 180)), 0, 360, 1.0, -1)
        mask = cv2.GaussianBlur(mask, (0, 0), 12.0)
        rim = np.clip(mask * (1 - mask) * 4, 0, 1)
        # a water stain: a little darker and browner (saturation well under a card's yellow)
        img += (mask * 0.5 + rim)[..., None] * np.array([-30.0, -22.0, -12.0], np.float32)
    for _ in range(int(rng.integers(2, 5))):
        p = np.array([rng.uniform(0, shape[1]), rng.uniform(0, shape[0])])
        a = rng.uniform(0, 2 * np.pi)
        pts = [p.copy()]
        for _ in range(int(rng.integers(10, 30))):
            a += rng.normal(0, 0.5)
            p = p + rng.uniform(5, 20) * np.array([np.cos(a), np.sin(a)])
            pts.append(p.copy())
        cv2.polylines(img, [np.round(np.array(pts)).astype(np.int32)], False,
                      (110.0, 112.0, 115.0), 1, cv2.LINE_AA)
    _speckle(img, rng, 0.2, 5.0)
    return _done("plaster", img, metres_per_pixel)


def panels(rng, *, metal: bool = False, period_m: float = 1.2,
           metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Long panels 150 mm wide with dark joints: wood (grain) or perforated metal.

    The wood is a dark, reddish stain (hue about 20-28 deg, under the card's
    yellow range of 30-80 deg); a pale pine ceiling is yellow to the camera
    and is what ``check-ceiling`` is for.
    """
    rng = validate.rng("rng", rng)
    shape = _canvas(period_m, metres_per_pixel)
    h, w = shape
    width = int(round(0.15 / metres_per_pixel))
    if metal:
        img = _base(shape, (168.0, 170.0, 172.0), rng, 3.0)
        yy, xx = np.mgrid[0:h, 0:w]
        holes = ((xx % 8) < 2) & ((yy % 8) < 2)
        img[holes] *= 0.55
        img += rng.normal(0, 3.0, (1, w)).astype(np.float32)[..., None]  # brushed
    else:
        img = np.empty(shape + (3,), np.float32)
        for k in range(0, h, width):
            base = np.array([60.0, 92.0, 140.0]) * rng.uniform(0.85, 1.1)
            grain = _smooth_field(rng, (width, w), 12.0, 1.0)
            grain = np.sin(grain * 3.0 + np.linspace(0, 40, w, dtype=np.float32)[None, :])
            rows = slice(k, min(k + width, h))
            n = rows.stop - rows.start
            img[rows] = base.astype(np.float32) * (1.0 + 0.08 * grain[:n, :, None])
    for k in range(0, h, width):
        img[k:k + 3] *= 0.45  # the joint
    _speckle(img, rng, 0.2, 4.0)
    return _done("metal panels" if metal else "wood panels", img, metres_per_pixel)


def light_panels(rng, *, period_m: float = 1.2,
                 metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """A tile grid with recessed 600 x 600 mm light panels: saturated white, glare and bloom.

    One tile in each period is a light (clipped at 255), with a bloom that
    brightens its neighbours over about 60 mm and a glare streak.
    """
    rng, img = _drawn_over(tile_grid, rng, period_m, metres_per_pixel)
    h, w = img.shape[:2]
    tile = int(round(TILE_M / metres_per_pixel))
    light = np.zeros((h, w), np.float32)
    i, j = int(rng.integers(0, h // tile)), int(rng.integers(0, w // tile))
    m = int(round(0.03 / metres_per_pixel))
    light[i * tile + m:(i + 1) * tile - m, j * tile + m:(j + 1) * tile - m] = 1.0
    bloom = cv2.GaussianBlur(light, (0, 0), 0.06 / metres_per_pixel / 2)
    img = img * (1 + 0.35 * bloom[..., None]) + 255.0 * light[..., None]
    streak = np.zeros((h, w), np.float32)
    cv2.line(streak, (j * tile, i * tile), ((j + 1) * tile, (i + 1) * tile), 1.0, 9)
    img += 60.0 * cv2.GaussianBlur(streak, (0, 0), 6.0)[..., None]
    return _done("light panels", img, metres_per_pixel)


def vents_and_sprinklers(rng, *, period_m: float = 1.2,
                         metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """A tile grid with a slotted air vent and chrome sprinkler heads (with red glass bulbs)."""
    rng, img = _drawn_over(tile_grid, rng, period_m, metres_per_pixel)
    h, w = img.shape[:2]
    s = metres_per_pixel
    side = int(round(0.4 / s))
    x0, y0 = int(rng.integers(0, w - side)), int(rng.integers(0, h - side))
    img[y0:y0 + side, x0:x0 + side] = (150.0, 152.0, 154.0)
    for r in range(y0 + 8, y0 + side - 8, 14):
        img[r:r + 7, x0 + 8:x0 + side - 8] = (45.0, 45.0, 48.0)
    for _ in range(int(rng.integers(3, 7))):
        c = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        cv2.circle(img, c, int(0.03 / s), (120.0, 122.0, 125.0), -1, cv2.LINE_AA)
        cv2.circle(img, c, int(0.02 / s), (215.0, 215.0, 220.0), -1, cv2.LINE_AA)
        cv2.circle(img, c, int(0.005 / s), (40.0, 40.0, 200.0), -1, cv2.LINE_AA)
    return _done("vents and sprinklers", img, metres_per_pixel)


def cable_trays(rng, *, period_m: float = 1.2,
                metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """Plaster crossed by a galvanised wire cable tray with grey, black, white and red cables."""
    rng, img = _drawn_over(plaster, rng, period_m, metres_per_pixel)
    h, w = img.shape[:2]
    s = metres_per_pixel
    width = int(round(0.2 / s))
    r0 = int(rng.integers(0, h - width))
    img[r0:r0 + width] = img[r0:r0 + width] * 0.55 + 40.0
    colours = [(90.0, 90.0, 92.0), (30.0, 30.0, 30.0), (225.0, 225.0, 225.0), (40.0, 40.0, 180.0)]
    r = r0 + 6
    while r < r0 + width - 10:
        d = int(rng.integers(5, 12))
        col = colours[int(rng.integers(0, len(colours)))]
        img[r:r + d] = col
        img[r + d - 2:r + d] *= 0.7  # shading under the cable
        r += d + int(rng.integers(0, 4))
    for c in range(0, w, int(round(0.1 / s))):
        img[r0:r0 + width, c:c + 3] = (175.0, 178.0, 180.0)  # the tray's wires
    img[r0:r0 + 4] = img[r0 + width - 4:r0 + width] = (175.0, 178.0, 180.0)
    return _done("cable trays", img, metres_per_pixel)


def signs(rng, *, period_m: float = 1.2,
          metres_per_pixel: float = METRES_PER_PIXEL) -> Ceiling:
    """A tile grid carrying coloured signs: hazard-yellow with black text, blue with white, green.

    The signs are yellows and blues of about a card's hue and saturation, but
    never a blue glyph inside a yellow field; their footprint is ``coloured``.
    """
    rng, img = _drawn_over(tile_grid, rng, period_m, metres_per_pixel)
    h, w = img.shape[:2]
    s = metres_per_pixel
    coloured = np.zeros((h, w), np.uint8)
    kinds = [((30.0, 200.0, 235.0), (20.0, 20.0, 20.0)),   # hazard yellow, black text
             ((170.0, 80.0, 20.0), (240.0, 240.0, 240.0)),  # blue, white text
             ((60.0, 150.0, 30.0), (240.0, 240.0, 240.0))]  # exit green
    for k in range(3):
        bg, fg = kinds[k]
        sw, sh = int(round(rng.uniform(0.15, 0.3) / s)), int(round(rng.uniform(0.08, 0.15) / s))
        x0, y0 = int(rng.integers(0, w - sw)), int(rng.integers(0, h - sh))
        img[y0:y0 + sh, x0:x0 + sw] = bg
        for t in range(int(rng.integers(3, 6))):
            tx = x0 + 10 + t * (sw - 20) // 6
            img[y0 + sh // 3:y0 + 2 * sh // 3, tx:tx + max((sw - 20) // 10, 2)] = fg
        coloured[y0:y0 + sh, x0:x0 + sw] = 255
    return _done("signs", img, metres_per_pixel, coloured)


#: Every generator by name, each ``f(rng) -> Ceiling``.
GENERATORS = {
    "tile grid, light bars": lambda rng: tile_grid(rng),
    "tile grid, dark bars": lambda rng: tile_grid(rng, dark_bars=True),
    "acoustic tiles": acoustic_tiles,
    "plaster": plaster,
    "wood panels": lambda rng: panels(rng),
    "metal panels": lambda rng: panels(rng, metal=True),
    "light panels": light_panels,
    "vents and sprinklers": vents_and_sprinklers,
    "cable trays": cable_trays,
    "signs": signs,
}


def card_clear_of_colour(ceiling: Ceiling, corners_world: np.ndarray, margin_m: float = 0.03
                         ) -> bool:
    """True if a card (world corners) keeps ``margin_m`` from every coloured part of the ceiling.

    The texture is fixed to the world as :class:`ceilnav.camera.CeilingCamera`
    lays it (pixel (j, i) at world (j s, -i s), repeating).
    """
    if not ceiling.coloured.any():
        return True
    s = ceiling.metres_per_pixel
    h, w = ceiling.coloured.shape
    pts = np.asarray(corners_world, float)
    lo, hi = pts.min(axis=0) - margin_m, pts.max(axis=0) + margin_m
    cols = np.arange(int(np.floor(lo[0] / s)), int(np.ceil(hi[0] / s)) + 1) % w
    rows = np.arange(int(np.floor(-hi[1] / s)), int(np.ceil(-lo[1] / s)) + 1) % h
    return not ceiling.coloured[np.ix_(rows, cols)].any()


def card_coloured(image_bgr: np.ndarray, vision=None) -> np.ndarray:
    """0/255 mask of the pixels a card's blue or yellow could be taken for (the vision's masks).

    The hue and saturation tests of :mod:`ceilnav.vision` (colour detection,
    Figure 8), opened by 3 x 3 so single noisy pixels do not count.
    """
    from ..vision import VisionParams
    from ..vision.coarse import colour_masks

    vp = vision if vision is not None else VisionParams()
    hsv = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2HSV)
    blue, yellow = colour_masks(hsv, vp)
    return cv2.morphologyEx(cv2.bitwise_or(blue, yellow), cv2.MORPH_OPEN,
                            np.ones((3, 3), np.uint8))
