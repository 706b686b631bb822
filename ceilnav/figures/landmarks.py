"""Figures of chapter 2: the landmark cards, F != B, the vision pipeline, the feature points."""

from __future__ import annotations

from dataclasses import replace

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Polygon

from ..experiments import demo_frame, pose_invariance
from ..frames import pixel_to_robot, robot_to_world, rotation_matrix
from ..landmarks import (
    DEFAULT_DESIGN,
    LABEL_BLUE,
    LABEL_YELLOW,
    SYMBOLS,
    CardDesign,
    fb_distances_m,
)
from ..plotting import get_ax
from ..robot import RobotParams
from ..vision import blob_verdicts, observe, stages
from . import register

__all__ = [
    "CENTRED_DESIGN",
    "FEATURE_STYLE",
    "card_rgb",
    "plot_card",
    "plot_feature_grid",
    "plot_fb_separation",
    "plot_stages",
    "plot_invariance",
]

#: A naive design for comparison: the same glyphs centred on a square card of the same area.
CENTRED_DESIGN = replace(
    DEFAULT_DESIGN,
    width_m=float(np.sqrt(DEFAULT_DESIGN.width_m * DEFAULT_DESIGN.height_m)),
    height_m=float(np.sqrt(DEFAULT_DESIGN.width_m * DEFAULT_DESIGN.height_m)),
    glyph_centre_m=(0.0, 0.0),
)

#: Marker style of the points drawn on a card: F and B filled, F1 a small open circle (as in
#: the paper's Figure 4), B1 a triangle, F2 a square, B2 a diamond.
FEATURE_STYLE = {
    "F": {"marker": "o", "color": "navy", "ms": 6},
    "B": {"marker": "o", "color": "darkorange", "ms": 6},
    "F1": {"marker": "o", "mfc": "none", "color": "red", "ms": 5, "mew": 1.4},
    "B1": {"marker": "^", "color": "red", "ms": 5},
    "F2": {"marker": "s", "mfc": "none", "color": "green", "ms": 5, "mew": 1.4},
    "B2": {"marker": "D", "color": "green", "ms": 4},
}

_RGB = np.array([[1.0, 1.0, 1.0], [0.98, 0.84, 0.18], [0.14, 0.33, 0.76]])


def card_rgb(design: CardDesign, symbol: str, px_per_m: float = 1500.0) -> np.ndarray:
    """RGB image (float, 0-1) of one card as the camera sees it (map view), white outside."""
    lab = design.render_labels(symbol, px_per_m)
    assert LABEL_YELLOW == 1 and LABEL_BLUE == 2  # the rows of the colour table
    return _RGB[lab]


def _landmark_to_card(design: CardDesign, symbol: str, uv) -> np.ndarray:
    """Landmark-frame points (u, v) in the card frame: the inverse of eqs. (6)-(7)."""
    origin, beta = design.landmark_frame(symbol)
    return np.asarray(uv, float) @ rotation_matrix(beta).T + origin


def plot_card(design: CardDesign, symbol: str, ax=None, features: bool = True,
              px_per_m: float = 1500.0, title: bool = True):
    """Draw one card in its card frame (metres) with F, B, the u-axis and F1, B1, F2, B2.

    Parameters
    ----------
    design : CardDesign
    symbol : str
    ax : matplotlib Axes, optional
    features : bool
        Draw F, B, the landmark frame's u-axis (dashed, F -> B) and its bisector
        (dotted) and the four feature points of eqs. (6)-(8).
    px_per_m : float
        Raster pitch of the drawn card.
    title : bool
        Put the symbol above the card.

    Returns
    -------
    matplotlib Axes
    """
    ax = get_ax(ax)
    w, h = design.width_m, design.height_m
    ax.imshow(card_rgb(design, symbol, px_per_m), extent=(-w / 2, w / 2, -h / 2, h / 2),
              interpolation="antialiased")
    if features:
        f, b = design.centres(symbol)
        origin, beta = design.landmark_frame(symbol)
        d = np.array([np.cos(beta), np.sin(beta)])
        n = np.array([-d[1], d[0]])
        span = 0.6 * max(w, h)
        ax.plot(*np.stack([origin - span * d, origin + span * d]).T, "--", color="0.25", lw=0.7)
        ax.plot(*np.stack([origin - span * n, origin + span * n]).T, ":", color="0.25", lw=0.7)
        pts = _landmark_to_card(design, symbol, design.feature_points(symbol))
        for name, p in (("F", f), ("B", b), *zip(("F1", "B1", "F2", "B2"), pts, strict=True)):
            ax.plot(*p, ls="none", **FEATURE_STYLE[name])
    ax.set_xlim(-w / 2 - 0.01, w / 2 + 0.01)
    ax.set_ylim(-h / 2 - 0.01, h / 2 + 0.01)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.set_aspect("equal")
    ax.grid(False)
    for spine in ax.spines.values():
        spine.set_visible(False)
    if title:
        ax.set_title(symbol, fontsize=10, pad=2)
    return ax


