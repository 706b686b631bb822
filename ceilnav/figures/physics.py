"""Figures of the physics sandbox (notebook 05): the wheel and motor model, slip, the paper's
mission on real floors, and the landmark-spacing design chart.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from .. import kinematics as kin
from ..experiments.legs import SPACING_STUDY, TRAPEZOIDAL, LegSpec, panel_series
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
    "RATE_FLOOR",
    "plot_failure_curve",
    "format_failure_axes",
    "plot_spacings",
    "plot_spacing_curves",
    "spacing_chart_figure",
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
    """A synchronous drive's pull-out torque against step rate (default the idealised
    :meth:`DriveParams.synchronous`), with f_max and what a rectangular start needs of it,
    beside the default servo's torque-speed line (:class:`ServoParams`' datasheet motor).
    """
    d, p = drive or DriveParams.synchronous(), params or RobotParams()
    servo = DriveParams().servo
    ax = get_ax(ax)
    f = np.linspace(0, 1.3 * p.max_step_rate_hz, 300)
    ax.plot(f, d.pull_out_torque_n_m(f), color="tab:purple", lw=2,
            label="synchronous drive: pull-out torque T_po(f) (motor side)")
    no_load_hz = servo.no_load_speed_rpm / 60.0 * p.steps_per_motor_rev
    ax.plot(f, servo.stall_torque_n_m * np.clip(1.0 - f / no_load_hz, 0.0, None),
            color="tab:green", lw=1.5,
            label=f"default servo: torque-speed line ({servo.stall_torque_n_m:.3f} N m stall)")
    ax.axvline(p.max_step_rate_hz, color="0.4", ls=":", lw=1)
    top = max(d.holding_torque_n_m, servo.stall_torque_n_m)
    ax.text(p.max_step_rate_hz, top * 1.02, " f_max = 7872 steps/s", fontsize=8, va="bottom")
    # torque a rectangular start needs: reach the wheel rate within 2 steps of lag
    j = d.wheel_inertia_total_kg_m2(p)
    w = p.max_wheel_rate_rad_s
    lag = 2.0 / p.steps_per_wheel_rad
    need = j * w * w / (2 * lag) / (d.gear_efficiency * p.gear_ratio)
    ax.axhline(need, color="tab:red", ls="--", lw=1.2,
               label=f"its rectangular start from rest needs {need:.2f} N m")
    ax.set_xlabel("commanded step rate (steps/s)")
    ax.set_ylabel("torque (N m)")
    ax.set_ylim(0, top * 1.15)
    ax.set_title("the motors: a synchronous drive's pull-out curve, the servo's line")
    ax.legend(fontsize=7, loc="lower left")
    return ax


def plot_lost_steps(holding_torque_n_m: float = 0.02, ax=None):
    """Steps sent minus steps turned, per wheel, when the motors are too weak: the lost steps.

    The lag jumps by whole electrical periods (4 steps) where the rotor slips a pole.
    """
    ax = get_ax(ax)
    weak = DriveParams.synchronous(holding_torque_n_m=holding_torque_n_m)
    sim = PhysicsSimulator(None, drive=weak,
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

#: Where a failure rate of 0 is drawn on the charts' log axis, and the axis' range.
RATE_FLOOR = 1e-4
#: The styles of the required rates' lines and spacings: 1 % solid, 0.1 % dashed.
_REQUIRED_STYLE = {0.01: ("-", "o"), 0.001: ("--", "v")}


def _required_style(required: float) -> tuple[str, str]:
    return _REQUIRED_STYLE.get(round(required, 6), (":", "s"))


def plot_failure_curve(curve: dict, ax=None, *, color="C0", ls="-", label: str = "",
                       band: bool = True):
    """One failure curve (:func:`ceilnav.experiments.legs.curve_record`) on a log axis.

    The failure rate per spacing tested (zero drawn at :data:`RATE_FLOOR`, hollow),
    its Wilson interval as a band, and the fitted monotone curve over the spacings
    tested.
    """
    from ..experiments.legs import curve_from_record

    ax = get_ax(ax)
    c = curve_from_record(curve)
    legs = np.array([r.leg_m for r in c.rates])
    rate = np.array([r.rate for r in c.rates])
    if band:
        ax.fill_between(legs, np.maximum([r.low for r in c.rates], RATE_FLOOR),
                        np.maximum([r.high for r in c.rates], RATE_FLOOR), color=color,
                        alpha=0.15, lw=0)
    x = np.linspace(legs.min(), legs.max(), 200)
    ax.plot(x, np.maximum(c.fit.rate_at(x), RATE_FLOOR), color=color, ls=ls, lw=1.4,
            label=label or None)
    seen = rate > 0
    ax.plot(legs[seen], rate[seen], "o", color=color, ms=3.5)
    ax.plot(legs[~seen], np.full((~seen).sum(), RATE_FLOOR), "o", color=color, ms=3.5,
            mfc="white")
    return ax


def format_failure_axes(ax, required=(0.01, 0.001), title: str = ""):
    """Log failure-rate axis from :data:`RATE_FLOOR` to 1, with the required rates' lines."""
    ax.set_yscale("log")
    ax.set_ylim(0.7 * RATE_FLOOR, 1.0)
    for r in required:
        ax.axhline(r, color="0.25", lw=0.9, ls=_required_style(r)[0])
        ax.text(ax.get_xlim()[0], r, f" {100 * r:g} %", va="bottom", fontsize=7, color="0.25")
    ax.set_xlabel("distance between cards (m)")
    ax.set_ylabel("legs that miss the next card")
    if title:
        ax.set_title(title, fontsize=9)
    return ax


