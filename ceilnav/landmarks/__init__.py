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

from typing import TYPE_CHECKING

from ..strokefont import STROKE_FONTS
from ._raster import (
    CENTRES_PATH,
    LABEL_BLUE,
    LABEL_NONE,
    LABEL_YELLOW,
    SYMBOLS,
    design_digest,
    raster_centres,
    shipped_centres,
)
from .design import DEFAULT_DESIGN, CardDesign, Landmark, design_separation, fb_distances_m

if TYPE_CHECKING:
    from .printing import (
        A4_M,
        PAPER_M,
        PHI_HOW_TO,
        PRINT_BLUE_RGB,
        PRINT_MARK_RGB,
        PRINT_YELLOW_RGB,
        cards_page_layout,
        fb_arrow_card,
        iter_card_pages,
        write_cards_pdf,
    )

#: Names of :mod:`.printing` (the printable cards), imported on first use: a mission
#: never prints, and ``python -m ceilnav mission`` should not compile the PDF writer.
_PRINTING = ("A4_M", "PAPER_M", "PHI_HOW_TO", "PRINT_BLUE_RGB", "PRINT_MARK_RGB",
             "PRINT_YELLOW_RGB", "cards_page_layout", "fb_arrow_card", "iter_card_pages",
             "write_cards_pdf")


def __getattr__(name: str):
    if name in _PRINTING:
        from . import printing

        value = globals()[name] = getattr(printing, name)
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PRINTING))

__all__ = [
    "SYMBOLS",
    "CENTRES_PATH",
    "design_digest",
    "raster_centres",
    "shipped_centres",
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
    "PRINT_MARK_RGB",
    "PHI_HOW_TO",
    "fb_arrow_card",
]
