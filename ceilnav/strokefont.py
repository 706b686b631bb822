"""The package's own stroke font and rasteriser: the card glyphs as data, drawn bit-exactly.

The landmark glyphs are defined by data this package ships, not by a library's
font renderer: ``ceilnav/data/stroke_font.json`` holds, for every symbol, the
centre lines of its strokes as polylines in font units (x right, y up,
baseline 0, cap height 100; arcs pre-sampled to points, fixed decimals). A
glyph drawn with stroke width ``w`` is the union of the round-capped capsules
of width ``w`` along every segment (round joins follow automatically).

:func:`stroke_mask` rasterises such a union with numpy alone, using only
``+ - * /`` and comparisons, segment by segment inside each segment's bounding
box, so the raster is the same bit for bit on every platform and with every
OpenCV. The PDF writer of :mod:`ceilnav.landmarks` strokes the same polylines
(round caps and joins), so print and model share one definition.

Fonts (:data:`STROKE_FONTS`) are the shipped glyphs seen through a fixed
horizontal scale: ``"sans"`` (the default, as designed), ``"sans_condensed"``
(x scaled by 0.72) and ``"sans_wide"`` (x scaled by 1.35). Italic is a shear
of the points (x += 0.21 y, about 12 degrees).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = [
    "STROKE_FONTS",
    "ITALIC_SLANT",
    "StrokeFont",
    "FontError",
    "load_stroke_font",
    "stroke_font",
    "glyph_paths",
    "stroke_mask",
]

#: The shipped font file.
FONT_PATH = Path(__file__).with_name("data") / "stroke_font.json"
#: Font name -> (file, horizontal scale of the glyphs).
STROKE_FONTS = {
    "sans": (FONT_PATH, 1.0),
    "sans_condensed": (FONT_PATH, 0.72),
    "sans_wide": (FONT_PATH, 1.35),
}
#: Italic shear: x += ITALIC_SLANT * y (font units), about 12 degrees.
ITALIC_SLANT = 0.21
_FORMAT = "ceilnav-stroke-font"


class FontError(ValueError):
    """A stroke-font file that does not follow the format; says where and what was expected."""


@dataclass(frozen=True)
class StrokeFont:
    """A single-stroke font: per symbol, polylines of the stroke centre lines (font units).

    Parameters
    ----------
    name : str
        The font's name (from the file).
    cap_height : float
        Height of the capitals in font units (the design's reference height).
    decimals : int
        Decimals of every coordinate in the file.
    glyphs : dict of str to tuple of numpy.ndarray
        Symbol -> polylines, each a read-only (N, 2) array, N >= 1.
    advance : dict of str to float
        Symbol -> horizontal advance (font units).
    """

    name: str
    cap_height: float
    decimals: int
    glyphs: dict
    advance: dict


def _fail(path, where: str, what: str):
    raise FontError(f"{path}: {where}: {what}")


def load_stroke_font(path=FONT_PATH) -> StrokeFont:
    """Load and validate a stroke-font JSON file (format ``ceilnav-stroke-font``, version 1).

    Parameters
    ----------
    path : str or pathlib.Path
        The font file; the shipped one by default.

    Returns
    -------
    StrokeFont

    Raises
    ------
    FontError
        (a ValueError) naming the file, the place in it and what was expected, if
        the file is unreadable, not JSON, of another format, or a glyph is not a
        non-empty list of polylines of finite ``[x, y]`` pairs with at most
        ``decimals`` decimals.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise FontError(f"{path}: cannot read the font file ({exc.strerror})") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FontError(f"{path}: not a JSON font file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT or doc.get("version") != 1:
        _fail(path, "header", f'expected an object with "format": "{_FORMAT}", "version": 1')
    name = doc.get("name")
    if not isinstance(name, str) or not name:
        _fail(path, "name", "expected a non-empty string")
    cap = doc.get("cap_height")
    if isinstance(cap, bool) or not isinstance(cap, (int, float)) or not (
        math.isfinite(cap) and cap > 0
    ):
        _fail(path, "cap_height", f"expected a positive number, got {cap!r}")
    dec = doc.get("decimals")
    if isinstance(dec, bool) or not isinstance(dec, int) or not 0 <= dec <= 6:
        _fail(path, "decimals", f"expected an integer 0..6, got {dec!r}")
    table = doc.get("glyphs")
    if not isinstance(table, dict) or not table:
        _fail(path, "glyphs", "expected a non-empty object symbol -> glyph")
    glyphs, advance = {}, {}
    for sym, entry in table.items():
        where = f"glyph {sym!r}"
        if len(sym) != 1:
            _fail(path, where, "a symbol must be one character")
        if not isinstance(entry, dict) or set(entry) != {"advance", "paths"}:
            _fail(path, where, 'expected {"advance": number, "paths": [polyline, ...]}')
        adv = entry["advance"]
        if isinstance(adv, bool) or not isinstance(adv, (int, float)) or not (
            math.isfinite(adv) and adv > 0
        ):
            _fail(path, f"{where} advance", f"expected a positive number, got {adv!r}")
        paths = entry["paths"]
        if not isinstance(paths, list) or not paths:
            _fail(path, f"{where} paths", "expected a non-empty list of polylines")
        out = []
        for i, line in enumerate(paths):
            if not isinstance(line, list) or not line:
                _fail(path, f"{where} path {i}", "expected a non-empty list of [x, y] points")
            for j, pt in enumerate(line):
                ok = isinstance(pt, list) and len(pt) == 2 and all(
                    not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                    and round(v, dec) == v
                    for v in pt
                )
                if not ok:
                    _fail(path, f"{where} path {i} point {j}",
                          f"expected [x, y] finite numbers with <= {dec} decimals, got {pt!r}")
            arr = np.array(line, dtype=np.float64)
            arr.setflags(write=False)
            out.append(arr)
        glyphs[sym] = tuple(out)
        advance[sym] = float(adv)
    return StrokeFont(name, float(cap), dec, glyphs, advance)


@functools.lru_cache(maxsize=8)
def _load_cached(path: str) -> StrokeFont:
    return load_stroke_font(path)


def stroke_font(name: str) -> tuple[StrokeFont, float]:
    """The font and horizontal scale behind a :data:`STROKE_FONTS` name.

    Raises
    ------
    ValueError
        For a name not in :data:`STROKE_FONTS`.
    """
    if name not in STROKE_FONTS:
        raise ValueError(f"font must be one of {sorted(STROKE_FONTS)}, got {name!r}")
    path, x_scale = STROKE_FONTS[name]
    return _load_cached(str(path)), x_scale


def glyph_paths(name: str, symbol: str, italic: bool = False) -> tuple[np.ndarray, ...]:
    """Polylines of one glyph in font units after the font's x-scale and the italic shear.

    Parameters
    ----------
    name : str
        A key of :data:`STROKE_FONTS`.
    symbol : str
        A symbol of the font.
    italic : bool
        Shear x by :data:`ITALIC_SLANT` times y.

    Returns
    -------
    tuple of numpy.ndarray, each (N, 2)

    Raises
    ------
    ValueError
        For an unknown font or a symbol the font does not have.
    """
    font, x_scale = stroke_font(name)
    if symbol not in font.glyphs:
        raise ValueError(f"font {name!r} has no glyph {symbol!r}; it has {''.join(font.glyphs)!r}")
    out = []
    for line in font.glyphs[symbol]:
        p = line.copy()
        if italic:
            p[:, 0] = p[:, 0] + ITALIC_SLANT * p[:, 1]
        p[:, 0] = p[:, 0] * x_scale
        out.append(p)
    return tuple(out)


def stroke_mask(paths: Sequence, radius_px: float, shape: tuple[int, int]) -> np.ndarray:
    """Rasterise the union of round-capped capsules of radius ``radius_px`` along polylines.

    A pixel is inked when its centre lies within ``radius_px`` of a segment
    (a one-point polyline is a dot). Coordinates are pixel-edge coordinates
    (x = column, y = row, the pixel (r, c) has its centre at (c + 0.5, r + 0.5)).
    Each segment is evaluated inside its bounding box with ``+ - * /`` and
    comparisons only, so the result is identical on every platform.

    Parameters
    ----------
    paths : sequence of (N, 2) array_like
        Polylines in pixel coordinates.
    radius_px : float
        Half the stroke width, pixels (> 0).
    shape : (int, int)
        (rows, cols) of the result.

    Returns
    -------
    numpy.ndarray of bool, shape ``shape``
    """
    rows, cols = (int(v) for v in shape)
    r = float(radius_px)
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"radius_px must be a finite number > 0, got {radius_px!r}")
    r2 = r * r
    mask = np.zeros((rows, cols), bool)
    for line in paths:
        p = np.asarray(line, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) == 0 or not np.isfinite(p).all():
            raise ValueError(f"each path must be a non-empty (N, 2) array of finite points, "
                             f"got shape {p.shape}")
        segs = [(p[0], p[0])] if len(p) == 1 else list(zip(p[:-1], p[1:], strict=True))
        for a, b in segs:
            ax, ay, bx, by = float(a[0]), float(a[1]), float(b[0]), float(b[1])
            c0 = max(0, math.floor(min(ax, bx) - r - 0.5))
            c1 = min(cols, math.ceil(max(ax, bx) + r - 0.5) + 1)
            r0 = max(0, math.floor(min(ay, by) - r - 0.5))
            r1 = min(rows, math.ceil(max(ay, by) + r - 0.5) + 1)
            if c1 <= c0 or r1 <= r0:
                continue
            dx = (np.arange(c0, c1, dtype=np.float64) + 0.5)[None, :] - ax
            dy = (np.arange(r0, r1, dtype=np.float64) + 0.5)[:, None] - ay
            ex, ey = bx - ax, by - ay
            l2 = ex * ex + ey * ey
            if l2 > 0.0:
                t = np.clip((dx * ex + dy * ey) / l2, 0.0, 1.0)
                qx = dx - t * ex
                qy = dy - t * ey
            else:
                qx, qy = np.broadcast_arrays(dx, dy)
            mask[r0:r1, c0:c1] |= qx * qx + qy * qy <= r2
    return mask
