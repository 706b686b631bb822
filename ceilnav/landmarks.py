"""Landmark cards: the design, its renderer at any scale, and cards placed on a ceiling.

A landmark (paper, section 3) is a character symbol with a blue foreground (the
glyph) on a yellow background (the card). The paper only assumes that the
blue centre F and the yellow centre B differ; the landmark frame (u, v) has its
origin midway between them and its u-axis from F to B (eqs. 6-8).

Why the glyph sits off the card's centre
----------------------------------------
With card centre c, glyph area A_g and yellow area A_y, the centre of the whole
card is c = (A_g F + A_y B) / (A_g + A_y), hence ``B - c = -(A_g/A_y)(F - c)`` and

    F - B = (F - c) (1 + A_g/A_y).

A glyph centred on the card makes F = B for every centrally symmetric symbol
(0, I, N, O, X in the package's font), and nearly so for the rest. The default design
therefore puts the glyph in the lower-left part of a portrait card, so that
``|F - c|`` is set by the design and not by the symbol: |F - B| is large for
*every* symbol, and the bisector of F and B (the u = 0 line that splits the
card into the half-planes of eq. 8) runs diagonally through the glyph, which
breaks the left-right and up-down symmetries of many glyphs.

Empty half-plane
----------------
The feature points are computed by :mod:`ceilnav.features`, whose convention
applies: a half-plane without blue (or yellow) gives the landmark-frame origin
(0, 0) for that point. The default design never has an empty half-plane (the
bisector crosses every glyph), so the convention only matters for users' cards.

Card frame and raster convention
--------------------------------
The card frame has its origin at the card's centre, x along the card's long
side (towards the yellow end), y up, *as the camera sees it*: eq. (2) makes the
camera image a "map view" of the ceiling (x_r right, y_r up, as if looking
down through the ceiling from above). Rasters returned here use the same
convention as the camera: column index grows with x, row index grows with -y,
and the card centre is at the raster's geometric centre. A person standing
under the ceiling sees the mirror image of this view; see
:func:`write_cards_pdf` for what that means for printing.

Design choice (recorded numbers)
--------------------------------
The glyphs are the package's own single-stroke sans (``ceilnav/data/stroke_font.json``,
drawn by :mod:`ceilnav.strokefont`): no OpenCV font is involved, so the cards,
their centres and templates are the same bit for bit with every OpenCV
(``tests/test_card_design.py`` pins them). Confusable pairs differ by shape: a
slashed, narrower 0 against a round O, I with bars against 1 with flag and
base, a flat-topped 5 against S, B with a stem against 8, a curved 2 against
Z, D with a stem against O, a 7 with a bar, G with a wide mouth and a bar.

Criterion: the recognition margin, i.e. the smallest nearest-neighbour
distance between the 36 templates (the paper's delta, the sum of the 1-norms
of the four feature-point differences, Table 1), computed in the landmark
frame from a 0.25 mm raster (:func:`design_separation`, ``min_nn_m``),
subject to |F - B| >= 20 mm for every symbol, a stroke of at least 10 mm (8
camera pixels, so that it survives blur at 1.225 mm/px), at least 7 mm of
yellow between the ink and the card's edge, and at least about 440 mm^2 of
blue on each side of the bisector for every symbol (so that no feature point
rests on a sliver of ink). Card 160 x 200 mm portrait, glyph in the lower-left
(see above). With a first version of the glyphs, 135 random designs (95 with
the box anywhere, the three fonts, a quarter italic; 40 with it in the
lower-left, "sans"; stroke 10-16 mm) and coordinate descent from the best;
then the glyphs of the nearest pairs were reshaped (0 wider, 8 with a smaller
top loop, W with a full-height middle, G's mouth wider, 7 barred, H's and F's bars
raised, L's foot shorter) and coordinate descent rerun from four starts.
Variants with the final glyphs: smallest blue area on one side of the
bisector (mm^2, 0.5 mm raster, with its symbol), min |F - B| (mm, with its
symbol), min nearest-neighbour distance (mm, with its pair):

    square 179 mm, glyph centred (the paper's layout)         881 (L)   0.0 (0)    0.0 (6-9)
    16 x 20 cm, box 100 x 137 at (-16, -24.5), 12 mm          472 (T)  13.2 (7)    8.5 (8-X)
    default box, stroke 10 mm                                 306 (L)  19.9 (7)    5.0 (H-M)
    default box, stroke 12 mm                                 360 (L)  20.7 (7)    6.5 (H-M)
    default box, stroke 14 mm                                 410 (L)  21.6 (7)    8.5 (H-M)
    default box, stroke 18 mm                                 501 (L)  23.4 (7)   10.1 (H-N)
    default box, italic                                       609 (T)  31.0 (7)    5.3 (H-N)
    default box, sans_condensed                               526 (T)  24.7 (7)    4.9 (8-X)
    default box, sans_wide                                    345 (L)  23.0 (7)    6.9 (H-M)
    box 97 x 127 at (-24, -18), 15 mm                         334 (L)  21.3 (7)   11.9 (8-S)
    box 97 x 138 at (-24, -24), 16 mm (DEFAULT)               457 (L)  22.5 (7)   10.7 (8-A)

(A centred glyph makes 6 and 9, 180-degree turns of each other, identical;
the 97 x 127 box separates best but leaves the L too little ink beyond the
bisector.) Default design: card 160 x 200 mm (diagonal 256 mm, well inside
the 0.98 x 0.588 m view at any rotation), glyph box 97 x 138 mm centred at
(-24, -24) mm from the card centre, font "sans", 16 mm stroke (13 camera
pixels). Its numbers: min |F - B| = 22.5 mm (symbol 7), min nearest-neighbour
distance = 10.7 mm (8-A). The previous card, drawn by OpenCV's Hershey
"plain" font with a 12 mm stroke, had 22.2 mm and 7.7 mm (G-O) under OpenCV
5.1's outline font and 10.1 mm and 7.5 mm (0-O) under OpenCV 4.12's
single-stroke glyphs. ``tests/test_landmarks.py`` keeps the default row true.

References
----------
.. [1] Shih & Ku (2016), section 3, eqs. (6)-(8), Figures 2-4, Table 1.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .features import HalfPlaneSums, feature_points_from_sums
from .frames import as_points, robot_to_world, rotation_matrix
from .strokefont import STROKE_FONTS, glyph_paths, stroke_mask

__all__ = [
    "SYMBOLS",
    "LABEL_NONE",
    "LABEL_YELLOW",
    "LABEL_BLUE",
    "STROKE_FONTS",
    "CardDesign",
    "DEFAULT_DESIGN",
    "Landmark",
    "design_separation",
    "fb_distances_m",
    "cards_page_layout",
    "write_cards_pdf",
    "iter_card_pages",
    "A4_M",
    "PAPER_M",
    "PRINT_BLUE_RGB",
    "PRINT_YELLOW_RGB",
]

#: The paper's 36 landmark symbols: digits 0-9 and upper-case letters A-Z (Figure 3).
SYMBOLS = "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ"

#: Label raster values: not card, yellow background, blue glyph.
LABEL_NONE, LABEL_YELLOW, LABEL_BLUE = 0, 1, 2

#: Pitch (pixels per metre) of the fine raster behind the design's analytic numbers: 0.25 mm.
_FINE_PX_PER_M = 4000.0

GlyphMaskFn = Callable[[str, int, int], np.ndarray]


def _finite(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return v


def _check_symbol(symbol) -> str:
    if not isinstance(symbol, str) or len(symbol) != 1 or symbol not in SYMBOLS:
        raise ValueError(f"symbol must be one character of SYMBOLS = {SYMBOLS!r}, got {symbol!r}")
    return symbol


@dataclass(frozen=True)
class CardDesign:
    """A landmark card: a yellow rectangle with a blue glyph placed off its centre.

    All lengths are metres in the card frame (origin at the card's centre, x to
    the right, y up, as the camera sees the card).

    Parameters
    ----------
    width_m, height_m : float
        Card size. Users' cards of 0.15-0.30 m are supported; the card must
        fit inside the camera's 0.98 x 0.588 m field of view at any rotation
        to be seen whole, i.e. its diagonal should stay well below 0.588 m.
    glyph_box_m : (float, float)
        Width and height of the box the glyph is fitted into (keeping its
        aspect ratio, the glyph's ink touches the box on at least one side).
    glyph_centre_m : (float, float)
        Centre of the glyph box (and of the glyph's ink bounding box) in the
        card frame. Off the card centre by design (see module docstring).
    font : str
        A key of :data:`STROKE_FONTS`: the package's own single-stroke fonts
        (``ceilnav/data/stroke_font.json``, see :mod:`ceilnav.strokefont`).
    stroke_m : float
        Stroke width of the glyph: the glyph is the union of round-capped
        capsules of this width along the font's polylines.
    italic : bool
        Shear the glyph (x += 0.21 y, about 12 degrees).
    glyph_mask : callable, optional
        A user-supplied glyph renderer ``glyph_mask(symbol, height_px, width_px)``
        returning a boolean array of that shape (True = blue) that fills the
        glyph box; when given, ``font``, ``stroke_m`` and ``italic`` are ignored.
        It must be deterministic and hashable (a plain function is).
    symbols : str
        The symbols this design can render (a subset of :data:`SYMBOLS`).

    Raises
    ------
    ValueError
        If a length is not finite and positive, the glyph box does not lie
        inside the card, or the font is unknown.
    """

    width_m: float = 0.16
    height_m: float = 0.20
    glyph_box_m: tuple[float, float] = (0.097, 0.138)
    glyph_centre_m: tuple[float, float] = (-0.024, -0.024)
    font: str = "sans"
    stroke_m: float = 0.016
    italic: bool = False
    glyph_mask: GlyphMaskFn | None = field(default=None, compare=True)
    symbols: str = SYMBOLS

    def __post_init__(self) -> None:
        for name in ("width_m", "height_m", "stroke_m"):
            v = _finite(f"CardDesign.{name}", getattr(self, name))
            if v <= 0:
                raise ValueError(f"CardDesign.{name} must be > 0, got {v!r}")
            object.__setattr__(self, name, v)
        if not isinstance(self.italic, (bool, np.bool_)):
            raise ValueError(f"CardDesign.italic must be True or False, got {self.italic!r}")
        for name in ("glyph_box_m", "glyph_centre_m"):
            val = getattr(self, name)
            if not (isinstance(val, Sequence) and len(val) == 2):
                raise ValueError(f"CardDesign.{name} must be a pair of numbers, got {val!r}")
            object.__setattr__(
                self, name, tuple(_finite(f"CardDesign.{name}", x) for x in val)
            )
        bw, bh = self.glyph_box_m
        gx, gy = self.glyph_centre_m
        if bw <= 0 or bh <= 0:
            raise ValueError(f"CardDesign.glyph_box_m must be positive, got {self.glyph_box_m}")
        tol = 1e-9
        if (
            abs(gx) + bw / 2 > self.width_m / 2 + tol
            or abs(gy) + bh / 2 > self.height_m / 2 + tol
        ):
            raise ValueError(
                "CardDesign glyph box must lie inside the card: box "
                f"{self.glyph_box_m} at {self.glyph_centre_m} on a "
                f"{self.width_m} x {self.height_m} m card"
            )
        if self.glyph_mask is None and self.font not in STROKE_FONTS:
            raise ValueError(
                f"CardDesign.font must be one of {sorted(STROKE_FONTS)}, got {self.font!r}"
            )
        if self.glyph_mask is not None and not callable(self.glyph_mask):
            raise ValueError("CardDesign.glyph_mask must be callable(symbol, height_px, width_px)")
        if not isinstance(self.symbols, str) or not self.symbols or any(
            s not in SYMBOLS for s in self.symbols
        ):
            raise ValueError(f"CardDesign.symbols must be a non-empty subset of {SYMBOLS!r}")

    # -- geometry ------------------------------------------------------------------
    @property
    def size_m(self) -> tuple[float, float]:
        """Card (width, height) in metres."""
        return (self.width_m, self.height_m)

    @property
    def diagonal_m(self) -> float:
        """Card diagonal: the card is seen whole at any rotation if this fits the view."""
        return math.hypot(self.width_m, self.height_m)

    def corners_card(self) -> np.ndarray:
        """Card corners in the card frame, (4, 2), counter-clockwise from bottom-left."""
        w, h = self.width_m / 2, self.height_m / 2
        return np.array([[-w, -h], [w, -h], [w, h], [-w, h]])

    def check_symbol(self, symbol) -> str:
        """Return ``symbol`` if this design can render it, else raise ValueError."""
        _check_symbol(symbol)
        if symbol not in self.symbols:
            raise ValueError(
                f"symbol must be one of this design's {self.symbols!r}, got {symbol!r}"
            )
        return symbol

    # -- rendering -----------------------------------------------------------------
    def render_labels(
        self, symbol: str, px_per_m: float, rotation_rad: float = 0.0, pad_px: int = 0
    ) -> np.ndarray:
        """Label raster of one card: 0 = not card, 1 = yellow, 2 = blue glyph.

        Parameters
        ----------
        symbol : str
            One of the design's symbols.
        px_per_m : float
            Raster pitch (pixels per metre), e.g. ``1 / 1.225e-3`` for the camera.
        rotation_rad : float
            Counter-clockwise rotation of the card in the (map-view) raster.
        pad_px : int
            Margin of label-0 pixels around the (rotated) card.

        Returns
        -------
        numpy.ndarray of uint8, shape (rows, cols)
            Rows grow with -y, columns with x; the card centre is at the
            raster's geometric centre ``(cols/2, rows/2)`` (pixel edges).

        Raises
        ------
        ValueError
            For an unknown symbol or a non-positive or non-finite scale.
        """
        self.check_symbol(symbol)
        k = _positive("px_per_m", px_per_m)
        rot = _finite("rotation_rad", rotation_rad)
        pad = int(pad_px)
        if pad < 0:
            raise ValueError(f"pad_px must be >= 0, got {pad_px!r}")
        if rot == 0.0:
            return _centred_labels(self, symbol, k, pad)
        # Rotated: draw unrotated with a margin, then rotate with nearest neighbour.
        corners = self.corners_card() @ rotation_matrix(rot).T
        half = np.abs(corners).max(axis=0) * k
        cols = 2 * math.ceil(half[0]) + 2 * pad
        rows = 2 * math.ceil(half[1]) + 2 * pad
        src_c = math.ceil(self.width_m * k) + 4
        src_r = math.ceil(self.height_m * k) + 4
        src = _draw_labels(self, symbol, k, src_c, src_r, (src_c / 2, src_r / 2))
        m = _affine_card_to_raster(src_c, src_r, cols, rows, rot)
        return cv2.warpAffine(
            src, m, (cols, rows), flags=cv2.INTER_NEAREST, borderValue=LABEL_NONE
        )

    def render_coverage(
        self, symbol: str, px_per_m: float, supersample: int = 4, pad_px: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Antialiased coverage of one unrotated card.

        Parameters
        ----------
        symbol : str
            One of the design's symbols.
        px_per_m : float
            Raster pitch of the result (pixels per metre).
        supersample : int
            The label raster is drawn this many times finer, then area-averaged.
        pad_px : int
            Margin of uncovered pixels around the card.

        Returns
        -------
        card, blue : numpy.ndarray of float32, shape (rows, cols)
            Fraction of each pixel covered by the card and by the blue glyph
            (so yellow = card - blue), from a label raster ``supersample``
            times finer, area-averaged. Same raster convention as
            :meth:`render_labels` (card centre at the geometric centre).
        """
        self.check_symbol(symbol)
        k = _positive("px_per_m", px_per_m)
        ss = int(supersample)
        if ss < 1:
            raise ValueError(f"supersample must be an integer >= 1, got {supersample!r}")
        pad = int(pad_px)
        if pad < 0:
            raise ValueError(f"pad_px must be >= 0, got {pad_px!r}")
        cols = math.ceil(self.width_m * k) + 2 * pad
        rows = math.ceil(self.height_m * k) + 2 * pad
        if k * ss <= _FINE_PX_PER_M:
            # Resample the one fine raster that defines the design (and its
            # centres), so that what the camera sees has the design's F and B.
            return _resample_fine(self, symbol, k, cols, rows)
        lab = _draw_labels(
            self, symbol, k * ss, cols * ss, rows * ss, (cols * ss / 2, rows * ss / 2)
        )
        card = (lab != LABEL_NONE).astype(np.float32)
        blue = (lab == LABEL_BLUE).astype(np.float32)
        card = cv2.resize(card, (cols, rows), interpolation=cv2.INTER_AREA)
        blue = cv2.resize(blue, (cols, rows), interpolation=cv2.INTER_AREA)
        return card, blue

    def glyph_polylines(self, symbol: str) -> list[np.ndarray]:
        """Stroke centre lines of the glyph in the card frame (metres), each (N, 2).

        The glyph drawn by :meth:`render_labels` (and printed by
        :func:`write_cards_pdf`) is the union of round-capped capsules of width
        ``stroke_m`` along these polylines. Not available for a ``glyph_mask`` design.
        """
        self.check_symbol(symbol)
        if self.glyph_mask is not None:
            raise ValueError("a CardDesign with a glyph_mask has no stroke polylines")
        return [p.copy() for p in _glyph_card(self, symbol)]

    # -- analytic centres and features ----------------------------------------------
    def pixel_sets(self, symbol: str, px_per_m: float = _FINE_PX_PER_M):
        """Card-frame coordinates (metres) of the blue and yellow pixel centres.

        Returns
        -------
        blue, yellow : numpy.ndarray, shapes (N, 2) and (M, 2)
        """
        return _pixel_sets(self, self.check_symbol(symbol), _positive("px_per_m", px_per_m))

    def centres(self, symbol: str) -> tuple[np.ndarray, np.ndarray]:
        """Blue centre F and yellow centre B in the card frame (metres), from a 0.25 mm raster."""
        return _centres(self, self.check_symbol(symbol))

    def landmark_frame(self, symbol: str) -> tuple[np.ndarray, float]:
        """Origin (card frame, metres) and angle of F->B in the card frame (eqs. 6-7)."""
        f, b = self.centres(symbol)
        return (f + b) / 2.0, math.atan2(b[1] - f[1], b[0] - f[0])

    def fb_distance_m(self, symbol: str) -> float:
        """|F - B| in metres."""
        f, b = self.centres(symbol)
        return float(np.hypot(*(b - f)))

    def feature_points(self, symbol: str) -> np.ndarray:
        """Feature points F1, B1, F2, B2 of the design in the landmark frame, (4, 2), metres.

        Eqs. (6)-(8) applied to the card's fine raster. F1, B1 are the centres
        of the blue / yellow pixels with u > 0 (the paper's first and fourth
        quarters), F2, B2 those with u < 0.

        References
        ----------
        Shih & Ku (2016), eqs. (6)-(8).
        """
        return _design_features(self, self.check_symbol(symbol)).copy()


def _positive(name: str, value) -> float:
    v = _finite(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return v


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


@functools.lru_cache(maxsize=256)
def _centres(design: CardDesign, symbol: str):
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


def fb_distances_m(design: CardDesign, symbols: str | None = None) -> dict[str, float]:
    """|F - B| (metres) of each symbol, from the design's 0.25 mm raster.

    The same numbers as ``design_separation(design)["fb_m"]``, without the
    template comparison.

    Parameters
    ----------
    design : CardDesign
    symbols : str, optional
        Default: all the design's symbols.

    Returns
    -------
    dict of str to float
    """
    syms = design.symbols if symbols is None else symbols
    return {s: design.fb_distance_m(s) for s in syms}


def design_separation(design: CardDesign, symbols: str | None = None) -> dict:
    """Recognition margin of a design: nearest-neighbour 1-norm template distances.

    For every symbol the feature vector (F1, B1, F2, B2) of eqs. (6)-(8), in the
    landmark frame, is compared with every other symbol's by the paper's
    distance delta = sum of the 1-norms of the four point differences
    (section 4.2, Table 1).

    Returns
    -------
    dict
        ``min_fb_m`` (smallest |F - B|), ``fb_m`` (symbol -> |F - B|),
        ``nn`` (symbol -> (nearest symbol, distance in metres)) and
        ``min_nn_m`` (the smallest nearest-neighbour distance: the margin).

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(8) and Table 1.
    """
    syms = design.symbols if symbols is None else symbols
    feats = np.stack([design.feature_points(s).ravel() for s in syms])
    d = np.abs(feats[:, None, :] - feats[None, :, :]).sum(axis=2)
    np.fill_diagonal(d, np.inf)
    nn = {s: (syms[int(np.argmin(d[i]))], float(d[i].min())) for i, s in enumerate(syms)}
    fb = fb_distances_m(design, syms)
    return {
        "min_fb_m": min(fb.values()),
        "fb_m": fb,
        "nn": nn,
        "min_nn_m": min(v[1] for v in nn.values()),
    }


DEFAULT_DESIGN = CardDesign()


@dataclass(frozen=True)
class Landmark:
    """A landmark card on the ceiling.

    Parameters
    ----------
    symbol : str
        One of :data:`SYMBOLS`.
    x_m, y_m : float
        World position of the landmark frame's origin, the midpoint of F and
        B (eq. 6): a robot at (x_m, y_m) is "directly underneath" the landmark.
    phi_rad : float
        World angle of the vector F -> B, the paper's landmark orientation
        phi (Table 2(b)).
    design : CardDesign
        The card's design (the package's default by default).

    Raises
    ------
    ValueError
        For an unknown symbol or a non-finite number.
    """

    symbol: str
    x_m: float
    y_m: float
    phi_rad: float
    design: CardDesign = DEFAULT_DESIGN

    def __post_init__(self) -> None:
        if not isinstance(self.design, CardDesign):
            raise ValueError(f"Landmark.design must be a CardDesign, got {self.design!r}")
        self.design.check_symbol(self.symbol)
        for name in ("x_m", "y_m", "phi_rad"):
            object.__setattr__(self, name, _finite(f"Landmark.{name}", getattr(self, name)))

    @property
    def origin(self) -> np.ndarray:
        """World position (x_m, y_m) of the landmark frame origin, midpoint of F and B."""
        return np.array([self.x_m, self.y_m])

    @property
    def card_pose_world(self) -> np.ndarray:
        """World pose (x, y, psi) of the card frame (card centre, card x-axis)."""
        o_card, beta = self.design.landmark_frame(self.symbol)
        psi = self.phi_rad - beta
        centre = self.origin - rotation_matrix(psi) @ o_card
        return np.array([centre[0], centre[1], psi])

    def card_to_world(self, p_card) -> np.ndarray:
        """Map card-frame points (metres) to the world frame (eq. 1 with the card's pose)."""
        return robot_to_world(as_points(p_card, "p_card"), self.card_pose_world)

    def corners_world(self) -> np.ndarray:
        """World positions of the card's four corners, (4, 2)."""
        return self.card_to_world(self.design.corners_card())

    @property
    def F_world(self) -> np.ndarray:
        """World position of the blue centre F."""
        return self.card_to_world(self.design.centres(self.symbol)[0])

    @property
    def B_world(self) -> np.ndarray:
        """World position of the yellow centre B."""
        return self.card_to_world(self.design.centres(self.symbol)[1])


#: A4 paper, metres (portrait width, height).
A4_M = (0.210, 0.297)
#: Supported paper sizes, metres (portrait width, height).
PAPER_M = {"A4": A4_M, "A3": (0.297, 0.420)}
_INCH_M = 0.0254
#: Default printed colours (sRGB 0..1): a print-shop blue and yellow.
PRINT_BLUE_RGB = (0.0, 0.32, 0.78)
PRINT_YELLOW_RGB = (1.0, 0.86, 0.0)


def cards_page_layout(design: CardDesign = DEFAULT_DESIGN, paper: str = "A4",
                      margin_m: float = 0.008, label_m: float = 0.014,
                      gap_m: float = 0.006) -> dict:
    """Placement of cards on paper: the orientation giving the most cards per page.

    Parameters
    ----------
    design : CardDesign
        The card to place.
    paper : str
        ``"A4"`` (default) or ``"A3"`` (for cards larger than about 28 x 19 cm).
    margin_m : float
        Minimum distance from the paper edge (printers cannot print to the edge).
    label_m : float
        Height of the caption strip under each card.
    gap_m : float
        Minimum gap between neighbouring cards.

    Returns
    -------
    dict
        ``page_m`` (width, height of the page), ``cols``, ``rows``, ``per_page`` and
        ``origins_m``: the lower-left corners of the card slots on a page (metres
        from the page's lower-left corner), row by row from the top.

    Raises
    ------
    ValueError
        If the card with its caption does not fit on the paper, or the paper is unknown.
    """
    if paper not in PAPER_M:
        raise ValueError(f"paper must be one of {sorted(PAPER_M)}, got {paper!r}")
    size = PAPER_M[paper]
    w, h = design.width_m, design.height_m
    best = None
    for page in (size, size[::-1]):
        cols = int((page[0] - 2 * margin_m + gap_m) // (w + gap_m))
        rows = int((page[1] - 2 * margin_m + gap_m) // (h + label_m + gap_m))
        if cols >= 1 and rows >= 1 and (best is None or cols * rows > best[1] * best[2]):
            best = (page, cols, rows)
    if best is None:
        raise ValueError(
            f"a {w * 1000:.0f} x {h * 1000:.0f} mm card with its caption does not fit on "
            f"{paper} ({size[0] * 1000:.0f} x {size[1] * 1000:.0f} mm with "
            f"{margin_m * 1000:.0f} mm margins); try paper='A3'"
        )
    page, cols, rows = best
    gx = (page[0] - cols * w) / (cols + 1)
    gy = (page[1] - rows * (h + label_m)) / (rows + 1)
    origins = []
    for r in range(rows):
        top = page[1] - gy - r * (h + label_m + gy)
        for c in range(cols):
            origins.append((gx + c * (w + gx), top - h))
    return {"page_m": page, "cols": cols, "rows": rows, "per_page": cols * rows,
            "origins_m": origins}


def write_cards_pdf(
    path,
    design: CardDesign = DEFAULT_DESIGN,
    symbols: str = SYMBOLS,
    mirror: bool = True,
    dpi: float = 300.0,
    blue_rgb: tuple[float, float, float] = PRINT_BLUE_RGB,
    yellow_rgb: tuple[float, float, float] = PRINT_YELLOW_RGB,
    paper: str = "A4",
) -> Path:
    """Write landmark cards at true scale on A4 (or A3) pages, ready to print.

    Each card is drawn at its exact physical size (the axes holding it span
    exactly ``design.width_m x design.height_m`` of the page), with a thin grey
    cutting outline, its symbol, its size and a 50 mm scale bar under it to check
    the print. Print at 100 % ("actual size", no "fit to page"). The glyph is
    vector: the font's polylines (:meth:`CardDesign.glyph_polylines`) stroked at
    ``stroke_m`` with round caps and joins, the same shape the package's
    rasteriser draws (a ``glyph_mask`` design is embedded as a raster).

    Mirroring: the camera model of eq. (2) gives a *map view* of the ceiling
    (x_r right, y_r up, as if looking down through the ceiling from above),
    which is the mirror image of what a person standing under the ceiling
    sees. With ``mirror=True`` (default) the cards are therefore printed
    left-right mirrored, so that the robot's camera sees each card exactly as
    :meth:`CardDesign.render_labels` draws it (and as the package's own
    templates assume); the page says so. Stick the printed side facing down,
    any rotation. ``mirror=False`` prints the design as rendered (the camera
    then sees mirrored glyphs; build your own template table from frames).

    Parameters
    ----------
    path : str or pathlib.Path
        Output PDF file.
    design : CardDesign
        Card design.
    symbols : str
        Symbols to print, one card each, in this order.
    mirror : bool
        Print mirrored for the camera (see above).
    dpi : float
        Resolution of the card raster embedded in the PDF for a ``glyph_mask``
        design (>= 72); the package's fonts are written as vector strokes.
    blue_rgb, yellow_rgb : (float, float, float)
        Printed colours, sRGB in 0..1.
    paper : str
        ``"A4"`` (default) or ``"A3"``; see :func:`cards_page_layout`.

    Returns
    -------
    pathlib.Path
        The path written. Pages: ``ceil(len(symbols) / per_page)`` with
        ``per_page`` from :func:`cards_page_layout`.

    Raises
    ------
    ValueError
        For an unknown symbol, an empty ``symbols``, a bad dpi or colour, or a
        card that does not fit on the paper.
    """
    from matplotlib.backends.backend_pdf import PdfPages

    path = Path(path)
    pages = iter_card_pages(design, symbols, mirror, dpi, blue_rgb, yellow_rgb, paper)
    first = next(pages)  # validates the arguments before the file is created
    with PdfPages(path) as pdf:
        pdf.savefig(first)
        for fig in pages:
            pdf.savefig(fig)
    return path


def iter_card_pages(
    design: CardDesign = DEFAULT_DESIGN,
    symbols: str = SYMBOLS,
    mirror: bool = True,
    dpi: float = 300.0,
    blue_rgb: tuple[float, float, float] = PRINT_BLUE_RGB,
    yellow_rgb: tuple[float, float, float] = PRINT_YELLOW_RGB,
    paper: str = "A4",
):
    """Yield the pages of :func:`write_cards_pdf` as matplotlib Figures (same arguments).

    Each Figure is exactly the paper size (A4 by default) in inches; each
    card's axes spans exactly the card's size on the page, with data limits
    equal to the card frame in metres. matplotlib is imported here only.
    """
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle as MplRectangle

    if not isinstance(symbols, str) or not symbols:
        raise ValueError(f"symbols must be a non-empty string of SYMBOLS, got {symbols!r}")
    for sym in symbols:
        design.check_symbol(sym)
    dpi = _positive("dpi", dpi)
    if dpi < 72:
        raise ValueError(f"dpi must be >= 72, got {dpi!r}")
    colours = []
    for name, rgb in (("blue_rgb", blue_rgb), ("yellow_rgb", yellow_rgb)):
        if not (isinstance(rgb, Sequence) and len(rgb) == 3) or any(
            not (0.0 <= _finite(name, v) <= 1.0) for v in rgb
        ):
            raise ValueError(f"{name} must be an (r, g, b) triple in 0..1, got {rgb!r}")
        colours.append(np.asarray(rgb, dtype=float))
    lut = np.rint(np.array([[1.0, 1.0, 1.0], colours[1], colours[0]]) * 255).astype(np.uint8)
    layout = cards_page_layout(design, paper)
    page_w, page_h = layout["page_m"]
    w, h = design.width_m, design.height_m
    px_per_m = dpi / _INCH_M
    stroke_pt = design.stroke_m / _INCH_M * 72.0
    per_page = layout["per_page"]
    note = (
        "MIRRORED on purpose: the robot camera (eq. 2, map view) sees it un-mirrored. "
        if mirror
        else "Not mirrored: the robot camera will see the glyphs mirrored. "
    ) + "Print at 100 % (actual size). Stick printed side down."
    for first in range(0, len(symbols), per_page):
        fig = Figure(figsize=(page_w / _INCH_M, page_h / _INCH_M))
        fig.text(0.5, 1 - 0.004 / page_h, note, ha="center", va="top", fontsize=6.5,
                 color="0.3")
        for slot, sym in enumerate(symbols[first : first + per_page]):
            x0, y0 = layout["origins_m"][slot]
            ax = fig.add_axes((x0 / page_w, y0 / page_h, w / page_w, h / page_h))
            if design.glyph_mask is None:
                # vector: the yellow card and the font's polylines stroked with round
                # caps and joins at the design's stroke width (PDF "1 J 1 j")
                ax.add_patch(MplRectangle((-w / 2, -h / 2), w, h, facecolor=colours[1],
                                          edgecolor="none", linewidth=0))
                for line in design.glyph_polylines(sym):
                    x = -line[:, 0] if mirror else line[:, 0]
                    y = line[:, 1]
                    if len(line) == 1:  # a dot: a zero-length stroke with round caps
                        x, y = np.repeat(x, 2), np.repeat(y, 2)
                    ax.plot(x, y, color=colours[0], linewidth=stroke_pt,
                            solid_capstyle="round", solid_joinstyle="round")
            else:
                lab = design.render_labels(sym, px_per_m)
                if mirror:
                    lab = lab[:, ::-1]
                ax.imshow(lut[lab], extent=(-w / 2, w / 2, -h / 2, h / 2),
                          interpolation="none", aspect="auto")
            ax.set_xlim(-w / 2, w / 2)
            ax.set_ylim(-h / 2, h / 2)
            ax.set_axis_off()
            ax.set_label(f"card {sym}")
            fig.patches.append(MplRectangle(
                (x0 / page_w, y0 / page_h), w / page_w, h / page_h,
                transform=fig.transFigure, fill=False, edgecolor="0.6", linewidth=0.3,
            ))
            # caption and a 50 mm scale bar under the card
            yb = (y0 - 0.004) / page_h
            fig.patches.append(MplRectangle(
                (x0 / page_w, yb), 0.05 / page_w, 0.0012 / page_h,
                transform=fig.transFigure, color="black", linewidth=0,
            ))
            fig.text((x0 + 0.053) / page_w, yb, "50 mm", fontsize=6, va="bottom")
            fig.text(
                (x0 + w) / page_w, yb,
                f"ceilnav landmark '{sym}'   card {w * 1000:.1f} x {h * 1000:.1f} mm"
                + ("   (mirrored)" if mirror else ""),
                ha="right", va="bottom", fontsize=6,
            )
        yield fig
