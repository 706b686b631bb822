"""The two leg studies behind the design charts: their settings, runs and summaries.

:data:`SPACING_STUDY` (notebook 05, ``figures/physics_spacing_chart.png``): the
paper's guidance over leg lengths, per floor, imperfection and start profile.
:data:`METHOD_STUDY` (notebook 06, ``figures/data/estimation_method_chart.json``): the
paper's guidance against the EKF-aided methods on the same legs. Every setting
(sizes, seeds, batch sizes, the case model) is a value of these dicts, so that a
re-run with other settings changes a parameter, not the code; the figures only draw.

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2, 5.2 and 6.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ...sim.floor import SURFACES
from ...validate import count
from .cases import SPACING_CASES, CaseModel, LegSpec
from .drive import METHODS
from .study import (
    LegBatch,
    acquisition_table,
    leg_batch,
    leg_specs,
    max_spacing_m,
    run_legs,
    wilson_interval,
)

__all__ = ["SPACING_STUDY", "spacing_series", "spacing_cells", "panel_cells", "ProfilePairs",
           "profile_pairs", "METHOD_STUDY", "method_results", "headline_table", "SWEEP_UNIT",
           "sweep_label"]

#: The study behind the landmark-spacing design chart, in two panels of series (floor,
#: imperfection, level, profile): what the robot and the floor add to the heading error
#: ("imperfections"), and what the friction does to the paper's abrupt leg start against a
#: trapezoidal one ("friction and profile": tile's own mu is 0.6, the wet patch's 0.1). Per
#: size: the leg lengths, the legs per cell and the required lower confidence bound. n legs
#: all acquired give a 95 % Wilson lower bound of n / (n + 3.84): 99 % needs 380 legs, 90 %
#: needs 35. "full" is the committed figure (``python -m ceilnav figures``), "ci" notebook
#: 05 under CI, "smoke" the figure test (the first series of each panel). The legs are the
#: paper's guidance on the cases of ``"cases"``, in batches of ``"batch"``.
SPACING_STUDY = {
    "panels": {
        "imperfections": (
            ("tile", "none", 0.0, "rectangular"), ("tile", "radius", 0.01, "rectangular"),
            ("tile", "mounting", 0.01, "rectangular"), ("tile", "payload", 5.0, "rectangular"),
            ("carpet", "none", 0.0, "rectangular"), ("carpet", "drift", 0.02, "rectangular")),
        "friction and profile": tuple(
            ("tile", "friction", mu, profile) if mu != SURFACES["tile"].mu
            else ("tile", "none", 0.0, profile)
            for mu in (0.1, 0.2, 0.3, 0.5, SURFACES["tile"].mu)
            for profile in ("rectangular", "trapezoidal")),
    },
    "sizes": {
        "full": {"legs_m": (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0), "trials": 400, "required": 0.99},
        "ci": {"legs_m": (2.0, 4.0, 6.0, 8.0), "trials": 40, "required": 0.90},
        "smoke": {"legs_m": (2.0, 6.0), "trials": 6, "required": 0.5},
    },
    "seed": 2016,
    "batch": 2000,
    "cases": SPACING_CASES,
}
#: Every series of the study once, panel by panel.
SPACING_STUDY["series"] = tuple(dict.fromkeys(
    s for panel in SPACING_STUDY["panels"].values() for s in panel))


def spacing_series(size: str = "full") -> tuple[tuple, ...]:
    """The series :func:`spacing_cells` runs at ``size`` (the smoke size: each panel's first)."""
    st = SPACING_STUDY
    if size not in st["sizes"]:
        raise ValueError(f"size must be one of {sorted(st['sizes'])}, got {size!r}")
    if size == "smoke":
        return tuple(panel[0] for panel in st["panels"].values())
    return st["series"]


def spacing_cells(size: str = "full", workers: int | None = None, progress: bool = False,
                  executor=None):
    """Run the design-chart study (:data:`SPACING_STUDY`) at ``size``; its acquisition cells.

    Each cell's ``profile`` and ``(floor, imperfection, level)`` say which series
    (and so which panel of :data:`SPACING_STUDY`) it belongs to.
    """
    st = SPACING_STUDY
    series = spacing_series(size)
    sz = st["sizes"][size]
    legs = []
    for floor, kind, level, profile in series:
        legs += leg_specs(sz["legs_m"], floors=(floor,), imperfections=((kind, level),),
                          trials=sz["trials"], profile=profile)
    records = run_legs(legs, ("paper",), seed=st["seed"], batch=st["batch"], model=st["cases"],
                       shared_cases=False, workers=workers, executor=executor,
                       progress=progress)["paper"]
    return acquisition_table(records)


def panel_cells(cells, panel: str) -> list:
    """The cells of one panel of :data:`SPACING_STUDY` (in the panel's series order)."""
    panels = SPACING_STUDY["panels"]
    if panel not in panels:
        raise ValueError(f"panel must be one of {sorted(panels)}, got {panel!r}")
    rank = {s: k for k, s in enumerate(panels[panel])}
    mine = [c for c in cells if (c.floor, c.imperfection, c.level, c.profile) in rank]
    return sorted(mine, key=lambda c: (rank[(c.floor, c.imperfection, c.level, c.profile)],
                                       c.leg_m))


@dataclass(frozen=True)
class ProfilePairs:
    """The same legs driven twice, with the paper's abrupt start and with a trapezoidal one.

    Every draw (heading error, directions, target) is shared, so the two differ
    only where the profiles differ: the leg's start. ``unexplained_m`` is the
    cross-track offset after ``L`` of travel that the drawn heading error does
    not explain, ``cross_track + L sin(delta)`` (a leg without slip drives
    straight along its wrong heading), i.e. what the start's slip turned the robot by.

    Attributes
    ----------
    config : LegSpec
        The rectangular cell (the trapezoidal one is the same with its profile).
    slip_m, unexplained_m : dict of str to numpy.ndarray
        Per profile, per leg: total slip of the three wheels; the unexplained offset.
    acquired : dict of str to int
        Legs that acquired the next card, per profile.
    """

    config: LegSpec
    slip_m: dict
    unexplained_m: dict
    acquired: dict


def profile_pairs(mu: float, leg_m: float = 6.0, n: int = 200, seed: int = 0) -> ProfilePairs:
    """Drive ``n`` legs of ``leg_m`` on tile of friction ``mu``, each with both profiles.

    References
    ----------
    Shih & Ku (2016), sections 4.1 and 5.2 (eq. 13: the rectangular profile).
    """
    count("n", n, 1, 20_000)
    slip, unexplained, acquired = {}, {}, {}
    spec = LegSpec(float(leg_m), "tile", "friction", float(mu))
    for profile in ("rectangular", "trapezoidal"):
        cfg = dataclasses.replace(spec, profile=profile)
        recs = leg_batch(LegBatch("paper", (cfg,) * n, None, SPACING_STUDY["cases"]),
                         np.random.default_rng(seed))   # the same draws
        slip[profile] = np.array([r.slip_m for r in recs])
        unexplained[profile] = np.array([r.cross_track_after_leg_m
                                         + leg_m * math.sin(r.heading_error_rad) for r in recs])
        acquired[profile] = sum(r.acquired for r in recs)
    return ProfilePairs(spec, slip, unexplained, acquired)


#: The per-method study: the design-chart series (floor, imperfection, level) over leg
#: lengths, and the sweeps (one imperfection over levels at one leg length), per size;
#: "compass" is a magnetic disturbance over the whole floor (rad) on an ideal robot.
#: The smaller sizes drive only the first level of each sweep. n legs all acquired give a
#: Wilson 95 % lower bound of n / (n + 3.84): 99 % needs 380.
#: "full" is the committed results file behind the figure and the docs' table
#: (``python -m ceilnav figures --recompute estimation_method_chart``), "ci" notebook 06
#: under CI, "smoke" the figure test. Batch j of the
#: legs draws its cases (``"cases"``) from the j-th child of ``"seed"`` for every method;
#: the compass sweep's legs from ``"seed" + 1``.
METHOD_STUDY = {
    "series": (("tile", "none", 0.0), ("tile", "radius", 0.01)),
    "sweeps": {"friction": ("tile", (0.3, 0.1)), "radius": ("tile", (0.01, 0.02)),
               "mounting": ("tile", (0.01, 0.02)), "drift": ("tile", (0.01, 0.02)),
               "payload": ("tile", (5.0, 10.0)),
               "compass": ("tile", (math.radians(2.0), math.radians(5.0)))},
    "sizes": {
        "full": {"legs_m": (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0), "trials": 400,
                 "required": 0.99, "sweep_leg_m": 4.0, "sweep_trials": 200},
        "ci": {"legs_m": (2.0, 3.0), "trials": 36, "required": 0.90,
               "sweep_leg_m": 2.5, "sweep_trials": 8},
        "smoke": {"legs_m": (2.0, 3.0), "trials": 4, "required": 0.5,
                  "sweep_leg_m": 2.0, "sweep_trials": 2},
    },
    "seed": 2026,
    "batch": 400,
    "cases": CaseModel(),
}


def method_results(size: str = "full", workers: int | None = None,
                   progress: bool = False, executor=None) -> dict:
    """Run :data:`METHOD_STUDY` at ``size``; a JSON-able summary.

    ``{"size", "trials", "required", "chart": {series: {method: {"cells": [...],
    "max_spacing_m"}}}, "sweeps": {kind: {level: {method: {...}}}}}``.
    """
    st = METHOD_STUDY
    if size not in st["sizes"]:
        raise ValueError(f"size must be one of {sorted(st['sizes'])}, got {size!r}")
    sz = st["sizes"][size]
    run = dict(seed=st["seed"], batch=st["batch"], workers=workers, executor=executor,
               progress=progress)
    legs = []
    for floor, kind, level in st["series"]:
        legs += leg_specs(sz["legs_m"], floors=(floor,), imperfections=((kind, level),),
                          trials=sz["trials"])
    n_chart = len(legs)
    sweeps = {k: (f, lv if size == "full" else lv[:1]) for k, (f, lv) in st["sweeps"].items()}
    for kind, (floor, levels) in sweeps.items():
        if kind != "compass":
            legs += leg_specs([sz["sweep_leg_m"]], floors=(floor,),
                              imperfections=tuple((kind, lv) for lv in levels),
                              trials=sz["sweep_trials"])
    recs = run_legs(legs, METHODS, model=st["cases"], **run)
    compass = {}
    for lv in sweeps["compass"][1]:
        legs_c = leg_specs([sz["sweep_leg_m"]], floors=(sweeps["compass"][0],),
                           trials=sz["sweep_trials"])
        compass[lv] = run_legs(legs_c, METHODS, model=dataclasses.replace(
            st["cases"], compass_offset_rad=lv), **{**run, "seed": st["seed"] + 1})
    out: dict = {"size": size, "trials": sz["trials"], "sweep_trials": sz["sweep_trials"],
                 "sweep_leg_m": sz["sweep_leg_m"], "required": sz["required"],
                 "chart": {}, "sweeps": {}}
    for floor, kind, level in st["series"]:
        key = f"{floor}/{kind}/{level:g}"
        out["chart"][key] = {}
        for m in METHODS:
            mine = [r for r in recs[m][:n_chart] if (r.config.floor, r.config.imperfection,
                                                     r.config.level) == (floor, kind, level)]
            cells = acquisition_table(mine)
            out["chart"][key][m] = {
                "cells": [{"leg_m": c.leg_m, "n": c.n, "acquired": c.acquired, "low": c.low,
                           "high": c.high} for c in cells],
                "max_spacing_m": max_spacing_m(cells, sz["required"])}
    for kind, (_floor, levels) in sweeps.items():
        out["sweeps"][kind] = {}
        for lv in levels:
            row = {}
            for m in METHODS:
                mine = (compass[lv][m] if kind == "compass" else
                        [r for r in recs[m][n_chart:]
                         if (r.config.imperfection, r.config.level) == (kind, lv)])
                ok = [r for r in mine if r.acquired]
                lo, hi = wilson_interval(len(ok), len(mine))
                row[m] = {"n": len(mine), "acquired": len(ok), "low": lo, "high": hi,
                          "cross_track_rms_m": float(np.sqrt(np.mean(
                              [r.cross_track_m ** 2 for r in mine]))),
                          "time_s": float(np.mean([r.time_s for r in ok])) if ok else math.nan,
                          "wheel_travel_m": (float(np.mean([r.wheel_travel_m for r in ok]))
                                             if ok else math.nan)}
            out["sweeps"][kind][f"{lv:g}"] = row
    return out


#: How each sweep's level is written in the table and the figure: format, scale.
SWEEP_UNIT = {"friction": ("mu = {}", 1.0), "radius": ("radius +-{} %", 100.0),
              "mounting": ("mounting +-{} deg", 180.0 / math.pi),
              "drift": ("drift {} %", 100.0), "payload": ("payload {} kg", 1.0),
              "compass": ("compass off by {} deg", 180.0 / math.pi)}


def sweep_label(kind: str, level) -> str:
    """How one sweep level is written (:data:`SWEEP_UNIT`), e.g. ``"mu = 0.3"``."""
    fmt, scale = SWEEP_UNIT[kind]
    return fmt.format(f"{float(level) * scale:.3g}")


def headline_table(results: dict) -> str:
    """The README's table: per method the longest spacing of each chart series, then per
    sweep level the share of legs that acquired the card and the rms cross-track error.
    """
    lines = []
    req = 100 * results["required"]
    head = "| | " + " | ".join(METHODS) + " |"
    lines += [head, "|---" * (len(METHODS) + 1) + "|"]
    for key, per in results["chart"].items():
        floor, kind, level = key.split("/")
        what = "ideal robot" if kind == "none" else f"{kind} +-{100 * float(level):g} %"
        tested = max(c["leg_m"] for c in per[METHODS[0]]["cells"])
        vals = []
        for m in METHODS:
            v = per[m]["max_spacing_m"]
            vals.append(f">= {v:g} m" if v >= tested else f"{v:g} m")
        lines.append(f"| longest spacing, {req:g} % (95 % lower bound), {floor}, {what} | "
                     + " | ".join(vals) + " |")
    for kind, levels in results["sweeps"].items():
        for lv, row in levels.items():
            name = sweep_label(kind, lv)
            vals = [f"{100 * row[m]['acquired'] / row[m]['n']:.1f} % "
                    f"({1e3 * row[m]['cross_track_rms_m']:.0f} mm)" for m in METHODS]
            lines.append(f"| {results['sweep_leg_m']:g} m legs, {name}: acquired "
                         f"(rms cross-track) | " + " | ".join(vals) + " |")
    n = results["trials"]
    lines.append(f"\n{n} legs per spacing, {results['sweep_trials']} per sweep level "
                 f"(size {results['size']!r}).")
    return "\n".join(lines)
