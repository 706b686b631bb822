"""Rasters behind :class:`ceilnav.landmarks.CardDesign`: the fine label raster and its moments.

Private to :mod:`ceilnav.landmarks`; the design's public API is on ``CardDesign``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from ..features import HalfPlaneSums, feature_points_from_sums
from ..strokefont import glyph_paths, stroke_mask

if TYPE_CHECKING:
    from .design import CardDesign

#: The paper's 36 landmark symbols: digits 0-9 and upper-case letters A-Z (Figure 3).
SYMBOLS = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ"

#: Label raster values: not card, yellow background, blue glyph.
LABEL_NONE, LABEL_YELLOW, LABEL_BLUE = 0, 1, 2

#: Pitch (pixels per metre) of the fine raster behind the design's analytic numbers: 0.25 mm.
_FINE_PX_PER_M = 4000.0

GlyphMaskFn = Callable[[str, int, int], np.ndarray]


def _check_symbol(symbol) -> str:
    if not isinstance(symbol, str) or len(symbol) != 1 or symbol not in SYMBOLS:
        raise ValueError(f"symbol must be one character of SYMBOLS = {SYMBOLS!r}, got {symbol!r}")
    return symbol


def _affine_card_to_raster(src_c, src_r, dst_c, dst_r, rot_rad) -> np.ndarray:
    """2x3 affine (cv2 pixel-centre coordinates) rotating a centred raster by ``rot_rad``.

    Raster rows grow with -y, so a counter-clockwise rotation in the card frame
    is ``[[c, s], [-s, c]]`` in (col, row) coordinates.
    """
    c, s = math.cos(rot_rad), math.sin(rot_rad)
    a = np.array([[c, s], [-s, c]])
    src_centre = np.array([src_c / 2 - 0.5, src_r / 2 - 0.5])
    dst_centre = np.array([dst_c / 2 - 0.5, dst_r / 2 - 0.5])
    t = dst_centre - a @ src_centre
    return np.hstack([a, t[:, None]])


def _glyph_raster(design: CardDesign, symbol: str, px_per_m: float) -> np.ndarray:
    """Boolean mask of a user's ``glyph_mask`` filling the glyph box at ``px_per_m``."""
    bw = design.glyph_box_m[0] * px_per_m
    bh = design.glyph_box_m[1] * px_per_m
    w, h = max(1, round(bw)), max(1, round(bh))
    mask = np.asarray(design.glyph_mask(symbol, h, w))
    if mask.shape != (h, w):
        raise ValueError(
            f"glyph_mask({symbol!r}, {h}, {w}) must return shape {(h, w)}, got {mask.shape}"
        )
    return mask.astype(bool)


@functools.lru_cache(maxsize=512)
def _glyph_card(design: CardDesign, symbol: str) -> tuple[np.ndarray, ...]:
    """Stroke centre lines of the glyph in the card frame (metres), fitted to the glyph box.

    The font's polylines are scaled (keeping their aspect ratio) so that the
    ink, i.e. the polylines' bounding box grown by the stroke width, fits the
    glyph box and touches it on at least one side, and centred on
    ``glyph_centre_m``. Only ``+ - * /`` and comparisons: bit-exact everywhere.
    """
    paths = glyph_paths(design.font, symbol, bool(design.italic))
    pts = np.concatenate(paths)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = hi - lo
    t = design.stroke_m
    fits = [(box - t) / s for box, s in zip(design.glyph_box_m, span, strict=True) if s > 0]
    scale = min(fits, default=0.0)
    if scale <= 0:
        raise ValueError(
            f"CardDesign.stroke_m = {design.stroke_m!r} m is too thick for its glyph box "
            f"{design.glyph_box_m} m: the stroke must be thinner than the box's sides"
        )
    mid = (lo + hi) / 2.0
    centre = np.array(design.glyph_centre_m)
    out = []
    for p in paths:
        q = (p - mid) * scale + centre
        q.setflags(write=False)
        out.append(q)
    return tuple(out)


