"""Figures of the physics sandbox (notebook 05): the wheel and motor model, slip, the paper's
mission on real floors, and the landmark-spacing design chart.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .. import kinematics as kin
from .. import openloop
from ..experiments.legs import (
    SPACING_STUDY,
    TRAPEZOIDAL,
    AcquisitionCell,
    LegSpec,
    max_spacing_m,
    panel_cells,
)
from ..experiments.physics import WET_PATCH, mission_on_floors, slip_profiles
from ..plotting import get_ax
from ..robot import RobotParams
from ..routemap import load_paper_map
from ..sim.floor import SURFACES, Floor
from ..sim.physics import DriveParams, PhysicsSimulator
from . import register

__all__ = [
    "plot_traction_law",
    "plot_pull_out_curve",
    "plot_lost_steps",
    "plot_slip_history",
    "plot_paths",
    "plot_acquisition",
    "plot_spacing_chart",
    "spacing_chart_figure",
    "spacing_records_cells",
    "PANEL_TITLES",
]

# -- the model -----------------------------------------------------------------------

def plot_traction_law(normal_load_n: float = 19.6, ax=None):
    """Traction along the drive direction and roller drag across it, against slip speed.

    The traction is whatever zeroes the slip within a substep, up to the Coulomb
    limit ``mu N`` (a velocity constraint with a force limit); the rollers resist
    sideways motion with ``roller_mu N``, regularised below 1 mm/s.
    """
    ax = get_ax(ax)
    s = np.linspace(-0.02, 0.02, 401)
    for name, colour in (("tile", "tab:blue"), ("carpet", "tab:green"), ("wet", "tab:cyan")):
        mu = SURFACES[name].mu * normal_load_n
        f = np.where(np.abs(s) < 1e-12, 0.0, mu * np.sign(s))
        ax.plot(s * 1e3, f, color=colour, lw=2, label=f"traction limit, {name} (mu N = {mu:.1f} N)")
        ax.plot([0, 0], [-mu, mu], color=colour, lw=2, alpha=0.4)
    rm = SURFACES["carpet"].roller_mu * normal_load_n
    ax.plot(s * 1e3, -rm * np.clip(s * 1e3, -1, 1), color="0.3", ls="--",
            label=f"roller drag across, carpet ({rm:.2f} N)")
    ax.set_xlabel("slip speed (mm/s): rim minus contact point")
    ax.set_ylabel("force on the floor contact (N)")
    ax.set_title("one wheel: no slip below the limit, Coulomb sliding above")
    top = max(SURFACES[n].mu for n in ("tile", "carpet", "wet")) * normal_load_n
    ax.set_ylim(-1.15 * top, 1.9 * top)                 # headroom for the legend
    ax.legend(fontsize=7, loc="upper left", framealpha=0.9)
    return ax


def plot_pull_out_curve(drive: DriveParams | None = None, params: RobotParams | None = None,
                        ax=None):
    """The motors' pull-out torque against step rate, with f_max and the start's demand."""
    d, p = drive or DriveParams(), params or RobotParams()
    ax = get_ax(ax)
    f = np.linspace(0, 1.3 * p.max_step_rate_hz, 300)
    ax.plot(f, d.pull_out_torque_n_m(f), color="tab:purple", lw=2,
            label="pull-out torque T_po(f) (motor side)")
    ax.axvline(p.max_step_rate_hz, color="0.4", ls=":", lw=1)
    ax.text(p.max_step_rate_hz, d.holding_torque_n_m * 1.02, " f_max = 7872 steps/s",
            fontsize=8, va="bottom")
    # torque a rectangular start needs: reach the wheel rate within 2 steps of lag
    j = d.wheel_inertia_total_kg_m2(p)
    w = p.max_wheel_rate_rad_s
    lag = 2.0 / p.steps_per_wheel_rad
    need = j * w * w / (2 * lag) / (d.gear_efficiency * p.gear_ratio)
    ax.axhline(need, color="tab:red", ls="--", lw=1.2,
               label=f"rectangular start from rest needs {need:.2f} N m")
    ax.set_xlabel("commanded step rate (steps/s)")
    ax.set_ylabel("torque (N m)")
    ax.set_ylim(0, d.holding_torque_n_m * 1.15)
    ax.set_title("the motor model: a datasheet-like pull-out curve")
    ax.legend(fontsize=7, loc="lower left")
    return ax


def plot_lost_steps(holding_torque_n_m: float = 0.02, ax=None):
    """Steps sent minus steps turned, per wheel, when the motors are too weak: the lost steps.

    The lag jumps by whole electrical periods (4 steps) where the rotor slips a pole.
    """
    ax = get_ax(ax)
    sim = PhysicsSimulator(None, drive=DriveParams(holding_torque_n_m=holding_torque_n_m),
                           floor=Floor.uniform(1.0))
    sim.move(kin.move_increments(np.array([0.4, 0.0])))
    sim.drive([0.0, 0.0, 0.0], 0.5)
    log, plog = sim.log, sim.physics_log
    s = sim.params.steps_per_wheel_rad
    lag = log.commanded_steps - plog.wheel_angle_rad * s
    styles = (("tab:blue", "-", 3.0), ("tab:orange", "-", 1.5), ("tab:green", "--", 1.5))
    for i, (colour, ls, lw) in enumerate(styles):    # wheels 1 and 3 mirror each other here
        lost = int(sim.lost_steps[i])  # signed like the command: < 0 on a wheel turning back
        ax.step(plog.time_s, lag[:, i], where="post", color=colour, ls=ls, lw=lw,
                label=f"wheel {i + 1}: {abs(lost)} steps lost"
                      + (" (turning backwards)" if lost < 0 else ""))
    ax.axhline(0, color="0.5", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("steps sent - steps turned")
    ax.set_title(f"a weak motor ({holding_torque_n_m} N m) loses steps at the start")
    ax.legend(fontsize=7)
    return ax


@register("physics_model",
          caption="The sandbox's wheel and motor: the Coulomb traction limit per floor, the "
                  "pull-out torque curve against step rate, and steps lost by a weak motor.")
def fig_model():
    """Traction law, pull-out curve, lost steps."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    plot_traction_law(ax=axes[0])
    plot_pull_out_curve(ax=axes[1])
    plot_lost_steps(ax=axes[2])
    fig.tight_layout()
    return fig


