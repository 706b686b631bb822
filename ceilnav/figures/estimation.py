"""Figures of the EKF study: covariance along a mission, NEES/NIS, leg success, the
per-method design chart.

Plot helpers take ``ax=None`` (a new axes when missing) and return the axes; the
registered generators build whole figures from seeded runs, and the design chart
from its committed results file (:mod:`ceilnav.results`, study
``estimation_method_chart``), never by re-running its study.
"""

from __future__ import annotations

import functools
import math
from functools import lru_cache

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Ellipse
from scipy.stats import chi2

from ..experiments.legs import METHODS, method_setup, sweep_label, wilson_interval
from ..plotting import get_ax
from . import register
from .physics import format_failure_axes, plot_failure_curve, plot_spacings

__all__ = ["ELLIPSE_SCALE", "CONSISTENCY_RUNS", "ekf_mission_result",
           "consistency_runs", "plot_covariance_ellipses", "plot_nees", "plot_nis",
           "plot_leg_success", "plot_method_curves", "plot_method_spacing",
           "plot_method_sweeps", "method_chart_figure"]

#: Ellipses are drawn this many times larger than their 3-sigma size (mm on a metre map).
ELLIPSE_SCALE = 50.0
#: Monte Carlo runs behind the registered consistency figure.
CONSISTENCY_RUNS = 12


@lru_cache(maxsize=2)
def ekf_mission_result(seed: int = 0):
    """The paper's mission 2 -> 7 in the physics sandbox, EKF with gyro, steering to cards."""
    from ..mission import run_mission
    from ..routemap import load_paper_map
    from ..sim.physics import PhysicsSimulator

    sensors, est, gp = method_setup("ekf+gyro")
    res = run_mission(load_paper_map(), "2", "7", seed=seed, estimator=est, guidance=gp,
                      simulator=functools.partial(PhysicsSimulator, sensors=sensors))
    return res


@lru_cache(maxsize=4)
def consistency_runs(n_runs: int = CONSISTENCY_RUNS, gyro: bool = False):
    """Seeded NEES/NIS runs of :func:`ceilnav.experiments.ekf.consistency_run` (seeds 0..n-1)."""
    from ..estimation import EkfParams
    from ..experiments.ekf import consistency_run
    from ..sim.sensors import Gyro

    ep = EkfParams(wheel_noise_rad_rtrad=0.02, start_stop_slip_rad=0.0, fb_noise_m=5e-4,
                   card_install_sd_rad=0.0)
    return tuple(consistency_run(s, ep, Gyro() if gyro else None) for s in range(n_runs))


def plot_covariance_ellipses(result, ax=None, every: int = 12, scale: float = ELLIPSE_SCALE):
    """True path, estimate and 3-sigma position ellipses (x ``scale``) along a mission."""
    ax = get_ax(ax)
    log = result.guidance.log
    est = result.estimate_pose_world
    ax.plot(result.truth_pose_world[:, 0], result.truth_pose_world[:, 1], color="0.3", lw=1.2,
            label="true path")
    ax.plot(est[:, 0], est[:, 1], color="C0", lw=0.8, ls="--", label="EKF estimate")
    first = True
    for k in range(0, len(log.t_s), every):
        cov = log.covariance_est[k, :2, :2]
        if not (log.localised[k] and np.all(np.isfinite(cov))):
            continue
        w, v = np.linalg.eigh(cov)
        w = np.sqrt(np.maximum(w, 0.0)) * 3.0 * scale
        ang = math.degrees(math.atan2(v[1, 1], v[0, 1]))
        ax.add_patch(Ellipse((est[k, 0], est[k, 1]), 2 * w[1], 2 * w[0], angle=ang,
                             fill=False, color="C3", lw=0.8,
                             label=f"3-sigma ellipse x {scale:g}" if first else None))
        first = False
    for lm in result.landmarks:
        ax.plot(lm.x_m, lm.y_m, "s", color="C1", ms=6)
        ax.annotate(lm.symbol, (lm.x_m, lm.y_m), textcoords="offset points", xytext=(6, 6))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(loc="best", fontsize=8)
    return ax


