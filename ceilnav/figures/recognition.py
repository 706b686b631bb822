"""Figures of chapter 3: Table 1, the paper's 360 trials, degradation sweeps, ArUco, rejection.

The sweeps and the rejection experiment are drawn from their committed results files
(:mod:`ceilnav.results`: ``figures/data/recognition_<kind>.json``,
``recognition_rejection.json``); Table 1, the paper's 360 trials, the example views and
the ceilings take seconds and are run here.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import experiments as ex
from ..ceilings import GENERATORS, recogniser, views
from ..experiments.ceiling_rates import CEILING_DEGRADATION, CEILING_SEED
from ..experiments.rejection import RejectionCounts
from ..experiments.settings import PAPER_SEED
from ..experiments.sweeps import SCALE_INVARIANT, sweeps_from_records
from ..landmarks import SYMBOLS
from ..plotting import get_ax
from ..vision import observe
from . import register

__all__ = [
    "plot_table1",
    "plot_confusion",
    "plot_sweep",
    "plot_rejection",
    "sweep_figure",
    "sweep_results",
    "rejection_results",
    "table1_figure",
    "confusion_figure",
    "rejection_figure",
    "plot_views",
    "plot_ceilings",
    "VIEW_CONDITIONS",
]

#: (kind, level) of the example views: clean, and where the two methods part.
VIEW_CONDITIONS = (("noise", 0.0), ("noise", 64.0), ("blur", 6.5), ("gain", 0.1),
                   ("gain", 3.0), ("scale", 1.05), ("partial", 0.1))

_METHOD_STYLE = {
    "ceilnav": {"color": "tab:blue", "label": "ceilnav card"},
    "aruco": {"color": "0.15", "label": "ArUco 4x4 (same footprint)"},
}

#: Line styles of the sweep curves: where two curves coincide (both at 100 %) the wide
#: ceilnav line with open circles stays visible under ArUco's thin dashed line and
#: squares; the misnamed curves use crosses and pluses.
_CURVE_STYLE = {
    ("ceilnav", "correct"): {"ls": "-", "marker": "o", "ms": 9, "mfc": "none", "mew": 1.6,
                             "lw": 3.0, "zorder": 3},
    ("ceilnav", "misnamed"): {"ls": ":", "marker": "x", "ms": 9, "mew": 1.6, "lw": 2.4,
                              "zorder": 3},
    ("aruco", "correct"): {"ls": "--", "marker": "s", "ms": 4, "lw": 1.2, "zorder": 5},
    ("aruco", "misnamed"): {"ls": ":", "marker": "+", "ms": 6, "lw": 1.0, "zorder": 5},
}
_EXTRA_STYLE = {"ls": "-.", "marker": "^", "ms": 6, "mfc": "white", "lw": 1.6, "zorder": 4}


def plot_table1(result, ax=None, paper: bool = True):
    """Nearest-neighbour distance of every landmark (Table 1), with the paper's beside it.

    Parameters
    ----------
    result : ceilnav.experiments.Table1
    ax : matplotlib Axes, optional
    paper : bool
        Also plot the paper's Table 1 distances (its own unit) on a right-hand axis.

    Returns
    -------
    matplotlib Axes
    """
    ax = get_ax(ax)
    x = np.arange(len(result.symbols))
    mm = result.distance_m * 1000
    ax.bar(x, mm, color="tab:blue", label="ceilnav templates [mm]")
    # the nearest neighbours as a second row under the symbols: never under a marker
    ax.set_xticks(x, [f"{s}\n{nn}" for s, nn in zip(result.symbols, result.nearest,
                                                      strict=True)])
    for lab in ax.get_xticklabels():
        lab.set_linespacing(1.6)
    ax.text(-0.01, -0.012, "landmark\nnearest", transform=ax.transAxes, ha="right", va="top",
            fontsize=8, linespacing=1.9, color="0.3")
    ax.set_xlim(-0.7, len(x) - 0.3)
    ax.set_ylabel("distance to nearest neighbour [mm]")
    ax.set_title("Table 1: each landmark's nearest neighbour (second row) and 1-norm distance")
    if paper:
        ax2 = ax.twinx()
        pd = [ex.PAPER_TABLE1[s][1] if s in ex.PAPER_TABLE1 else np.nan for s in result.symbols]
        ax2.plot(x, pd, "o", color="tab:red", ms=4, label="paper's Table 1 [its unit]")
        ax2.set_ylabel("paper's distance [unit not stated]", color="tab:red")
        ax2.set_ylim(0, max(np.nanmax(pd) * 1.3, 1))
        ax2.grid(False)
        h1, l1 = ax.get_legend_handles_labels()
        h2, l2 = ax2.get_legend_handles_labels()
        ax.legend(h1 + h2, l1 + l2, loc="upper center", bbox_to_anchor=(0.5, -0.17), ncol=2)
    ax.set_ylim(0, mm.max() * 1.3)
    return ax


def plot_confusion(result, ax=None):
    """Confusion matrix of the paper's experiment (rows: truth; last column: rejected)."""
    ax = get_ax(ax)
    m = result.confusion
    syms = list(result.symbols)
    shown = np.where(m > 0, m, np.nan)
    im = ax.imshow(shown, cmap="Blues", vmin=0, vmax=max(m.max(), 1))
    ax.set_xticks(np.arange(len(syms) + 1), [*syms, "rej."], fontsize=7)
    ax.set_yticks(np.arange(len(syms)), syms, fontsize=7)
    ax.set_xlabel("named")
    ax.set_ylabel("landmark shown")
    ax.grid(False)
    ax.set_title(f"paper's experiment: {result.trials.n} trials, "
                 f"{100 * result.accuracy:.1f} % correct")
    plt.colorbar(im, ax=ax, fraction=0.04, label="trials")
    return ax