# -- slip ----------------------------------------------------------------------------

def plot_slip_history(sim: PhysicsSimulator, ax=None, label: str = "", per_wheel: bool = True):
    """Cumulative slip (mm of rim that did not become motion) against time."""
    ax = get_ax(ax)
    log = sim.physics_log
    if per_wheel:
        for i in range(3):
            ax.plot(log.time_s, log.slip_m[:, i] * 1e3, lw=1.5,
                    label=f"{label} wheel {i + 1}".strip())
    else:
        ax.plot(log.time_s, log.slip_m.sum(axis=1) * 1e3, lw=2, label=label or "all wheels")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cumulative slip (mm)")
    return ax


@register("physics_slip_profiles",
          caption="A 0.6 m relative move on a floor of friction 0.3: the paper's rectangular "
                  "profile slips at the start and at the stop; a trapezoidal one does not.")
def fig_slip_profiles():
    """Slip of the rectangular and trapezoidal profiles over time."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, sim in slip_profiles().items():
        plot_slip_history(sim, ax=ax, label=name, per_wheel=False)
    ax.set_title("slip of one move, mu = 0.3")
    ax.legend(fontsize=8)
    return fig


# -- the paper's mission -------------------------------------------------------------------

def plot_paths(runs: dict, ax=None, zoom: tuple | None = None):
    """True paths of missions (``{name: (MissionResult, simulator)}``) over the wet patch."""
    from .guidance import plot_route_map

    ax = plot_route_map(load_paper_map(), ax=ax, view_at=None, arrow_m=0.3)
    patch = np.array(WET_PATCH + (WET_PATCH[0],))
    ax.fill(patch[:, 0], patch[:, 1], color="tab:cyan", alpha=0.25, label="wet patch (mu 0.1)")
    styles = ("0.3", "tab:blue", "tab:green", "tab:red")
    for (name, (result, _)), colour in zip(runs.items(), styles, strict=False):
        xy = result.truth_pose_world[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=1.3,
                label=f"{name}: {'reached' if result.reached else result.reason}, "
                      f"{1e3 * result.final_position_error_m:.2f} mm")
    if zoom is not None:
        (x0, x1), (y0, y1) = zoom
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
    ax.legend(fontsize=7, loc="upper left")
    return ax


@register("physics_mission_floors",
          caption="The paper's mission 2 -> 1 -> 6 -> 7 with the camera in the loop on the "
                  "kinematic ideal, tile, carpet and tile with a wet patch; right: slip per "
                  "wheel over time across the wet patch.")
def fig_mission_floors():
    """Paths on the floors and the wet run's slip history."""
    runs = mission_on_floors()
    fig, axes = plt.subplots(1, 2, figsize=(14, 6))
    plot_paths(runs, ax=axes[0])
    axes[0].set_title("true paths (the lines overlap: guidance servos the slip out)")
    result, sim = runs["tile + wet patch"]
    plot_slip_history(sim, ax=axes[1], label="wet patch:")
    _, tile = runs["tile"]
    plot_slip_history(tile, ax=axes[1], label="tile only, all three wheels", per_wheel=False)
    axes[1].set_title("cumulative slip per wheel")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    return fig


