"""Landmark cards on paper: page layout and the true-scale PDF (:func:`write_cards_pdf`).

matplotlib is imported inside the functions that draw, never at import time.
"""

from __future__ import annotations

import contextlib
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import fileio, validate
from ._raster import SYMBOLS
from .design import DEFAULT_DESIGN, CardDesign

__all__ = [
    "A4_M", "PAPER_M", "PRINT_BLUE_RGB", "PRINT_YELLOW_RGB", "PRINT_MARK_RGB",
    "cards_page_layout", "write_cards_pdf", "iter_card_pages", "fb_arrow_card",
    "PHI_HOW_TO",
]


#: A4 paper, metres (portrait width, height).
A4_M = (0.210, 0.297)
#: Supported paper sizes, metres (portrait width, height).
PAPER_M = {"A4": A4_M, "A3": (0.297, 0.420), "letter": (0.2159, 0.2794)}
_INCH_M = 0.0254
#: Default printed colours (sRGB 0..1): a print-shop blue and yellow.
PRINT_BLUE_RGB = (0.0, 0.32, 0.78)
PRINT_YELLOW_RGB = (1.0, 0.86, 0.0)
#: Colour of the F, B and F->B arrow marks printed on each card (thin, dark grey).
PRINT_MARK_RGB = (0.15, 0.15, 0.15)
#: Width of the printed mark lines (m): 0.2 mm, a sixth of a camera pixel (1.225 mm).
_MARK_LINE_M = 0.0002
#: How to read a card's ``phi_deg`` off the printed arrow (printed on every page).
PHI_HOW_TO = (
    "Arrow = F->B (F: blue centre, B: yellow centre). A card's phi_deg is the arrow's "
    "direction on the map: the angle from the map's +x axis to the arrow, counter-clockwise "
    "seen from above (clockwise seen from below), e.g. plumb the arrow's tail and head "
    "down to the floor and take atan2(dy, dx) of their map coordinates."
)


@contextlib.contextmanager
def _print_rc():
    """Use matplotlib's default rc to draw and save the pages, whatever is set globally.

    A global ``savefig.bbox = "tight"`` (as :func:`ceilnav.plotting.set_style`
    sets) would crop the page and break the true scale; this context ignores it.
    """
    import matplotlib as mpl
    import matplotlib.style

    with mpl.rc_context():
        matplotlib.style.use("default")
        yield


def fb_arrow_card(design: CardDesign, symbol: str, inset_m: float = 0.005):
    """The printed F->B arrow of a card, in the (unmirrored) card frame, metres.

    The arrow lies on the line through F and B (the landmark frame's u axis,
    eqs. 6-7) and spans the card from edge to edge, ``inset_m`` inside it, its
    head on B's side: the longest line along F->B the card can carry, so that
    its direction (the card's ``phi`` once stuck up) can be measured well.

    Returns
    -------
    tail, head, F, B : numpy.ndarray, each (2,)

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(7): the landmark frame's origin and u axis.
    """
    f, b = design.centres(symbol)
    d = (b - f) / np.hypot(*(b - f))
    o = (f + b) / 2.0
    half = np.array([design.width_m, design.height_m]) / 2.0

    def exit_t(direction):
        ts = [(math.copysign(half[i], direction[i]) - o[i]) / direction[i]
              for i in range(2) if abs(direction[i]) > 1e-12]
        return min(ts)

    head = o + (exit_t(d) - inset_m) * d
    tail = o - (exit_t(-d) - inset_m) * d
    return tail, head, np.array(f), np.array(b)