def _draw_labels(
    design: CardDesign, symbol: str, px_per_m: float, cols: int, rows: int, centre_px
) -> np.ndarray:
    """Label raster with the card centre at pixel-edge coordinates ``centre_px``."""
    k = px_per_m
    cx, cy = centre_px
    lab = np.zeros((rows, cols), np.uint8)
    # a pixel is card if its centre (j + 0.5 in pixel-edge coordinates) is on the card
    half_w, half_h = design.width_m * k / 2, design.height_m * k / 2
    c0, c1 = math.ceil(cx - half_w - 0.5), math.ceil(cx + half_w - 0.5)
    r0, r1 = math.ceil(cy - half_h - 0.5), math.ceil(cy + half_h - 0.5)
    lab[max(r0, 0) : max(r1, 0), max(c0, 0) : max(c1, 0)] = LABEL_YELLOW
    if design.glyph_mask is None:
        # the package's own rasteriser: capsules along the font's polylines
        paths_px = [
            np.stack([cx + p[:, 0] * k, cy - p[:, 1] * k], axis=1)
            for p in _glyph_card(design, symbol)
        ]
        ink = stroke_mask(paths_px, design.stroke_m * k / 2.0, (rows, cols))
        lab[ink & (lab == LABEL_YELLOW)] = LABEL_BLUE
        return lab
    glyph = _glyph_raster(design, symbol, k)
    gh, gw = glyph.shape
    gx, gy = design.glyph_centre_m
    c0 = round(cx + gx * k - gw / 2)
    r0 = round(cy - gy * k - gh / 2)
    rs0, cs0 = max(r0, 0), max(c0, 0)
    rs1, cs1 = min(r0 + gh, rows), min(c0 + gw, cols)
    if rs1 > rs0 and cs1 > cs0:
        sub = glyph[rs0 - r0 : rs1 - r0, cs0 - c0 : cs1 - c0]
        region = lab[rs0:rs1, cs0:cs1]
        region[sub & (region == LABEL_YELLOW)] = LABEL_BLUE
    return lab


def _centred_labels(design: CardDesign, symbol: str, px_per_m: float, pad_px: int = 0):
    """Unrotated label raster covering the card plus ``pad_px``, card centre at the centre."""
    cols = math.ceil(design.width_m * px_per_m - 1e-9) + 2 * pad_px
    rows = math.ceil(design.height_m * px_per_m - 1e-9) + 2 * pad_px
    return _draw_labels(design, symbol, px_per_m, cols, rows, (cols / 2, rows / 2))


@functools.lru_cache(maxsize=256)
def _pixel_sets(design: CardDesign, symbol: str, px_per_m: float):
    lab = _centred_labels(design, symbol, px_per_m)
    rows, cols = lab.shape
    out = []
    for value in (LABEL_BLUE, LABEL_YELLOW):
        r, c = np.nonzero(lab == value)
        pts = np.stack([(c + 0.5 - cols / 2) / px_per_m, (rows / 2 - r - 0.5) / px_per_m], axis=1)
        pts.setflags(write=False)
        out.append(pts)
    return out[0], out[1]


@functools.lru_cache(maxsize=256)
def _fine_labels(design: CardDesign, symbol: str) -> np.ndarray:
    """The design's defining 0.25 mm label raster (read-only, memoised)."""
    lab = _centred_labels(design, symbol, _FINE_PX_PER_M)
    lab.setflags(write=False)
    return lab


def _resample_fine(design: CardDesign, symbol: str, k: float, cols: int, rows: int):
    """Area-average the design's fine raster onto a ``cols x rows`` grid of pitch ``1/k``.

    A box filter as wide as one target pixel, then bilinear sampling at the
    target pixel centres: the coverage keeps the fine raster's area and
    centroid (to a few hundredths of a target pixel), whatever the ratio of
    the two pitches.
    """
    lab = _fine_labels(design, symbol)
    fine_rows, fine_cols = lab.shape
    ratio = _FINE_PX_PER_M / k
    box = 2 * max(0, int(round((ratio - 1) / 2))) + 1  # odd, so the filter is centred
    out = []
    for mask in (lab != LABEL_NONE, lab == LABEL_BLUE):
        m = cv2.blur(mask.astype(np.float32), (box, box), borderType=cv2.BORDER_CONSTANT)
        # target pixel centre j + 0.5 sits at card x = (j + 0.5 - cols / 2) / k, which is
        # fine pixel coordinate x * K + fine_cols / 2 - 0.5 (rows likewise, y down)
        to_fine = np.array(
            [
                [ratio, 0.0, (0.5 - cols / 2) * ratio + fine_cols / 2 - 0.5],
                [0.0, ratio, (0.5 - rows / 2) * ratio + fine_rows / 2 - 0.5],
            ]
        )
        res = cv2.warpAffine(
            m, to_fine, (cols, rows), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_CONSTANT, borderValue=0.0,
        )
        out.append(res)
    card, blue = out
    return card, np.minimum(blue, card)