def plot_sweep(ours, aruco=None, ax=None, misnamed: bool = True, extra=None):
    """Accuracy against one degradation, this package's cards beside ArUco.

    Solid: named correctly; dotted: misnamed (the rest was rejected).

    Parameters
    ----------
    ours : ceilnav.experiments.SweepResult or ceilnav.experiments.sweeps.SweepCounts
    aruco : the same, optional
        The same sweep for ArUco markers.
    ax : matplotlib Axes, optional
    misnamed : bool
        Also draw the misnamed fractions.
    extra : dict of str to SweepResult, optional
        More ceilnav variants (e.g. another template table), drawn dashed.

    Returns
    -------
    matplotlib Axes
    """
    ax = get_ax(ax)
    for res in (ours, aruco):
        if res is None:
            continue
        style = _METHOD_STYLE[res.method]
        ax.plot(res.levels, 100 * res.correct_rate, color=style["color"],
                label=f"{style['label']}: correct", **_CURVE_STYLE[res.method, "correct"])
        if misnamed:
            ax.plot(res.levels, 100 * res.misnamed_rate, color=style["color"],
                    label=f"{style['label']}: misnamed", **_CURVE_STYLE[res.method, "misnamed"])
    for k, (label, res) in enumerate((extra or {}).items()):
        col = ("tab:orange", "tab:purple", "tab:brown")[k % 3]
        ax.plot(res.levels, 100 * res.correct_rate, color=col, label=f"{label}: correct",
                **_EXTRA_STYLE)
    spec = ours.spec
    levels = np.asarray(ours.levels, float)
    if levels.min() > 0 and levels.max() / levels.min() >= 20:
        # levels spread over decades (the gain): a log axis, ticks at the levels
        ax.set_xscale("log")
        ax.set_xticks(levels, [f"{v:g}" for v in levels])
        ax.minorticks_off()
    ax.set_xlabel(spec.label)
    ax.set_ylabel("trials [%]")
    ax.set_ylim(-4, 104)
    n = int(ours.n_per_level[0])
    ax.set_title(f"{spec.kind}: {n} trials per level and method", fontsize=10)
    # the legend below the axes, never over the data
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=8)
    return ax