def plot_feature_grid(design: CardDesign = DEFAULT_DESIGN, symbols: str = SYMBOLS, fig=None):
    """The paper's Figure 4: every card with F, B, F1 (small circle), B1, F2, B2, 6 per row."""
    cols = 6
    rows = int(np.ceil(len(symbols) / cols))
    if fig is None:
        fig = plt.figure(figsize=(9.0, 1.75 * rows * design.height_m / design.width_m * 0.75))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.ravel()[len(symbols):]:
        ax.set_axis_off()
    for ax, sym in zip(axes.ravel(), symbols, strict=False):
        plot_card(design, sym, ax)
    handles = [plt.Line2D([], [], ls="none", label=k, **v) for k, v in FEATURE_STYLE.items()]
    fig.legend(handles=handles, loc="lower center", ncol=6, bbox_to_anchor=(0.5, 0.0))
    fig.subplots_adjust(left=0.02, right=0.98, top=0.96, bottom=0.05, wspace=0.05, hspace=0.2)
    return fig


def plot_fb_separation(designs=None, symbols: str = SYMBOLS, ax=None,
                       params: RobotParams | None = None):
    """|F - B| of every symbol for several designs, with one camera pixel marked.

    Parameters
    ----------
    designs : dict of str to CardDesign, optional
        Label -> design; default: the package's design and :data:`CENTRED_DESIGN`.
    symbols : str
    ax : matplotlib Axes, optional
    params : RobotParams, optional
        For the camera pixel line (1.225 mm).

    The bars are :func:`ceilnav.landmarks.fb_distances_m` (the design's 0.25 mm
    raster), the numbers ``design_separation`` and the README quote.

    Returns
    -------
    matplotlib Axes
    """
    ax = get_ax(ax)
    params = params or RobotParams()
    designs = designs or {"ceilnav card (glyph off centre)": DEFAULT_DESIGN,
                          "glyph centred on a square card": CENTRED_DESIGN}
    x = np.arange(len(symbols))
    width = 0.8 / len(designs)
    top = 0.0
    for i, (label, design) in enumerate(designs.items()):
        dist = fb_distances_m(design, symbols)
        fb = 1000.0 * np.array([dist[s] for s in symbols])
        top = max(top, float(fb.max()))
        ax.bar(x + (i - (len(designs) - 1) / 2) * width, fb, width,
               label=f"{label}: min {fb.min():.1f} mm")
    # the pixel line is explained in the legend, not by a label over the bars
    ax.axhline(params.metres_per_pixel * 1000, color="k", lw=0.8, ls="--",
               label=f"one camera pixel ({params.metres_per_pixel * 1000:.3f} mm)")
    ax.set_xticks(x, list(symbols))
    ax.set_xlim(-0.7, len(symbols) - 0.3)
    ax.set_ylim(0, 1.45 * top)  # headroom: the legend sits above the bars
    ax.set_ylabel("|F - B| [mm]")
    ax.set_title("separation of the blue and yellow centres, every symbol")
    ax.legend(loc="upper left", ncol=2, fontsize=9)
    return ax


_STAGE_TITLES = {
    "input": "input (Bayer, noise, uneven light)",
    "hsv": "colour space: HSV (1/4 scale)",
    "equalised": "histogram equalisation (in box)",
    "blue": "colour detection: blue",
    "yellow": "colour detection: yellow",
    "filtered": "filtering: card mask",
    "blobs": "blob analysis (red: rejected)",
    "weights_blue": "soft blue weights",
    "weights_yellow": "soft yellow weights",
    "tracking": "F, B, u-axis, F1 B1 F2 B2",
}


#: Stages drawn large (a second row at twice the size): their boxes and points need it.
_LARGE_STAGES = ("blobs", "tracking")


def _stage_legend(ax, name: str) -> None:
    """Explain the colours :func:`ceilnav.vision.stages` draws into a large panel."""
    line = plt.Line2D
    if name == "blobs":
        handles = [line([], [], color="tab:green", lw=2, label="card candidate"),
                   line([], [], color="darkorange", lw=2, label="candidate, card incomplete"),
                   line([], [], color="red", lw=2, label="rejected blob (reason above it)")]
    else:
        handles = [line([], [], ls="none", marker="o", color="blue", label="F (blue centre)"),
                   line([], [], ls="none", marker="o", color="gold", mec="0.3",
                        label="B (yellow centre)"),
                   line([], [], color="red", lw=2, label="u-axis F -> B"),
                   line([], [], ls="none", marker="o", mfc="none", mec="blue", ms=8, mew=2,
                        label="F1 (ring)"),
                   line([], [], ls="none", marker="o", color="blue", ms=4, label="F2"),
                   line([], [], ls="none", marker="o", color="orange", ms=4, label="B1, B2")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3,
              fontsize=9, handlelength=1.6, columnspacing=1.2)