def plot_spacings(rows, ax=None, required=(0.01, 0.001)):
    """The design chart: the spacing for each required failure rate with its interval.

    ``rows`` is a list of ``(label, {direction: curve})``; per row a point per
    direction and required rate (1 % filled circles, 0.1 % triangles; the worst
    direction red, averaged blue), the bootstrap interval as an error bar; a
    spacing beyond the longest tested is drawn at it as an arrow.
    """
    from matplotlib.lines import Line2D

    ax = get_ax(ax)
    colours = {"worst": "tab:red", "averaged": "tab:blue"}
    top, shown = 0.0, {}
    for yi, (_label, per) in enumerate(rows):
        for d, (direction, curve) in enumerate(per.items()):
            hi_t = max(r["leg_m"] for r in curve["rates"])
            top = max(top, hi_t)
            colour = colours.get(direction, "0.3")
            for k, s in enumerate(curve["spacings"]):
                v, lo, hi = (math.inf if s[f] is None else s[f] for f in ("leg_m", "low", "high"))
                y = yi + 0.36 * (d - 0.5) + 0.12 * (k - 0.5)
                marker = _required_style(s["required"])[1]
                fill = colour if k == 0 else "white"
                shown[(direction, s["required"])] = (colour, marker, fill)
                if v > hi_t:
                    ax.plot(hi_t, y, ">", color=colour, ms=6, mfc="white")
                    continue
                ax.errorbar(v, y, xerr=[[v - min(lo, v)], [min(hi, hi_t) - v]], fmt=marker,
                            color=colour, ms=5, capsize=2, lw=1.1, mfc=fill)
    handles = [Line2D([], [], color=c, marker=mk, mfc=f, ls="none",
                      label=f"{d}, {100 * r:g} % failure") for (d, r), (c, mk, f) in shown.items()]
    handles.append(Line2D([], [], color="0.3", marker=">", mfc="white", ls="none",
                          label="beyond the longest spacing tested"))
    ax.set_yticks(np.arange(len(rows)), [label for label, _ in rows], fontsize=7)
    ax.set_xlim(0, 1.05 * top)
    ax.set_ylim(len(rows) - 0.4, -0.6)
    ax.set_xlabel("longest spacing for the required leg failure rate (m, 95 % intervals)",
                  fontsize=8)
    # under the axes: inside, it covered the rows whose spacings are short (carpet's)
    ax.legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1),
              ncol=3)
    return ax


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
    """One colour per (floor, imperfection, level); the trapezoidal start dashed."""
    groups = list(dict.fromkeys(k[:3] for k in keys))
    cycle = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    return {k: (cycle[groups.index(k[:3]) % len(cycle)],
                "-" if k[3] == "rectangular" else "--") for k in keys}


def _heading_sigma_rad() -> float:
    """The legs' default start heading error (:class:`ceilnav.experiments.legs.LegSpec`)."""
    return LegSpec(1.0).heading_sigma_rad


def _by_series(entries) -> dict:
    """``{(floor, imperfection, level, profile): {direction: curve}}`` of series entries."""
    out: dict = {}
    for e in entries:
        key = (e["floor"], e["imperfection"], e["level"], e["profile"])
        out.setdefault(key, {})[e["direction"]] = e["curve"]
    return out