# -- the design chart ----------------------------------------------------------------------

def _series(cells):
    out: dict[tuple, list] = {}
    for c in cells:
        out.setdefault((c.floor, c.imperfection, c.level, c.profile), []).append(c)
    return out


def _series_label(key) -> str:
    floor, kind, level, profile = key
    base = Floor.preset(floor).base
    where = f"{floor} (mu {base.mu:g})" if base.drift == 0 else (
        f"{floor} (pile drift {100 * base.drift:g} % along "
        f"{math.degrees(base.drift_direction_rad):g} deg)")
    what = {"none": "ideal robot", "radius": f"radius error +-{100 * level:g} %",
            "mounting": f"mounting error +-{math.degrees(level):.2f} deg",
            "payload": f"payload {level:g} kg off-centre",
            "drift": f"pile drift {100 * level:g} % in a random direction",
            "friction": "ideal robot"}[kind]
    if kind == "drift":
        where = floor
    elif kind == "friction":
        where = f"{floor} at mu {level:g}"
    start = "abrupt start" if profile == "rectangular" else "trapezoidal start"
    return f"{where}, {what}, {start}"


def _styles(keys):
    """One colour per (floor, imperfection, level); the trapezoidal start dashed and hollow."""
    groups = list(dict.fromkeys(k[:3] for k in keys))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return {k: (cycle[groups.index(k[:3]) % len(cycle)],
                "-" if k[3] == "rectangular" else "--") for k in keys}


def plot_acquisition(cells, ax=None):
    """Share of legs that acquire the next card against leg length, with Wilson 95 % intervals.

    Series are drawn in the order of ``cells``; a trapezoidal start is dashed.
    """
    ax = get_ax(ax)
    series = list(_series(cells).items())
    styles = _styles([k for k, _ in series])
    for k, (key, cs) in enumerate(series):
        cs = sorted(cs, key=lambda c: c.leg_m)
        x = np.array([c.leg_m for c in cs]) + 0.04 * (k - (len(series) - 1) / 2)
        rate = np.array([c.rate for c in cs])
        err = np.array([[c.rate - c.low for c in cs], [c.high - c.rate for c in cs]])
        colour, ls = styles[key]
        ax.errorbar(x, rate, yerr=err, marker="o", ms=4, capsize=2, lw=1.2, color=colour,
                    ls=ls, mfc="white" if ls == "--" else colour, label=_series_label(key))
    ax.set_xlabel("distance between cards (m)")
    ax.set_ylabel("legs that acquire the next card")
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=7, loc="lower left")
    return ax


def _heading_sigma_rad() -> float:
    """The legs' default start heading error (:class:`ceilnav.experiments.legs.LegSpec`)."""
    return LegSpec(1.0).heading_sigma_rad