def _grid_m(lab: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Card-frame x of each column and y of each row of a centred fine raster."""
    rows, cols = lab.shape
    k = _FINE_PX_PER_M
    return (np.arange(cols) + 0.5 - cols / 2) / k, (rows / 2 - np.arange(rows) - 0.5) / k


def _moments(m: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> tuple[float, np.ndarray]:
    """Mass ``sum(m)`` and first moment ``sum(m * (x, y))`` of a weight raster on the grid."""
    return m.sum(), np.array([m.sum(axis=0) @ xs, m.sum(axis=1) @ ys])


#: The default cards' F and B, computed once (``python -m ceilnav.cli.template_table``).
CENTRES_PATH = Path(__file__).resolve().parents[1] / "data" / "card_centres.json"
_FONT_PATH = Path(__file__).resolve().parents[1] / "data" / "stroke_font.json"


@functools.lru_cache(maxsize=16)
def design_digest(design: CardDesign) -> str | None:
    """SHA-256 (hex) of what a design's fine raster is made from; None for a custom glyph_mask."""
    if design.glyph_mask is not None:
        return None
    font = json.dumps(json.loads(_FONT_PATH.read_text()), sort_keys=True)  # not its line ends
    inputs = {"format": 1, "design": dataclasses.asdict(design), "px_per_m": _FINE_PX_PER_M,
              "font_sha256": hashlib.sha256(font.encode()).hexdigest()}
    return hashlib.sha256(json.dumps(inputs, sort_keys=True, default=repr).encode()).hexdigest()


@functools.lru_cache(maxsize=16)
def shipped_centres(digest: str | None) -> dict | None:
    """``{symbol: (F, B)}`` stored in :data:`CENTRES_PATH` for ``digest``, or None."""
    if digest is None or not CENTRES_PATH.is_file():
        return None
    data = json.loads(CENTRES_PATH.read_text())
    if data.get("digest") != digest:
        return None
    out = {}
    for sym, (f, b) in data["centres"].items():
        f, b = np.array(f, dtype=float), np.array(b, dtype=float)
        f.setflags(write=False)
        b.setflags(write=False)
        out[sym] = (f, b)
    return out


@functools.lru_cache(maxsize=256)
def _centres(design: CardDesign, symbol: str):
    """F and B of a card: the shipped numbers for the default cards, else from the raster."""
    stored = shipped_centres(design_digest(design))
    if stored is not None and symbol in stored:
        return stored[symbol]
    return raster_centres(design, symbol)


def raster_centres(design: CardDesign, symbol: str):
    """F and B from the design's fine raster (what :data:`CENTRES_PATH` stores)."""
    lab = _fine_labels(design, symbol)
    xs, ys = _grid_m(lab)
    out = []
    for value in (LABEL_BLUE, LABEL_YELLOW):
        mass, first = _moments((lab == value).astype(np.float64), xs, ys)
        c = first / mass
        c.setflags(write=False)
        out.append(c)
    return out[0], out[1]


@functools.lru_cache(maxsize=256)
def _design_features(design: CardDesign, symbol: str) -> np.ndarray:
    """F1, B1, F2, B2 of the fine raster via :func:`ceilnav.features.feature_points_from_sums`.

    The half-plane moments are taken on the raster (a pixel centre exactly on
    the bisector counts half to each side, as in :mod:`ceilnav.features`).
    """
    lab = _fine_labels(design, symbol)
    xs, ys = _grid_m(lab)
    f, b = _centres(design, symbol)
    origin = (f + b) / 2.0
    d = b - f
    d = d / np.hypot(*d)
    u = (xs[None, :] - origin[0]) * d[0] + (ys[:, None] - origin[1]) * d[1]
    pos = (u > 0).astype(np.float64) + 0.5 * (u == 0)
    moments = []
    for value in (LABEL_BLUE, LABEL_YELLOW):
        m = (lab == value).astype(np.float64)
        moments.append(_moments(m, xs, ys) + _moments(m * pos, xs, ys))
    (bm, bf, bpm, bpf), (ym, yf, ypm, ypf) = moments
    sums = HalfPlaneSums(bm, ym, bf, yf, bpm, ypm, bpf, ypf)
    feats = np.asarray(feature_points_from_sums(sums).points, dtype=float).copy()
    feats.setflags(write=False)
    return feats