def sweep_figure(ours, aruco=None, extra=None):
    """A Figure with :func:`plot_sweep` of one sweep."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    plot_sweep(ours, aruco, ax, extra=extra)
    return fig


def plot_rejection(result, axes=None):
    """Non-landmarks (left) and damaged cards (right): what was rejected, named, misnamed.

    Parameters
    ----------
    result : ceilnav.experiments.RejectionResult or ceilnav.experiments.rejection.RejectionCounts
    axes : pair of matplotlib Axes, optional

    Returns
    -------
    pair of matplotlib Axes
    """
    counts = result if isinstance(result, RejectionCounts) else RejectionCounts.of(result)
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(12.0, 4.2))
    ax0, ax1 = axes
    kinds = list(counts.kinds)
    nl = counts.non_landmarks
    det = [100 * nl[k]["detected"] / nl[k]["n"] for k in kinds]
    rej = [100 * nl[k]["rejected"] / nl[k]["n"] for k in kinds]
    y = np.arange(len(kinds))
    ax0.barh(y - 0.2, rej, 0.4, color="tab:green", label="rejected (nothing named)")
    ax0.barh(y + 0.2, det, 0.4, color="0.6", label="passed the vision as a card candidate")
    ax0.set_yticks(y, kinds, fontsize=8)
    ax0.invert_yaxis()
    ax0.set_xlim(0, 105)
    ax0.set_xlabel("scenes [%]")
    named = sum(v["misnamed"] for v in nl.values())
    ax0.set_title(f"{counts.n_non_landmarks} scenes without a landmark: {named} named",
                  fontsize=10)
    ax0.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), fontsize=8, ncol=2)
    rates = counts.damaged_rates()
    x = np.arange(len(counts.damage_levels))
    bottom = np.zeros(len(x))
    for name, col in ((ex.CORRECT, "tab:blue"), (ex.REJECTED, "tab:green"),
                      (ex.MISNAMED, "tab:red")):
        ax1.bar(x, 100 * rates[name], 0.6, bottom=bottom, color=col, label=name)
        bottom += 100 * rates[name]
    ink = counts.damaged["ink_fraction"]
    ax1.set_xticks(x, [f"{lv:.2f}\n({100 * f:.0f} % ink)" for lv, f in
                       zip(counts.damage_levels, ink, strict=True)], fontsize=8)
    ax1.set_xlabel("occluder diameter / glyph height (mean share of the ink covered)")
    ax1.set_ylabel("damaged cards [%]")
    ax1.set_ylim(0, 118)
    ax1.set_yticks(np.arange(0, 101, 20))
    ax1.set_title(f"{counts.n_damaged} damaged cards: {int(counts.damaged['misnamed'].sum())} "
                  "misnamed", fontsize=10)
    ax1.legend(loc="upper center", fontsize=8, ncol=3)
    return ax0, ax1


def table1_figure(result):
    """A Figure with :func:`plot_table1` (the size of ``recognition_table1``)."""
    fig, ax = plt.subplots(figsize=(11.0, 3.8))
    plot_table1(result, ax)
    return fig


def confusion_figure(result):
    """A Figure with :func:`plot_confusion` (the size of ``recognition_paper_confusion``)."""
    fig, ax = plt.subplots(figsize=(7.5, 6.8))
    plot_confusion(result, ax)
    return fig


def rejection_figure(result):
    """A Figure with :func:`plot_rejection` (the size of ``recognition_rejection``)."""
    fig, axes = plt.subplots(1, 2, figsize=(12.0, 4.2))
    plot_rejection(result, axes)
    return fig


def plot_views(conditions=VIEW_CONDITIONS, symbol: str = "7", seed: int = 0,
               half_px: int = 150, fig=None):
    """One card and one ArUco marker under several degradations, as the camera sees them.

    Each panel is a ``2 * half_px`` square crop around the landmark; its title
    says whether it was named correctly (ceilnav: the default table; ArUco: its id).

    Parameters
    ----------
    conditions : sequence of (str, float)
        ``(kind, level)`` pairs of :data:`ceilnav.experiments.SWEEPS`.
    symbol : str
    seed : int
    half_px : int
        Half the side of the crops.
    fig : matplotlib Figure, optional

    Returns
    -------
    matplotlib Figure
    """
    if fig is None:
        fig = plt.figure(figsize=(1.9 * len(conditions), 4.4))
    axes = fig.subplots(2, len(conditions), squeeze=False)
    table = ex.default_table()
    for j, (kind, level) in enumerate(conditions):
        for i, method in enumerate(("ceilnav", "aruco")):
            frame = ex.sweep_frames(kind, (level,), symbol=symbol, method=method,
                                    rng=np.random.default_rng(seed))[0]
            if method == "ceilnav":
                names = [m.symbol for m in map(table.classify, observe(frame)) if m]
            else:
                names = [SYMBOLS[k] for k in ex.detect_aruco(frame)[0] if k < len(SYMBOLS)]
            ok = symbol in names
            rows, cols = frame.shape[:2]
            r0, c0 = rows // 2 - half_px, cols // 2 - half_px
            crop = frame[max(r0, 0):r0 + 2 * half_px, max(c0, 0):c0 + 2 * half_px]
            ax = axes[i, j]
            ax.imshow(crop[..., ::-1])
            ax.set_xticks([])
            ax.set_yticks([])
            ax.grid(False)
            for spine in ax.spines.values():
                spine.set_visible(False)
            verdict = "named" if ok else ("misnamed" if names else "rejected")
            ax.set_title(f"{kind} {level:g}: {verdict}" if i == 0 else verdict, fontsize=8,
                         color="tab:green" if ok else "tab:red")
            if j == 0:
                ax.set_ylabel(_METHOD_STYLE[method]["label"].split(" (")[0], fontsize=9)
    fig.subplots_adjust(left=0.04, right=0.99, top=0.92, bottom=0.02, wspace=0.05, hspace=0.2)
    return fig


def plot_ceilings(seed: int = CEILING_SEED, degradation=CEILING_DEGRADATION, fig=None):
    """A card on every ceiling of :data:`ceilnav.ceilings.GENERATORS`, as the camera sees it.

    Panel ``k`` is whole-card view ``3 k + 2`` of ceiling ``k`` in
    :func:`ceilnav.experiments.ceiling_rates` (same seed: ceiling ``k`` from
    ``default_rng([seed, k])``, its views from ``default_rng([seed, k, 1])``),
    degraded by ``degradation``; its title says what the vision and the
    default template table named.

    Returns
    -------
    matplotlib Figure
    """
    from ..camera import CeilingCamera

    names = sorted(GENERATORS)
    ncols = (len(names) + 1) // 2
    if fig is None:
        fig = plt.figure(figsize=(3.0 * ncols, 4.3))
    axes = fig.subplots(2, ncols, squeeze=False).ravel()
    recognise = recogniser()
    for k, (name, ax) in enumerate(zip(names, axes, strict=False)):
        ceiling = GENERATORS[name](np.random.default_rng([seed, k]))
        i = 3 * k + 2  # a different card on each ceiling
        v = views(ceiling, np.random.default_rng([seed, k, 1]), i + 1, n_half=0, n_bare=0)[i]
        cam = CeilingCamera(list(v.landmarks), ceiling_image=ceiling.image_bgr,
                            ceiling_metres_per_pixel=ceiling.metres_per_pixel)
        frame = cam.capture(v.robot_pose_world, degradation, np.random.default_rng(v.seed))
        named = recognise(frame, v.symbol)[0]
        ok = named == [v.symbol]
        ax.imshow(frame[..., ::-1])
        ax.set_xticks([])
        ax.set_yticks([])
        ax.grid(False)
        verdict = f"'{v.symbol}' named" if ok else f"'{v.symbol}': named {named or 'nothing'}"
        ax.set_title(f"{name}\n{verdict}", fontsize=9, color="black" if ok else "tab:red")
    for ax in axes[len(names):]:
        ax.set_visible(False)
    fig.subplots_adjust(left=0.01, right=0.99, top=0.9, bottom=0.01, wspace=0.04, hspace=0.25)
    return fig


# -- registered figures ------------------------------------------------------------------------
@register("recognition_table1",
          caption="The paper's Table 1 for the ceilnav templates: each landmark's nearest "
                  "neighbour and 1-norm distance (mm), beside the paper's values.")
def fig_table1():
    """Table 1 as bars."""
    return table1_figure(ex.table1())


@register("recognition_paper_confusion",
          caption="The paper's experiment: 36 landmarks x 10 orientations, robot underneath; "
                  "confusion matrix (all on the diagonal).")
def fig_paper_confusion():
    """Confusion matrix of the 360 trials."""
    res = ex.paper_experiment(n_orientations=10, rng=np.random.default_rng(PAPER_SEED))
    return confusion_figure(res)


def sweep_results(kind: str, data_dir=None) -> dict:
    """The committed sweep of ``kind`` by method: ``{"ceilnav": SweepCounts, "aruco": ...}``
    (and for ``"scale"`` the scale-invariant templates, key
    :data:`ceilnav.experiments.sweeps.SCALE_INVARIANT`).
    """
    from ..results import load_study

    return sweeps_from_records(load_study(f"recognition_{kind}", data_dir).records)


def rejection_results(data_dir=None) -> RejectionCounts:
    """The committed rejection experiment's counts."""
    from ..results import load_study

    return RejectionCounts.from_record(load_study("recognition_rejection", data_dir).records)