def cards_page_layout(design: CardDesign = DEFAULT_DESIGN, paper: str = "A4",
                      margin_m: float = 0.008, label_m: float = 0.014,
                      gap_m: float = 0.006) -> dict:
    """Placement of cards on paper: the orientation giving the most cards per page.

    Parameters
    ----------
    design : CardDesign
        The card to place.
    paper : str
        A key of :data:`PAPER_M`: ``"A4"`` (default), ``"letter"`` or ``"A3"``
        (for cards larger than about 28 x 19 cm).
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
    marks: bool = True,
) -> Path:
    """Write landmark cards at true scale on A4, letter (or A3) pages, ready to print.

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

    Marks (``marks=True``): each card carries F (blue centre) and B (yellow
    centre) as small rings and an arrow along F->B from edge to edge
    (:func:`fb_arrow_card`), thin dark-grey lines 0.2 mm wide, far below the
    camera's 1.225 mm pixel. The arrow is drawn where the printed F and B are,
    so on the ceiling it points from the card's real blue centre to its real
    yellow centre, mirrored print or not: the card's ``phi_deg`` is the
    arrow's direction on the map (:data:`PHI_HOW_TO`, printed on every page).

    The pages are drawn and saved with matplotlib's default rc, whatever was
    set globally (a global ``savefig.bbox = "tight"`` would crop the page).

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
        A key of :data:`PAPER_M`: ``"A4"`` (default), ``"letter"`` or ``"A3"``;
        see :func:`cards_page_layout`.
    marks : bool
        Print F, B and the F->B arrow on each card (see above).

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
    ceilnav.fileio.InputFileError
        If the PDF cannot be written (a :class:`ValueError` too). The PDF is written
        whole or not at all: an interrupted run (Ctrl-C) leaves an earlier ``path``
        as it was (:func:`ceilnav.fileio.atomic_path`).
    """
    from matplotlib.backends.backend_pdf import PdfPages

    path = Path(path)
    pages = iter_card_pages(design, symbols, mirror, dpi, blue_rgb, yellow_rgb, paper, marks)
    first = next(pages)  # validates the arguments before the file is created
    # whole or not at all: an interrupted run leaves an earlier PDF as it was
    with fileio.atomic_path(path) as tmp, _print_rc(), PdfPages(tmp) as pdf:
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
    marks: bool = True,
):
    """Yield the pages of :func:`write_cards_pdf` as matplotlib Figures (same arguments).

    Each Figure is exactly the paper size (A4 by default) in inches; each
    card's axes spans exactly the card's size on the page, with data limits
    equal to the card frame in metres (x mirrored on the page when ``mirror``).
    The F->B arrow is the axes' patch labelled ``"F->B arrow"``. The figures
    are built with matplotlib's default rc; matplotlib is imported here only.
    """
    if not isinstance(symbols, str) or not symbols:
        raise ValueError(f"symbols must be a non-empty string of SYMBOLS, got {symbols!r}")
    for sym in symbols:
        design.check_symbol(sym)
    dpi = validate.in_range("dpi", dpi, 72.0)
    colours = []
    for name, rgb in (("blue_rgb", blue_rgb), ("yellow_rgb", yellow_rgb)):
        if not (isinstance(rgb, Sequence) and len(rgb) == 3) or any(
            not (0.0 <= validate.finite(name, v) <= 1.0) for v in rgb
        ):
            raise ValueError(f"{name} must be an (r, g, b) triple in 0..1, got {rgb!r}")
        colours.append(np.asarray(rgb, dtype=float))
    layout = cards_page_layout(design, paper)
    per_page = layout["per_page"]
    for first in range(0, len(symbols), per_page):
        with _print_rc():
            fig = _card_page(design, symbols[first : first + per_page], layout, mirror, dpi,
                             colours, bool(marks))
        yield fig


def _card_page(design, symbols, layout, mirror, dpi, colours, marks):
    """One page of cards (see :func:`iter_card_pages`)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, FancyArrow
    from matplotlib.patches import Rectangle as MplRectangle

    lut = np.rint(np.array([[1.0, 1.0, 1.0], colours[1], colours[0]]) * 255).astype(np.uint8)
    page_w, page_h = layout["page_m"]
    w, h = design.width_m, design.height_m
    px_per_m = dpi / _INCH_M
    stroke_pt = design.stroke_m / _INCH_M * 72.0
    mark_pt = _MARK_LINE_M / _INCH_M * 72.0
    sx = -1.0 if mirror else 1.0
    note = (
        "MIRRORED on purpose: the robot camera (eq. 2, map view) sees it un-mirrored. "
        if mirror
        else "Not mirrored: the robot camera will see the glyphs mirrored. "
    ) + "Print at 100 % (actual size). Stick printed side down."
    fig = Figure(figsize=(page_w / _INCH_M, page_h / _INCH_M))
    fig.text(0.5, 1 - 0.003 / page_h, note, ha="center", va="top", fontsize=6.5, color="0.3")
    if marks:
        fig.text(0.5, 1 - 0.0065 / page_h, textwrap.fill(PHI_HOW_TO, 130), ha="center",
                 va="top", fontsize=5.5, color="0.3", linespacing=1.1)
    for slot, sym in enumerate(symbols):
        x0, y0 = layout["origins_m"][slot]
        ax = fig.add_axes((x0 / page_w, y0 / page_h, w / page_w, h / page_h))
        if design.glyph_mask is None:
            # vector: the yellow card and the font's polylines stroked with round
            # caps and joins at the design's stroke width (PDF "1 J 1 j")
            ax.add_patch(MplRectangle((-w / 2, -h / 2), w, h, facecolor=colours[1],
                                      edgecolor="none", linewidth=0))
            for line in design.glyph_polylines(sym):
                x, y = sx * line[:, 0], line[:, 1]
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
        if marks:
            _draw_marks(ax, design, sym, sx, mark_pt, Circle, FancyArrow)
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
    return fig


def _draw_marks(ax, design, sym, sx, mark_pt, Circle, FancyArrow):
    """F and B rings with their letters, and the edge-to-edge F->B arrow, on one card."""
    tail, head, f, b = (p * np.array([sx, 1.0]) for p in fb_arrow_card(design, sym))
    d = head - tail
    ax.add_patch(FancyArrow(
        tail[0], tail[1], d[0], d[1], width=_MARK_LINE_M, head_width=0.004,
        head_length=0.006, length_includes_head=True, color=PRINT_MARK_RGB, linewidth=0,
        label="F->B arrow", zorder=3,  # over the glyph's strokes (lines, zorder 2)
    ))
    from matplotlib import patheffects

    halo = [patheffects.withStroke(linewidth=3 * mark_pt, foreground="white")]  # seen on blue
    u = d / np.hypot(*d)
    n = np.array([-u[1], u[0]])  # the letters sit beside the line, not on it
    for name, p in (("F", f), ("B", b)):
        ax.add_patch(Circle(tuple(p), 0.003, fill=False, edgecolor=PRINT_MARK_RGB,
                            linewidth=mark_pt, label=f"{name} mark", path_effects=halo, zorder=3))
        q = p + 0.007 * n
        ax.text(q[0], q[1], name, fontsize=8, color=PRINT_MARK_RGB, ha="center",
                va="center", path_effects=halo, zorder=3)
