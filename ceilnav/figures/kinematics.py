"""Figures of chapter 1: frames, eq. (2), wheel geometry, eq. (10), speed envelope."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .. import kinematics
from ..frames import pixel_to_robot, robot_to_world
from ..plotting import WHEEL_COLORS, draw_frame, draw_robot, get_ax, robot_legend_handles
from ..robot import RobotParams
from . import register

__all__ = [
    "plot_frames",
    "plot_pixel_frame",
    "plot_wheel_geometry",
    "plot_heading_wheel_rates",
    "plot_speed_envelope",
]

#: The example robot pose and landmark of the frames figure (world frame, metres).
EXAMPLE_POSE_WORLD = np.array([1.2, 0.7, np.radians(30.0)])
EXAMPLE_F_WORLD = np.array([1.45, 0.95])
EXAMPLE_B_WORLD = np.array([1.58, 1.03])


def _image_corners_world(pose_world, params: RobotParams) -> np.ndarray:
    w, h = params.image_width_px, params.image_height_px
    corners_px = np.array([[0, 0], [w, 0], [w, h], [0, h], [0, 0]], dtype=float)
    return robot_to_world(pixel_to_robot(corners_px, params), pose_world)


def plot_frames(params: RobotParams | None = None, ax=None):
    """Draw the world, robot, pixel and landmark frames of the paper's Figure 1.

    The robot stands at :data:`EXAMPLE_POSE_WORLD`; the camera's footprint on the
    ceiling (eq. 2 at 1.225 mm/px) is the grey rectangle whose corner (0, 0) is the
    pixel origin; the landmark frame sits midway between F and B with u along F->B
    (eqs. 6-7).
    """
    params = params or RobotParams()
    ax = get_ax(ax)
    pose = EXAMPLE_POSE_WORLD
    draw_frame((0.0, 0.0, 0.0), ax, length=0.35, label="w", color="k")
    draw_robot(pose, params, ax)
    draw_frame(pose, ax, length=0.3, label="r", color="tab:purple")
    corners = _image_corners_world(pose, params)
    ax.fill(corners[:, 0], corners[:, 1], color="0.85", alpha=0.5, zorder=0)
    ax.plot(corners[:, 0], corners[:, 1], color="0.5", lw=1)
    c_dir = corners[1] - corners[0]
    r_dir = corners[3] - corners[0]
    for vec, name in ((c_dir, "c"), (r_dir, "r")):
        tip = corners[0] + 0.25 * vec / np.linalg.norm(vec)
        ax.annotate("", xy=tip, xytext=corners[0], arrowprops={"arrowstyle": "->", "color": "0.4"})
        ax.text(*(corners[0] + 0.3 * vec / np.linalg.norm(vec)), f"${name}$", color="0.3")
    f, b = EXAMPLE_F_WORLD, EXAMPLE_B_WORLD
    origin = 0.5 * (f + b)
    alpha_world = np.arctan2(b[1] - f[1], b[0] - f[0])
    ax.plot(*f, "o", color="tab:blue", ms=6)
    ax.plot(*b, "o", color="goldenrod", ms=6)
    ax.text(f[0] - 0.05, f[1] + 0.03, "F", color="tab:blue")
    ax.text(b[0] + 0.02, b[1] - 0.06, "B", color="goldenrod")
    draw_frame((origin[0], origin[1], alpha_world), ax, length=0.15, color="tab:orange",
               names=("u", "v"))
    ax.set_xlabel("$x_w$ [m]")
    ax.set_ylabel("$y_w$ [m]")
    ax.set_aspect("equal")
    ax.set_xlim(-0.2, 2.1)
    ax.set_ylim(-0.2, 1.55)
    ax.set_title("world, robot, pixel and landmark frames")
    handles = robot_legend_handles() + [
        plt.Rectangle((0, 0), 1, 1, fc="0.85", ec="0.5", label="ceiling seen by the camera"),
        plt.Line2D([], [], ls="none", marker="o", color="tab:blue", label="F (blue centre)"),
        plt.Line2D([], [], ls="none", marker="o", color="goldenrod", label="B (yellow centre)")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=4,
              fontsize=8)
    return ax


def plot_pixel_frame(params: RobotParams | None = None, ax=None):
    """Draw eq. (2) on the 800x480 image: pixel axes (c, r) and robot axes (x_r, y_r)."""
    params = params or RobotParams()
    ax = get_ax(ax)
    w, h = params.image_width_px, params.image_height_px
    ax.add_patch(plt.Rectangle((0, 0), w, h, fill=False, color="0.3"))
    oc, orow = params.origin_col_px, params.origin_row_px
    ax.annotate("", xy=(oc + 200, orow), xytext=(oc, orow), arrowprops={"arrowstyle": "->"})
    ax.annotate("", xy=(oc, orow - 150), xytext=(oc, orow), arrowprops={"arrowstyle": "->"})
    ax.text(oc + 205, orow + 5, "$x_r$", va="center")
    ax.text(oc + 5, orow - 160, "$y_r$")
    for c, r in ((0, 0), (w, 0), (0, h), (w, h), (oc, orow)):
        x, y = pixel_to_robot((c, r), params) * 1000
        ax.plot(c, r, "k.", ms=5)
        label = f"({c:.0f}, {r:.0f}) px\n({x:.0f}, {y:.0f}) mm"
        ha = "left" if c < w / 2 else "right"
        va = "top" if r < h / 2 else "bottom"
        ax.text(c, r + (18 if r < h / 2 else -10), label, ha=ha, va=va, fontsize=8)
    ax.set_xlim(-40, w + 40)
    ax.set_ylim(h + 40, -40)
    ax.set_aspect("equal")
    ax.set_xlabel("column c [px]")
    ax.set_ylabel("row r [px]")
    scale_mm = params.metres_per_pixel * 1000
    ax.set_title(f"eq. (2): {scale_mm:.3f} mm/px, origin ({oc:.0f}, {orow:.0f})")
    return ax


def plot_wheel_geometry(params: RobotParams | None = None, ax=None):
    """Draw the wheel contact points and drive directions derived from eq. (4)."""
    params = params or RobotParams()
    ax = get_ax(ax)
    pos, dirs = kinematics.wheel_geometry(params)
    draw_robot((0.0, 0.0, 0.0), params, ax, wheels=True)
    draw_frame((0.0, 0.0, 0.0), ax, length=0.08, label="r", color="tab:purple")
    for i in range(3):
        p, d = pos[i], dirs[i]
        ax.annotate("", xy=p + 0.09 * d, xytext=p,
                    arrowprops={"arrowstyle": "-|>", "color": WHEEL_COLORS[i], "lw": 2})
        ang = np.degrees(np.arctan2(p[1], p[0])) % 360
        ax.text(*(1.28 * p), f"wheel {i + 1}\nat {ang:.0f}°", ha="center", va="center",
                color=WHEEL_COLORS[i], fontsize=9)
    lim = 1.6 * params.body_radius_m
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_xlabel("$x_r$ [m]")
    ax.set_ylabel("$y_r$ [m]")
    ax.set_title("wheels and drive directions implied by eq. (4)")
    handles = robot_legend_handles(wheels=False) + [
        plt.Line2D([], [], color="0.3", marker=">", ms=5, lw=2,
                   label="wheel's drive direction (coloured arrow)")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2,
              fontsize=8)
    return ax


def plot_heading_wheel_rates(params: RobotParams | None = None, ax=None):
    """Plot eq. (10): the three wheel rates as phase-shifted cosines of theta_g - theta."""
    params = params or RobotParams()
    ax = get_ax(ax)
    diff = np.linspace(-np.pi, np.pi, 361)
    rates = kinematics.heading_wheel_rates(diff, 0.0, params)
    for i in range(3):
        ax.plot(np.degrees(diff), np.degrees(rates[:, i]), color=WHEEL_COLORS[i],
                label=f"$\\dot\\theta_{i + 1}$")
    lim = np.degrees(params.max_wheel_rate_rad_s)
    ax.axhline(lim, color="0.5", ls="--", lw=1)
    ax.axhline(-lim, color="0.5", ls="--", lw=1)
    ax.text(-178, lim + 3, f"wheel limit ±{lim:.1f}°/s", fontsize=8, color="0.4")
    ax.set_xlabel(r"$\theta_g - \theta$ [deg]")
    ax.set_ylabel("wheel rate [deg/s]")
    ax.set_xticks(np.arange(-180, 181, 60))
    ax.set_title(f"eq. (10) at V = {params.max_linear_speed_m_s * 100:.2f} cm/s")
    ax.set_ylim(-1.25 * lim, 1.45 * lim)
    ax.legend(loc="upper right", ncol=3)
    return ax


def plot_speed_envelope(params: RobotParams | None = None, ax=None, fractions=(0.0, 0.5, 0.9)):
    """Plot the reachable robot-frame velocities under the wheel-rate limit.

    Each curve is the boundary for a turn rate ``fraction * Omega``; the dashed
    circle is the paper's V, reachable in every direction.
    """
    params = params or RobotParams()
    ax = get_ax(ax)
    omega = params.max_turn_rate_rad_s
    for frac in fractions:
        pts = kinematics.speed_envelope(params, omega_rad_s=frac * omega) * 100
        ax.plot(pts[:, 0], pts[:, 1], label=f"$\\dot\\theta$ = {np.degrees(frac * omega):.1f}°/s")
    v = params.max_linear_speed_m_s * 100
    t = np.linspace(0, 2 * np.pi, 200)
    ax.plot(v * np.cos(t), v * np.sin(t), "k--", lw=1, label=f"V = {v:.2f} cm/s")
    _, dirs = kinematics.wheel_geometry(params)
    for i in range(3):
        ax.plot([0, 13 * dirs[i, 0]], [0, 13 * dirs[i, 1]], color=WHEEL_COLORS[i], lw=0.8, ls=":")
    ax.set_aspect("equal")
    ax.set_xlabel(r"$\dot x_r$ [cm/s]")
    ax.set_ylabel(r"$\dot y_r$ [cm/s]")
    ax.set_title("speed envelope (wheel rates within ±115.2°/s)")
    ax.legend(loc="upper right", fontsize=8)
    return ax


@register("kinematics_frames", caption="The four frames of Figure 1 and eq. (2) on the image")
def fig_frames():
    """The four frames of the paper's Figure 1, and eq. (2) on the 800x480 image."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.1, 1]})
    plot_frames(ax=axes[0])
    plot_pixel_frame(ax=axes[1])
    return fig


@register("kinematics_wheels", caption="Wheel placement and drive directions implied by eq. (4)")
def fig_wheels():
    """Wheel placement and drive directions derived from eq. (4)."""
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    plot_wheel_geometry(ax=ax)
    return fig


@register("kinematics_heading_rates", caption="Eq. (10): wheel rates over theta_g - theta")
def fig_heading_rates():
    """Eq. (10) as three phase-shifted cosines."""
    fig, ax = plt.subplots(figsize=(7, 4))
    plot_heading_wheel_rates(ax=ax)
    return fig


@register("kinematics_speed_envelope", caption="Reachable robot velocities under the wheel limit")
def fig_speed_envelope():
    """The robot's speed envelope at three turn rates."""
    fig, ax = plt.subplots(figsize=(6, 6))
    plot_speed_envelope(ax=ax)
    return fig