def plot_spacing_curves(entries, direction: str, ax=None, required=(0.01, 0.001),
                        analytic: bool = True):
    """Failure rate against spacing of one direction, one curve per series of ``entries``.

    With ``analytic`` the analytic model
    (:func:`ceilnav.experiments.legs.acquisition_failure`: exact corners, the start
    card's heading error alone, no physics) is drawn for the ideal robot.
    """
    from ..experiments.legs import DIRECTIONS, acquisition_failure_curve

    ax = get_ax(ax)
    series = _by_series(entries)
    styles = _styles(list(series))
    top = 2.0
    for key, per in series.items():
        colour, ls = styles[key]
        plot_failure_curve(per[direction], ax=ax, color=colour, ls=ls, label=_series_label(key),
                           band=ls == "-")
        top = max(top, max(r["leg_m"] for r in per[direction]["rates"]))
    if analytic:
        x = np.linspace(2.0, top, 9)     # 90 directions averaged: within 5 % of 180, 5x faster
        y = acquisition_failure_curve(x, _heading_sigma_rad(), DIRECTIONS[direction],
                                      symbol=SPACING_STUDY["cases"].target_symbol, n_angle=90)
        ax.plot(x, np.maximum(y, RATE_FLOOR), color="k", ls=":", lw=1.2,
                label="analytic model, ideal robot (no physics)")
    format_failure_axes(ax, required)
    # under the axes: inside, it covered the steep curves (carpet, radius and mounting errors)
    ax.legend(fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2)
    return ax


#: Titles of the design chart's rows, per panel of the study.
PANEL_TITLES = {
    "imperfections": "the robot and the floor",
    "friction and profile": f"friction and the leg's start (trapezoidal: "
                            f"{TRAPEZOIDAL.accel_m_s2:g} m/s^2, dashed)",
}


def spacing_chart_figure(records: dict):
    """The landmark-spacing design chart of the study's records (one row per panel):
    failure rate against spacing in the worst direction and averaged, and the spacings
    for the required rates.
    """
    from ..experiments.legs import DIRECTIONS

    panels = [p for p in SPACING_STUDY["panels"] if panel_series(records, p)]
    fig, axes = plt.subplots(len(panels), 3, figsize=(20, 7.0 * len(panels)), squeeze=False,
                             gridspec_kw={"width_ratios": (1, 1, 0.9)})
    n = [sum(r["n"] for r in e["curve"]["rates"]) for e in records["series"]]
    fig.suptitle(f"pure landmark guidance, the paper's camera and V, heading error N(0, "
                 f"{math.degrees(_heading_sigma_rad()):.1f} deg) left by the last card; "
                 f"{min(n)}-{max(n)} legs per curve", fontsize=11)
    required = records["required"]
    for row, panel in zip(axes, panels, strict=True):
        mine = panel_series(records, panel)
        for ax, direction in zip(row[:2], DIRECTIONS, strict=False):
            plot_spacing_curves(mine, direction, ax=ax, required=required,
                                analytic=panel == "imperfections")
            ax.set_title(f"{PANEL_TITLES[panel]}: {direction} travel direction", fontsize=9)
        rows = [(_series_label(k), per) for k, per in _by_series(mine).items()]
        plot_spacings(rows, ax=row[2], required=required)
        row[2].set_title(f"design chart: {PANEL_TITLES[panel].split(' (')[0]}", fontsize=10)
    fig.tight_layout()
    return fig


@register("physics_spacing_chart",
          caption="How far apart may the cards be? Left and middle: the share of open-loop legs "
                  "that miss the next card against spacing (Wilson 95 % bands, the fitted "
                  "monotone curve, legs added near the 1 % and 0.1 % crossings), in the worst "
                  "travel direction and averaged over directions; right: the spacing for 1 % "
                  "and 0.1 % failure with bootstrap intervals. Top: per floor and "
                  "imperfection, with the analytic model; bottom: per friction coefficient, "
                  "with the paper's abrupt leg start and a trapezoidal one.")
def fig_spacing_chart(data_dir=None):
    """:func:`spacing_chart_figure` of the committed results (``figures/data/``)."""
    from ..results import load_study

    return spacing_chart_figure(load_study("physics_spacing_chart", data_dir).records)
