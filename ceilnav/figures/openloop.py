"""Figures of the open-loop leg: miss against leg length and heading error, the longest leg.

Registered figure ``guidance_openloop_legs`` (every name is also importable
from :mod:`ceilnav.figures.guidance`).

References
----------
.. [1] Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import math
from functools import lru_cache

import matplotlib.pyplot as plt
import numpy as np

from .. import openloop
from ..plotting import get_ax
from ..robot import RobotParams
from . import register

__all__ = [
    "STATED_HEADING_ERROR_RAD",
    "plot_openloop_miss",
    "plot_max_leg_length",
]

#: The heading error the paper map's legs were chosen for (see ceilnav/data/paper_map.json).
STATED_HEADING_ERROR_RAD = math.radians(2.0)


@lru_cache(maxsize=1)
def _paper_leg_limits():
    from ..routemap import load_paper_map

    return tuple(openloop.map_leg_limits(load_paper_map(), STATED_HEADING_ERROR_RAD))



def plot_openloop_miss(study, ax=None, params: RobotParams | None = None):
    """Lateral miss over leg length for several heading errors, model and simulation.

    Parameters
    ----------
    study : ceilnav.openloop.LegStudy
    ax : matplotlib Axes, optional
    params : RobotParams, optional

    Returns
    -------
    matplotlib Axes
    """
    p = params or RobotParams()
    ax = get_ax(ax)
    lengths = np.linspace(0.05, study.leg_m.max(), 200)
    cmap = plt.get_cmap("viridis")
    for j, delta in enumerate(study.heading_error_rad):
        c = cmap(j / max(len(study.heading_error_rad) - 1, 1))
        ax.plot(lengths, 1e3 * np.asarray(openloop.lateral_miss_m(lengths, delta)), color=c,
                lw=1.3, label=f"{math.degrees(delta):g}°")
        ax.plot(study.leg_m, 1e3 * study.simulated_m[:, j], "o", color=c, ms=3.5, mfc="none")
    _, h = p.field_of_view_m
    ax.axhline(1e3 * study.allowable_m, color="tab:red", lw=1.2)
    ax.text(0.05, 1e3 * study.allowable_m + 5, "card whole in view (H/2 - r)", fontsize=7,
            color="tab:red", va="bottom")
    ax.axhline(1e3 * h / 2, color="0.5", ls=":", lw=1.2)
    ax.text(0.05, 1e3 * h / 2 + 5, "landmark origin at the view's edge (H/2)", fontsize=7,
            color="0.4", va="bottom")
    ax.set_ylim(0, 1e3 * h / 2 * 1.35)
    ax.set_xlim(0, study.leg_m.max())
    ax.set_xlabel("leg length L [m]")
    ax.set_ylabel("lateral miss [mm]")
    ax.set_title("miss = L |sin $\\delta$| (lines), kinematic simulator (circles)", fontsize=9)
    ax.legend(title="heading\nerror $\\delta$", fontsize=7, title_fontsize=7, loc="upper left",
              bbox_to_anchor=(1.0, 1.0))
    return ax


def plot_max_leg_length(limits=None, ax=None, stated_rad: float = STATED_HEADING_ERROR_RAD,
                        params: RobotParams | None = None):
    """Longest open-loop leg over heading error, with a route map's legs marked.

    Parameters
    ----------
    limits : list of ceilnav.openloop.MapLegLimit, optional
        The legs to mark (the paper map's, at :data:`STATED_HEADING_ERROR_RAD`, by default).
    ax : matplotlib Axes, optional
    stated_rad : float
        Heading error to mark with a vertical line.
    params : RobotParams, optional

    Returns
    -------
    matplotlib Axes
    """
    p = params or RobotParams()
    ax = get_ax(ax)
    limits = list(limits) if limits is not None else list(_paper_leg_limits())
    deltas = np.radians(np.geomspace(0.2, 30.0, 300))
    lmax = np.asarray(openloop.max_leg_length_m(deltas, p))
    lmin = openloop.min_leg_length_m(p)
    deg = np.degrees(deltas)
    ax.plot(deg, lmax, color="k", lw=1.6, label="$L_{max}$: card whole in view (model)")
    ax.fill_between(deg, lmin, np.maximum(lmax, lmin), color="tab:green", alpha=0.12,
                    label="usable legs")
    box = {"fc": "white", "ec": "none", "alpha": 0.85, "pad": 1.0}
    ax.axhline(lmin, color="tab:purple", ls="--", lw=1)
    ax.text(0.21, lmin * 0.93, f"leaves before the next\ncard enters: L > {lmin:.2f} m",
            fontsize=7, color="tab:purple", va="top", bbox=box, zorder=5)
    ax.axvline(math.degrees(stated_rad), color="tab:orange", ls=":", lw=1.3, zorder=1)
    ax.text(math.degrees(stated_rad) * 1.04, 0.55, f"stated {math.degrees(stated_rad):g}°",
            fontsize=7, color="tab:orange", bbox=box, zorder=5)
    marker_x = []
    for lim in limits:
        length = lim.leg.leg_m
        xs = (math.degrees(stated_rad), math.degrees(lim.max_heading_error_rad),
              math.degrees(lim.simulated_max_heading_error_rad))
        ax.plot(xs[0], length, "s", color="tab:orange", ms=4, zorder=4)
        ax.plot(xs[1], length, "o", color="k", ms=4, mfc="w", zorder=4)
        ax.plot(xs[2], length, "x", color="tab:red", ms=5, zorder=4)
        marker_x.append(max(xs))
    if limits:
        # the legs named in one column right of all markers (legs of one length, e.g. both
        # directions of a link, share a label), nudged apart on the log axis
        groups: dict[float, list[int]] = {}
        for k, lim in enumerate(limits):
            groups.setdefault(round(lim.leg.leg_m, 3), []).append(k)
        x_text = 1.35 * max(marker_x)
        last = -np.inf
        for length in sorted(groups):
            ks = groups[length]
            y = max(math.log10(length), last + 0.06)
            last = y
            ax.annotate(", ".join(limits[k].leg.name.replace("-", "–") for k in ks),
                        (max(marker_x[k] for k in ks) * 1.05, length), xytext=(x_text, 10 ** y),
                        fontsize=7, va="center",
                        arrowprops={"arrowstyle": "-", "color": "0.6", "lw": 0.6})
    ax.plot([], [], "s", color="tab:orange", ms=4, label="map legs at the stated error")
    ax.plot([], [], "o", color="k", mfc="w", ms=4, label="their limit (model)")
    ax.plot([], [], "x", color="tab:red", ms=5, label="their limit (simulated, map's card)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("heading error $\\delta$ [deg]")
    ax.set_ylabel("leg length [m]")
    ax.set_ylim(0.5, 60)
    ax.set_title("longest open-loop leg", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return ax



# -- registered figures -----------------------------------------------------------------
@register("guidance_openloop_legs",
          caption="Open-loop leg: miss vs leg length and heading error, longest leg")
def fig_openloop_legs():
    """Miss over leg length (model and simulation) and the longest leg per heading error."""
    study = openloop.leg_study(np.arange(0.5, 6.01, 0.5), np.radians([0.5, 1.0, 2.0, 4.0, 8.0]))
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 4.8), layout="constrained")
    plot_openloop_miss(study, ax=axes[0])
    plot_max_leg_length(ax=axes[1])
    return fig