def _label_f_b(ax, observations) -> None:
    """Write "F" and "B" beside each observed card's centres, pushed apart along F - B."""
    for o in observations:
        f, b = np.asarray(o.F_px, float), np.asarray(o.B_px, float)
        d = (f - b) / max(float(np.hypot(*(f - b))), 1e-9)
        for text, p, sign in (("F", f, 1.0), ("B", b, -1.0)):
            off = 16.0 * sign * d
            ax.annotate(text, p, xytext=(off[0], -off[1]), textcoords="offset points",
                        ha="center", va="center", fontsize=11, fontweight="bold",
                        color="navy" if text == "F" else "black",
                        bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 0.6})


def _caption_rejections(ax, verdicts) -> None:
    """Write each rejected blob's reason above its box, at a size that can be read."""
    for v in verdicts:
        if not v.rejected:
            continue
        c0, r0, _, _ = v.box_px
        ax.annotate(v.verdict, (c0, r0), xytext=(0, 3), textcoords="offset points",
                    ha="left", va="bottom", fontsize=9, color="red", fontweight="bold",
                    bbox={"fc": "white", "ec": "none", "alpha": 0.75, "pad": 0.5},
                    annotation_clip=False)


def plot_stages(stage_images: dict, fig=None, observations=None, verdicts=None):
    """The pipeline stages of :func:`ceilnav.vision.stages` (Figure 8).

    The early stages are small panels in rows of four; blob analysis and tracking
    (where the boxes, the rejection reasons and the points are) are a row of two
    panels at twice the size, each with a legend of its colours.

    Parameters
    ----------
    stage_images : dict of str to numpy.ndarray
    fig : matplotlib Figure, optional
    observations : sequence of ceilnav.vision.Observation, optional
        The cards seen in the frame (:func:`ceilnav.vision.observe`); their F and B
        are then labelled on the tracking panel.
    verdicts : sequence of ceilnav.vision.BlobVerdict, optional
        Blob analysis's verdicts (:func:`ceilnav.vision.blob_verdicts`); the
        rejection reasons are then written on the blob panel (pass
        ``stages(frame, captions=False)`` so they are not drawn twice).

    Returns
    -------
    matplotlib Figure
    """
    names = [n for n in _STAGE_TITLES if n in stage_images] + [
        n for n in stage_images if n not in _STAGE_TITLES
    ]
    large = [n for n in names if n in _LARGE_STAGES]
    small = [n for n in names if n not in _LARGE_STAGES]
    cols = 4
    rows = int(np.ceil(len(small) / cols))
    if fig is None:
        fig = plt.figure(figsize=(13.0, 2.05 * rows + (4.9 if large else 0.0)))
    grid = fig.add_gridspec(rows + (2 if large else 0), 2 * cols,
                            height_ratios=[1.0] * rows + [1.0, 1.0] * bool(large))
    axes = {n: fig.add_subplot(grid[k // cols, 2 * (k % cols):2 * (k % cols) + 2])
            for k, n in enumerate(small)}
    for k, n in enumerate(large[:2]):
        axes[n] = fig.add_subplot(grid[rows:rows + 2, cols * k:cols * (k + 1)])
    for name, ax in axes.items():
        ax.set_axis_off()
        img = np.asarray(stage_images[name])
        if img.ndim == 3:
            ax.imshow(img[..., ::-1])
        else:
            ax.imshow(img, cmap="gray", vmin=0, vmax=255)
        ax.set_title(_STAGE_TITLES.get(name, name), fontsize=11 if name in large else 9)
        if name in large:
            _stage_legend(ax, name)
    if observations is not None and "tracking" in axes:
        _label_f_b(axes["tracking"], observations)
    if verdicts is not None and "blobs" in axes:
        _caption_rejections(axes["blobs"], verdicts)
    fig.subplots_adjust(left=0.01, right=0.99, top=0.96, bottom=0.06, wspace=0.08, hspace=0.3)
    return fig


def plot_invariance(result, axes=None, params: RobotParams | None = None):
    """One card from several robot poses: the views (left) and the feature points (right).

    Parameters
    ----------
    result : ceilnav.experiments.InvarianceResult
    axes : pair of matplotlib Axes, optional
    params : RobotParams, optional

    Returns
    -------
    pair of matplotlib Axes
    """
    params = params or RobotParams()
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11.0, 4.8), gridspec_kw={"width_ratios": [1.2, 1]})
    ax0, ax1 = axes
    w, h = params.image_width_px, params.image_height_px
    corners_px = np.array([[0, 0], [w, 0], [w, h], [0, h]], float) - 0.5
    corners_robot = pixel_to_robot(corners_px, params)  # the image's outer edges, eq. (2)
    cmap = plt.get_cmap("viridis")
    n = len(result.poses_world)
    for k, pose in enumerate(result.poses_world):
        colour = cmap(k / max(n - 1, 1))
        poly = robot_to_world(corners_robot, pose)
        ax0.add_patch(Polygon(poly, closed=True, fill=False, ec=colour, lw=1))
        ax0.plot(*pose[:2], "o", color=colour, ms=4)
    lm = result.landmark
    ax0.add_patch(Polygon(lm.corners_world(), closed=True, fc=(0.98, 0.84, 0.18), ec="k"))
    ax0.set_aspect("equal")
    ax0.autoscale_view()
    ax0.set_xlabel("$x_w$ [m]")
    ax0.set_ylabel("$y_w$ [m]")
    ax0.set_title(f"card '{result.symbol}' (yellow) and {n} camera views", fontsize=10)
    ax0.legend(handles=[
        Polygon(np.zeros((3, 2)), fill=False, ec=cmap(0.5), label="camera view (one colour "
                "per pose)"),
        plt.Line2D([], [], ls="none", marker="o", color=cmap(0.5), ms=4,
                   label="robot origin of that view"),
        Polygon(np.zeros((3, 2)), fc=(0.98, 0.84, 0.18), ec="k", label="the card")],
        loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8)
    names = ("F1", "B1", "F2", "B2")
    for i, name in enumerate(names):
        style = dict(FEATURE_STYLE[name])
        colour = style.pop("color")
        marker = style["marker"]
        ax1.plot(*(result.design_points[i] * 1000), ls="none", marker=marker, ms=16,
                 mfc="none", mec=colour, mew=1.2, alpha=0.6)
        ax1.plot(*(result.points[:, i].T * 1000), ls="none", marker=marker, ms=5, mfc=colour,
                 mec="k", mew=0.4, label=name)
    ax1.axhline(0, color="0.5", lw=0.6)
    ax1.axvline(0, color="0.5", lw=0.6)
    # square limits around every point, so the panel keeps its shape whatever the card
    allpts = np.vstack([result.design_points, result.points.reshape(-1, 2)]) * 1000
    centre = 0.5 * (allpts.max(axis=0) + allpts.min(axis=0))
    half = 0.5 * float(np.ptp(allpts, axis=0).max()) * 1.2 + 5.0
    ax1.set_xlim(centre[0] - half, centre[0] + half)
    ax1.set_ylim(centre[1] - half, centre[1] + half)
    ax1.set_aspect("equal")
    ax1.set_xlabel("u [mm]")
    ax1.set_ylabel("v [mm]")
    ax1.set_title(f"feature points in the landmark frame: spread {result.spread_m * 1000:.2f} mm",
                  fontsize=10)
    handles, labels = ax1.get_legend_handles_labels()
    handles.append(plt.Line2D([], [], ls="none", marker="o", ms=12, mfc="none", mec="0.4"))
    labels.append("design (large, open)")
    ax1.legend(handles, [f"{t}: {n} views" if t in names else t for t in labels],
               loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=8)
    return ax0, ax1


