"""The landmark card design (:class:`CardDesign`), its separation numbers, and :class:`Landmark`.

See :mod:`ceilnav.landmarks` for the design's rationale and recorded numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

from .. import validate
from ..frames import as_points, robot_to_world, rotation_matrix
from ..strokefont import STROKE_FONTS
from ._raster import (
    _FINE_PX_PER_M,
    LABEL_BLUE,
    LABEL_NONE,
    SYMBOLS,
    GlyphMaskFn,
    _affine_card_to_raster,
    _centred_labels,
    _centres,
    _check_symbol,
    _design_features,
    _draw_labels,
    _glyph_card,
    _pixel_sets,
    _resample_fine,
)

__all__ = ["CardDesign", "DEFAULT_DESIGN", "Landmark", "design_separation", "fb_distances_m"]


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
            object.__setattr__(self, name,
                               validate.positive(f"CardDesign.{name}", getattr(self, name)))
        if not isinstance(self.italic, (bool, np.bool_)):
            raise ValueError(f"CardDesign.italic must be True or False, got {self.italic!r}")
        for name in ("glyph_box_m", "glyph_centre_m"):
            val = getattr(self, name)
            if not (isinstance(val, Sequence) and len(val) == 2):
                raise ValueError(f"CardDesign.{name} must be a pair of numbers, got {val!r}")
            object.__setattr__(
                self, name, tuple(validate.finite(f"CardDesign.{name}", x) for x in val)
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
        k = validate.positive("px_per_m", px_per_m)
        rot = validate.finite("rotation_rad", rotation_rad)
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
        k = validate.positive("px_per_m", px_per_m)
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
        return _pixel_sets(self, self.check_symbol(symbol), validate.positive("px_per_m", px_per_m))

    def centres(self, symbol: str) -> tuple[np.ndarray, np.ndarray]:
        """Blue centre F and yellow centre B in the card frame (metres), from a 0.25 mm raster."""
        return _centres(self, self.check_symbol(symbol))

    def landmark_frame(self, symbol: str) -> tuple[np.ndarray, float]:
        """Origin (card frame, metres) and angle of F->B in the card frame (eqs. 6-7).

        References
        ----------
        Shih & Ku (2016), eqs. (6) (the midpoint of F and B) and (7) (the angle of F->B).
        """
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
            object.__setattr__(self, name, validate.finite(f"Landmark.{name}", getattr(self, name)))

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
        """Map card-frame points (metres) to the world frame (eq. 1 with the card's pose).

        References
        ----------
        Shih & Ku (2016), eq. (1).
        """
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