def _sweep_fig(kind: str, data_dir=None):
    """:func:`sweep_figure` of the committed sweep of ``kind``, ceilnav beside ArUco."""
    per = sweep_results(kind, data_dir)
    extra = {SCALE_INVARIANT: per[SCALE_INVARIANT]} if SCALE_INVARIANT in per else None
    return sweep_figure(per["ceilnav"], per["aruco"], extra=extra)


@register("recognition_noise", caption="Accuracy against sensor noise: ceilnav cards vs ArUco.")
def fig_noise(data_dir=None):
    """Noise sweep."""
    return _sweep_fig("noise", data_dir)


@register("recognition_blur", caption="Accuracy against defocus blur: ceilnav cards vs ArUco.")
def fig_blur(data_dir=None):
    """Blur sweep."""
    return _sweep_fig("blur", data_dir)


@register("recognition_gain",
          caption="Accuracy against illumination gain: ceilnav cards vs ArUco.")
def fig_gain(data_dir=None):
    """Gain sweep."""
    return _sweep_fig("gain", data_dir)


@register("recognition_scale",
          caption="Accuracy against a ceiling-height error (image scale +-10 %): the paper's "
                  "metric templates are scale-sensitive; scale-invariant templates and ArUco "
                  "are not.")
def fig_scale(data_dir=None):
    """Scale sweep, with the scale-invariant templates as a third curve."""
    return _sweep_fig("scale", data_dir)


@register("recognition_offset",
          caption="Accuracy against the landmark's offset from the image centre.")
def fig_offset(data_dir=None):
    """Offset sweep."""
    return _sweep_fig("offset", data_dir)


@register("recognition_partial",
          caption="Partial views (card cut by the image border): ceilnav never names them; "
                  "ArUco reads a marker until its black border is cut.")
def fig_partial(data_dir=None):
    """Partial-view sweep."""
    return _sweep_fig("partial", data_dir)


@register("recognition_rejection",
          caption="Non-landmarks are never named; damaged cards are mostly rejected.")
def fig_rejection(data_dir=None):
    """Rejection of non-landmarks and damaged cards."""
    return rejection_figure(rejection_results(data_dir))


@register("recognition_views",
          caption="The same card and an ArUco marker of the same footprint under the "
                  "degradations where the two methods part.")
def fig_views():
    """Example frames of the sweeps, ceilnav card above ArUco."""
    return plot_views()


@register("recognition_ceilings",
          caption="A card on every ceiling generator, as the camera sees it under notebook "
                  "03's moderate degradations, and what was named.")
def fig_ceilings():
    """The ceiling gallery (:func:`plot_ceilings`)."""
    return plot_ceilings()