def plot_spacing_chart(cells, required: float, ax=None, heading_sigma_rad=None):
    """The design chart: the longest spacing whose lower confidence bound is >= ``required``.

    The analytic open-loop model of notebook 04 (``openloop.max_leg_length_m``) is drawn
    for the heading errors that 2.33 and 3 standard deviations of the trials' heading
    error reach (one leg in 100 and in 370 is worse). Bars in the order of ``cells``;
    a trapezoidal start is hatched.
    """
    ax = get_ax(ax)
    series = list(_series(cells).items())
    styles = _styles([k for k, _ in series])
    labels = [_series_label(k) for k, _ in series]
    values = [max_spacing_m(s, required) for _, s in series]
    longest = [max(c.leg_m for c in s) for _, s in series]
    y = np.arange(len(series))
    for yi, (key, _), v in zip(y, series, values, strict=True):
        colour, ls = styles[key]
        ax.barh(yi, v, color=colour, alpha=0.7, hatch="//" if ls == "--" else None,
                edgecolor="white")
    for yi, v, top in zip(y, values, longest, strict=True):
        text = f">= {v:g} m (longest tested)" if v >= top else f"{v:g} m"
        ax.text(v + 0.05, yi, text, va="center", fontsize=8)
    sigma = heading_sigma_rad or _heading_sigma_rad()
    for z, ls in ((2.33, "--"), (3.0, ":")):
        L = float(openloop.max_leg_length_m(z * sigma))
        ax.axvline(L, color="tab:red", ls=ls, lw=1.2,
                   label=f"open-loop model, heading error {math.degrees(z * sigma):.2f} deg: "
                         f"{L:.2f} m")
    ax.set_yticks(y, labels, fontsize=8)
    ax.set_xlim(0, 1.35 * max(longest))
    ax.set_xlabel(f"longest spacing with >= {100 * required:g} % of legs acquiring the next card "
                  "(95 % lower bound, m)")
    ax.set_ylim(len(series) + 0.4, -0.6)           # top down, a free row for the legend
    ax.legend(fontsize=7, loc="lower right")
    return ax


#: Titles of the design chart's rows, per panel of the study.
PANEL_TITLES = {
    "imperfections": "the robot and the floor",
    "friction and profile": f"friction and the leg's start (trapezoidal: "
                            f"{TRAPEZOIDAL.accel_m_s2:g} m/s^2)",
}


def spacing_chart_figure(cells, required: float):
    """The landmark-spacing design chart of ``cells`` (one row per panel of the study)."""
    panels = list(SPACING_STUDY["panels"])
    fig, axes = plt.subplots(len(panels), 2, figsize=(16, 5.5 * len(panels)),
                             gridspec_kw={"width_ratios": (1, 1.1)})
    fig.suptitle(f"pure landmark guidance, the paper's camera and V, heading error N(0, "
                 f"{math.degrees(_heading_sigma_rad()):.1f} deg) left by the "
                 f"last card; {cells[0].n} legs per point", fontsize=11)
    for row, panel in zip(axes, panels, strict=True):
        mine = panel_cells(cells, panel)
        plot_acquisition(mine, ax=row[0])
        row[0].set_title(f"acquisition: {PANEL_TITLES[panel]}", fontsize=9)
        plot_spacing_chart(mine, required, ax=row[1])
        row[1].set_title(f"design chart: {PANEL_TITLES[panel].split(' (')[0]}", fontsize=10)
    fig.tight_layout()
    return fig


def spacing_records_cells(records: dict) -> list[AcquisitionCell]:
    """The :class:`ceilnav.experiments.legs.AcquisitionCell` list of the study's records."""
    return [AcquisitionCell(**c) for c in records["cells"]]


@register("physics_spacing_chart",
          caption="How far apart may the cards be? Left: share of open-loop legs that acquire "
                  "the next card (Wilson 95 % intervals); right: the longest spacing whose lower "
                  "bound meets the requirement, with the analytic open-loop model. Top: per "
                  "floor and imperfection; bottom: per friction coefficient, with the paper's "
                  "abrupt leg start and a trapezoidal one.")
def fig_spacing_chart(data_dir=None):
    """:func:`spacing_chart_figure` of the committed results (``figures/data/``)."""
    from ..results import load_study

    records = load_study("physics_spacing_chart", data_dir).records
    return spacing_chart_figure(spacing_records_cells(records), records["required"])