def plot_nees(runs, ax=None, dof: int = 3, label: str = ""):
    """Average NEES over the runs against time, with its two-sided 95 % chi-square band."""
    ax = get_ax(ax)
    nees = np.array([r.nees for r in runs])
    n = nees.shape[0]
    lo, hi = chi2.ppf([0.025, 0.975], n * dof) / n
    t = runs[0].t_s
    ax.plot(t, nees.mean(axis=0), lw=1.0, label=f"ANEES {label}".strip())
    ax.axhspan(lo, hi, color="0.85", zorder=0, label=f"95 % band ({n} runs, {dof} dof)")
    ax.axhline(dof, color="0.4", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("average NEES")
    ax.legend(loc="upper right", fontsize=8)
    return ax


def plot_nis(runs, ax=None, dof: int = 4):
    """Histogram of the accepted updates' NIS against the chi-square density of ``dof``."""
    ax = get_ax(ax)
    nis = np.concatenate([r.nis for r in runs])
    x = np.linspace(0, chi2.ppf(0.999, dof), 200)
    ax.hist(nis, bins=30, range=(0, x[-1]), density=True, color="C0", alpha=0.6,
            label=f"NIS of {len(nis)} card updates (mean {nis.mean():.2f})")
    ax.plot(x, chi2.pdf(x, dof), color="C3", label=f"chi-square, {dof} dof")
    ax.set_xlabel("NIS")
    ax.set_ylabel("density")
    ax.legend(loc="upper right", fontsize=8)
    return ax


def plot_leg_success(records, ax=None, confidence: float = 0.95):
    """Leg success rate against leg length, one curve per method, Wilson intervals."""
    ax = get_ax(ax)
    methods = list(dict.fromkeys(r["method"] for r in records))
    lengths = sorted({r["leg_m"] for r in records})
    for i, m in enumerate(methods):
        rate, lo, hi = [], [], []
        for L in lengths:
            ok = [r["reached"] for r in records if r["method"] == m and r["leg_m"] == L]
            a, b = wilson_interval(int(sum(ok)), len(ok), confidence)
            rate.append(sum(ok) / len(ok))
            lo.append(a)
            hi.append(b)
        x = np.array(lengths) + 0.02 * (i - (len(methods) - 1) / 2)
        ax.errorbar(x, rate, yerr=[np.subtract(rate, lo), np.subtract(hi, rate)], marker="o",
                    capsize=3, label=m)
    ax.set_xlabel("leg length (m)")
    ax.set_ylabel("share of legs that reach the next card")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(loc="lower left", fontsize=8)
    return ax


@register("estimation_covariance_ellipses",
          caption="EKF with gyro along the paper's mission in the physics sandbox")
def fig_covariance_ellipses():
    """The 3-sigma position ellipses (magnified) of the seeded EKF-aided mission."""
    fig, ax = plt.subplots(figsize=(7.0, 7.0))
    plot_covariance_ellipses(ekf_mission_result(0), ax=ax)
    ax.set_title("EKF + gyro, mission 2 -> 7 (physics sandbox, tile)")
    return fig


@register("estimation_consistency", caption="NEES and NIS of the EKF on the kinematic simulator")
def fig_consistency():
    """Average NEES (odometry, odometry + gyro) and the NIS histogram, seeded Monte Carlo."""
    fig, axes = plt.subplots(1, 3, figsize=(13.0, 4.0))
    for ax, gyro in zip(axes[:2], (False, True), strict=True):
        plot_nees(consistency_runs(CONSISTENCY_RUNS, gyro), ax=ax,
                  label="odometry + gyro" if gyro else "odometry")
        ax.set_title("ANEES, " + ("odometry + gyro" if gyro else "odometry only"))
    plot_nis(consistency_runs(CONSISTENCY_RUNS, False) + consistency_runs(CONSISTENCY_RUNS, True),
             ax=axes[2])
    axes[2].set_title("NIS of the accepted card updates")
    fig.tight_layout()
    return fig


# -- the per-method design chart --------------------------------------------------------
def _series_name(key: str) -> str:
    floor, kind, level = key.split("/")
    what = "ideal robot" if kind == "none" else f"{kind} +-{100 * float(level):g} %"
    return f"{floor}, {what}"


def plot_method_curves(results, key: str, direction: str, ax=None):
    """Failure rate against spacing of one chart series and direction, a curve per method."""
    ax = get_ax(ax)
    for i, m in enumerate(METHODS):
        plot_failure_curve(results["chart"][key][m][direction], ax=ax, color=f"C{i}", label=m)
    format_failure_axes(ax, results["required"])
    ax.legend(fontsize=7, loc="upper left", framealpha=0.9)
    return ax


def plot_method_spacing(results, key: str, ax=None):
    """The design chart of one series: per method the spacing for each required failure rate,
    worst direction and averaged, with intervals.
    """
    return plot_spacings([(m, results["chart"][key][m]) for m in METHODS], ax=ax,
                         required=results["required"])


def plot_method_sweeps(results, direction: str, ax=None):
    """Leg failure rate per sweep level and method in one direction, Wilson 95 % intervals."""
    ax = get_ax(ax)
    rows = [(kind, lv, row) for kind, levels in results["sweeps"].items()
            for lv, row in levels.items() if direction in row[METHODS[0]]]
    width = 0.8 / len(METHODS)
    for i, m in enumerate(METHODS):
        x = np.arange(len(rows)) + width * (i - (len(METHODS) - 1) / 2)
        cells = [row[m][direction] for _, _, row in rows]
        rate = np.array([100 * c["failed"] / c["n"] for c in cells])
        err = np.array([[r - 100 * c["low"] for r, c in zip(rate, cells, strict=True)],
                        [100 * c["high"] - r for r, c in zip(rate, cells, strict=True)]])
        ax.bar(x, rate, width=width, color=f"C{i}", label=m)
        ax.errorbar(x, rate, yerr=np.maximum(err, 0.0), fmt="none", ecolor="0.2", lw=0.8,
                    capsize=1.5)
    labels = [sweep_label(kind, lv, results["compass_field"]) for kind, lv, _ in rows]
    ax.set_xticks(np.arange(len(rows)), labels, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("legs that miss the next card (%)")
    ax.legend(fontsize=7, loc="upper left")
    return ax


def method_chart_figure(res: dict):
    """The design chart per method from the study's records (``method_results``' dict): per
    chart series the failure curves in the worst direction and averaged and the spacings for
    the required rates; per direction the sweeps' failure rates.
    """
    from ..experiments.legs import DIRECTIONS

    keys = list(res["chart"])
    swept = [d for d in DIRECTIONS
             if any(d in row[METHODS[0]] for lv in res["sweeps"].values() for row in lv.values())]
    mosaic = [[f"{k}|{d}" for d in DIRECTIONS] + [f"{k}|spacing"] for k in keys]
    mosaic += [[f"sweep|{d}"] * 3 for d in swept]
    fig, axes = plt.subplot_mosaic(mosaic, figsize=(18.0, 5.0 * len(mosaic)))
    for k in keys:
        for d in DIRECTIONS:
            plot_method_curves(res, k, d, ax=axes[f"{k}|{d}"])
            axes[f"{k}|{d}"].set_title(f"{_series_name(k)}, {d} travel direction", fontsize=9)
        plot_method_spacing(res, k, ax=axes[f"{k}|spacing"])
        axes[f"{k}|spacing"].set_title(f"design chart per method: {_series_name(k)}",
                                       fontsize=9)
    for d in swept:
        plot_method_sweeps(res, d, ax=axes[f"sweep|{d}"])
        axes[f"sweep|{d}"].set_title(f"{res['sweep_leg_m']:g} m legs, {res['sweep_trials']} "
                                     f"per level (compass: {res['compass_leg_m']:g} m, "
                                     f"{res['compass_trials']}), {d} travel direction: one "
                                     "imperfection at a time", fontsize=9)
    fig.tight_layout()
    return fig


@register("estimation_method_chart",
          caption="The design chart per guidance method: pure landmark guidance (paper) against "
                  "EKF-aided guidance with odometry, + gyro, + compass, on the same legs in the "
                  "batched physics sandbox: failure rate against spacing (worst travel "
                  "direction and averaged), the spacings for 1 % and 0.1 % failure, and the "
                  "failure rates of one imperfection at a time")
def fig_method_chart(data_dir=None):
    """:func:`method_chart_figure` of the committed results (``figures/data/``)."""
    from ..results import load_study

    return method_chart_figure(load_study("estimation_method_chart", data_dir).records)
