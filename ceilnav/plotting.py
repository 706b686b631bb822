"""Shared plotting helpers: one style call, frames, robots.

Every helper takes ``ax=None`` (a new axes is made when missing) and returns the
axes; none calls ``plt.show()`` or saves a file. Chapter-specific drawings live
beside their figure generators in :mod:`ceilnav.figures`.
"""

from __future__ import annotations

import matplotlib as mpl
import matplotlib.pyplot as plt
import numpy as np

from .frames import as_pose, rotation_matrix
from .robot import RobotParams

__all__ = ["set_style", "get_ax", "draw_frame", "draw_robot", "robot_legend_handles",
           "WHEEL_COLORS"]

#: One colour per wheel, used wherever wheels 1, 2, 3 appear.
WHEEL_COLORS = ("tab:red", "tab:green", "tab:blue")


def set_style() -> None:
    """The one style call every notebook and the figure registry make first."""
    mpl.rcParams.update(
        {
            "figure.figsize": (7.0, 4.5),
            "figure.dpi": 100,
            "axes.grid": True,
            "grid.alpha": 0.3,
            "axes.spines.top": False,
            "axes.spines.right": False,
            "font.size": 10,
            "legend.frameon": False,
            "image.interpolation": "nearest",
            "savefig.bbox": "tight",
            "svg.hashsalt": "ceilnav",
        }
    )


def get_ax(ax=None, **subplot_kw):
    """Return ``ax``, or the axes of a new figure when ``ax`` is None."""
    if ax is None:
        _, ax = plt.subplots(subplot_kw=subplot_kw or None)
    return ax


def draw_frame(
    pose_world, ax=None, length: float = 0.1, label: str = "", color="k", names=("x", "y"), **kw
):
    """Draw a 2-D frame at ``pose_world = (x, y, theta)``; ``names`` label its two axes."""
    ax = get_ax(ax)
    x, y, t = as_pose(pose_world)
    rot = rotation_matrix(t)
    for axis, name in zip((rot[:, 0], rot[:, 1]), names, strict=True):
        ax.annotate(
            "",
            xy=(x + length * axis[0], y + length * axis[1]),
            xytext=(x, y),
            arrowprops={"arrowstyle": "->", "color": color, "lw": 1.5},
        )
        ax.text(
            x + 1.15 * length * axis[0],
            y + 1.15 * length * axis[1],
            f"${name}_{{{label}}}$" if label else f"${name}$",
            color=color,
            ha="center",
            va="center",
            **kw,
        )
    return ax


def draw_robot(pose_world, params: RobotParams | None = None, ax=None, color="0.3", wheels=True):
    """Draw the circular robot body, its heading and (optionally) its three wheels."""
    from .kinematics import wheel_geometry

    params = params or RobotParams()
    ax = get_ax(ax)
    x, y, t = as_pose(pose_world)
    w = params.body_radius_m
    ax.add_patch(mpl.patches.Circle((x, y), w, fill=False, color=color, lw=1.5))
    rot = rotation_matrix(t)
    tip = np.array([x, y]) + rot @ np.array([w, 0.0])
    ax.plot([x, tip[0]], [y, tip[1]], color=color, lw=1)
    if wheels:
        pos, dirs = wheel_geometry(params)
        half = params.wheel_radius_m
        for i in range(3):
            c = np.array([x, y]) + rot @ pos[i]
            d = rot @ dirs[i]
            a, b = c - half * d, c + half * d
            ax.plot([a[0], b[0]], [a[1], b[1]], color=WHEEL_COLORS[i], lw=5, solid_capstyle="butt")
    ax.set_aspect("equal")
    return ax


def robot_legend_handles(color="0.3", wheels=True) -> list:
    """Legend entries for what :func:`draw_robot` draws: body, heading line, wheels 1-3."""
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="none", marker="o", ms=10, mfc="none", mec=color, mew=1.5,
                      label="robot body"),
               Line2D([], [], color=color, lw=1, label="robot heading ($x_r$)")]
    if wheels:
        handles += [Line2D([], [], color=c, lw=5, solid_capstyle="butt", label=f"wheel {i + 1}")
                    for i, c in enumerate(WHEEL_COLORS)]
    return handles
