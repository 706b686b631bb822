"""The route map drawn as in the paper's Figure 5, and what the mission figures draw it from.

Registered figure ``guidance_route_map``. :func:`plot_route_map` is also
importable from :mod:`ceilnav.figures.guidance`, whose mission figures and
animation (:mod:`ceilnav.figures.animation`) draw their paths over it.

References
----------
.. [1] Shih & Ku (2016), section 3 and Figure 5.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.offsetbox import AnnotationBbox, TextArea, VPacker
from matplotlib.patches import Rectangle

from ..plotting import get_ax
from ..robot import RobotParams
from . import register

__all__ = ["plot_route_map"]


# -- what a mission figure draws ---------------------------------------------------------
def _paper_map():
    from ..routemap import load_paper_map

    return load_paper_map()


def _map_of(result, route_map=None):
    """The map to draw under a mission.

    ``route_map`` if given, else the paper map when the mission ran on its cards,
    else the mission's cards linked along the legs it drove.
    """
    if route_map is not None:
        return route_map
    paper = _paper_map()
    if {lm.symbol for lm in result.landmarks} == {lm.symbol for lm in paper.landmarks}:
        return paper
    from ..routemap import RouteMap

    legs = {}
    for a, b in zip(result.visited, result.visited[1:], strict=False):
        if a != b:
            legs.setdefault(frozenset((a, b)), (a, b))
    return RouteMap(result.landmarks, links=list(legs.values()))


def _truth_index(result, t_s):
    """Row(s) of the ground-truth log at (or just after) the time(s) ``t_s``."""
    t = result.truth_t_s
    return np.clip(np.searchsorted(t, np.asarray(t_s) - 1e-9), 0, len(t) - 1)



# -- the route map (Figure 5) ----------------------------------------------------------
def _draw_cards(ax, landmarks, arrow_m: float) -> None:
    for lm in landmarks:
        corners = np.asarray(lm.corners_world())
        ax.fill(corners[:, 0], corners[:, 1], color="gold", alpha=0.6, ec="0.35", lw=0.8,
                zorder=3)
        ax.plot(*lm.F_world, "o", color="tab:blue", ms=2.5, zorder=4)
        tip = (lm.x_m + arrow_m * math.cos(lm.phi_rad), lm.y_m + arrow_m * math.sin(lm.phi_rad))
        ax.annotate("", xy=tip, xytext=(lm.x_m, lm.y_m), zorder=5,
                    arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 1.6})


def _free_direction(blocked_rad) -> float:
    """Of eight compass directions, the one farthest from every angle in ``blocked_rad``."""
    best, best_gap = 0.0, -1.0
    for k in (2, 6, 1, 3, 5, 7, 0, 4):  # up and down first: the labels are wide
        a = k * math.pi / 4
        gap = min((abs(math.remainder(a - b, 2 * math.pi)) for b in blocked_rad),
                  default=math.pi)
        if gap > best_gap + 1e-9:
            best, best_gap = a, gap
    return best


def _label_cards(ax, rm, radius_m: float) -> None:
    """Symbol and phi of every card, placed by rule clear of its phi arrow and its links.

    The label sits ``radius_m`` from the card (beyond the robot body drawn over a
    card), in the compass direction farthest from the card's phi arrow and links.
    """
    for lm in rm.landmarks:
        blocked = [lm.phi_rad]
        for a, b in rm.links:
            if lm.symbol in (a, b):
                other = rm.pose_world(b if a == lm.symbol else a)
                blocked.append(math.atan2(other[1] - lm.y_m, other[0] - lm.x_m))
        d = _free_direction(blocked)
        c, s = math.cos(d), math.sin(d)
        align = (0.5 if abs(c) < 0.3 else (0.0 if c > 0 else 1.0),
                 0.5 if abs(s) < 0.3 else (0.0 if s > 0 else 1.0))
        box = VPacker(children=[
            TextArea(lm.symbol, textprops={"fontsize": 14, "fontweight": "bold",
                                           "color": "navy"}),
            TextArea(f"$\\phi$ = {math.degrees(lm.phi_rad) % 360:.0f}°",
                     textprops={"fontsize": 8, "color": "tab:blue"})],
            align="center", pad=0, sep=1)
        ax.add_artist(AnnotationBbox(box, (lm.x_m + radius_m * c, lm.y_m + radius_m * s),
                                     box_alignment=align, frameon=False, zorder=8,
                                     annotation_clip=False))
        # keep the label inside the axes: its far side joins the data limits
        far = radius_m + 0.3
        ax.update_datalim([(lm.x_m + far * c + 0.25 * np.sign(c) * (abs(c) > 0.3),
                            lm.y_m + far * s)])


def plot_route_map(route_map=None, ax=None, arrow_m: float = 0.45, view_at: str | None = "2",
                   params: RobotParams | None = None):
    """Draw a route map as in the paper's Figure 5: cards, orientation arrows phi, links.

    Parameters
    ----------
    route_map : RouteMap, optional
        The shipped paper map by default.
    ax : matplotlib Axes, optional
    arrow_m : float
        Length of the phi arrows (world metres).
    view_at : str or None
        Draw the camera's view (to scale, robot heading 0) under this landmark.
    params : RobotParams, optional
        Camera for the view rectangle.

    Returns
    -------
    matplotlib Axes
    """
    rm = route_map if route_map is not None else _paper_map()
    p = params or RobotParams()
    ax = get_ax(ax)
    for a, b in rm.links:
        pa, pb = rm.pose_world(a)[:2], rm.pose_world(b)[:2]
        ax.plot([pa[0], pb[0]], [pa[1], pb[1]], color="0.55", ls="--", lw=1, zorder=1)
        d = (pb - pa) / max(float(np.hypot(*(pb - pa))), 1e-12)
        if d[0] < 0 or (d[0] == 0 and d[1] < 0):
            d = -d  # keep the label upright
        mid = 0.5 * (pa + pb) + 0.1 * np.array([-d[1], d[0]])
        ax.text(mid[0], mid[1], f"{rm.distance_m(a, b):.2f} m", fontsize=8, color="0.35",
                ha="center", va="center", rotation=math.degrees(math.atan2(d[1], d[0])),
                rotation_mode="anchor")
    _draw_cards(ax, rm.landmarks, arrow_m)
    _label_cards(ax, rm, p.body_radius_m + 0.06)
    if view_at is not None:
        x, y, _ = rm.pose_world(view_at)
        w, h = p.field_of_view_m
        ax.add_patch(Rectangle((x - w / 2, y - h / 2), w, h, fill=False, ls=":", color="tab:green",
                               lw=1.2, zorder=2))
        ax.text(x - w / 2, y - h / 2 - 0.04, f"camera view {w:.2f} m x {h:.3f} m", fontsize=7,
                color="tab:green", va="top")
    ax.set_aspect("equal")
    ax.set_xlabel("$x_w$ [m]")
    ax.set_ylabel("$y_w$ [m]")
    ax.margins(0.08)
    ax.set_title("route map (Figure 5): cards, orientations $\\phi$, links")
    return ax



# -- registered figures -----------------------------------------------------------------
@register("guidance_route_map", caption="The paper's route map (Figure 5) with orientations phi")
def fig_route_map():
    """The shipped paper map: cards to scale, phi arrows, links with lengths, the camera view."""
    fig, ax = plt.subplots(figsize=(7.5, 7.0))
    plot_route_map(ax=ax)
    return fig