# -- registered figures ------------------------------------------------------------------------
@register("landmarks_feature_points",
          caption="The 36 ceilnav cards with F, B, the u-axis and F1 (small circle), B1, F2, B2 "
                  "(the paper's Figure 4).")
def fig_feature_points():
    """Feature points of all 36 landmarks (paper's Figure 4)."""
    return plot_feature_grid(DEFAULT_DESIGN, SYMBOLS)


@register("landmarks_fb_separation",
          caption="|F - B| of every symbol: a glyph centred on a square card makes F = B for "
                  "symmetric glyphs; the ceilnav card keeps every symbol far from that.")
def fig_fb_separation():
    """|F - B| for the ceilnav card and a centred-glyph card."""
    fig, ax = plt.subplots(figsize=(10.0, 3.6))
    plot_fb_separation(ax=ax)
    return fig


@register("landmarks_pipeline",
          caption="The stages of the vision pipeline (paper's Figure 8) on a degraded frame "
                  "with two cards, a blue poster, a yellow lamp and a blue cable.")
def fig_pipeline():
    """Every pipeline stage on the demo frame."""
    frame = demo_frame(seed=0)
    return plot_stages(stages(frame, captions=False), observations=observe(frame),
                       verdicts=blob_verdicts(frame))


@register("landmarks_invariance",
          caption="One card from eight rotated and translated robot poses: the feature points "
                  "in the landmark frame stay put.")
def fig_invariance():
    """Rotation and translation invariance of the feature points."""
    ax0, _ = plot_invariance(pose_invariance("7", 8, rng=np.random.default_rng(7)))
    return ax0.figure
