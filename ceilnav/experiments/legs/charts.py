"""The two leg studies behind the design charts: their settings, runs and summaries.

:data:`SPACING_STUDY` (notebook 05, ``figures/physics_spacing_chart.png``): the
paper's guidance over leg lengths, per floor, imperfection and start profile.
:data:`METHOD_STUDY` (notebook 06, ``figures/data/estimation_method_chart.json``): the
paper's guidance against the EKF-aided methods on the same legs.

Both report failure *rates*, not pass or fail at a grid: per series (and method),
per travel direction relative to the camera (:data:`DIRECTIONS`: the worst, along
the view's long axis, and averaged over a uniform direction; the robot does not
turn during a leg, so a real leg has one), the leg failure rate against spacing
with Wilson intervals, legs added where the fitted curve crosses the required
rates (:data:`REQUIRED`, 1 % and 0.1 %), the monotone fitted curve and the
spacing for each required rate with its bootstrap interval
(:func:`ceilnav.experiments.legs.adaptive_failure_curve`, one
:class:`CurveTask` per curve). Every setting (sizes, seeds, batch sizes, the case
model, the sampling) is a value of these dicts, so that a re-run with other
settings changes a parameter, not the code; the figures only draw.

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
from ...validate import count, study_size
from .acquisition import WORST_TRAVEL_RAD
from .cases import SPACING_CASES, CaseModel, LegSpec
from .drive import METHODS
from .rates import adaptive_failure_curve, curve_record, fast_path_sampler
from .study import LegBatch, leg_batch, leg_specs, run_legs, wilson_interval

__all__ = ["DIRECTIONS", "REQUIRED", "SPACING_STUDY", "spacing_series", "spacing_results",
           "panel_series", "CurveTask", "curve_trial", "ProfilePairs", "profile_pairs",
           "METHOD_STUDY", "method_results", "headline_table", "SWEEP_UNIT", "sweep_label",
           "spacing_text", "rate_text", "spacing_table"]

#: The travel directions a curve is given for (:class:`CaseModel` ``travel_rad``): the worst
#: for acquisition (along the image's 0.98 m axis) and averaged over a uniform direction.
DIRECTIONS = {"worst": WORST_TRAVEL_RAD, "averaged": None}
#: The leg failure rates whose spacing the studies read off their fitted curves.
REQUIRED = (0.01, 0.001)


def _curve_seed(root: int, *index: int) -> int:
    """The legs' seed of one curve: the same for every method (and start profile) of a series."""
    return int(np.random.SeedSequence([root, *index]).generate_state(1)[0])


@dataclass(frozen=True)
class CurveTask:
    """One failure curve: a method on one series in one travel direction (a trial of
    :func:`ceilnav.studies.run_trials`, :func:`curve_trial`).

    Attributes
    ----------
    method : str
        One of :data:`METHODS`.
    spec : dict
        The :class:`LegSpec` fields besides ``leg_m`` (``floor``, ``imperfection``,
        ``level``, ``profile``).
    model : CaseModel
        How the cases are drawn, ``travel_rad`` the direction.
    legs_m : tuple of float
        The spacings first driven.
    seed : int
        The legs' seed (:func:`fast_path_sampler`).
    sampling : dict
        :func:`adaptive_failure_curve`'s settings (``initial_legs``, ``near_legs``, ...).
    batch : int
        Robots driven together.
    """

    method: str
    spec: dict
    model: CaseModel
    legs_m: tuple
    seed: int
    sampling: dict
    batch: int


def curve_trial(task: CurveTask, rng: np.random.Generator) -> dict:
    """Drive one :class:`CurveTask` adaptively; its curve as JSON values (:func:`curve_record`).

    The legs come from ``task.seed``; ``rng`` draws the bootstrap of the spacings' intervals.
    """
    sample = fast_path_sampler(task.model, method=task.method, seed=task.seed,
                               batch=task.batch, **task.spec)
    curve = adaptive_failure_curve(sample, task.legs_m, required=REQUIRED, rng=rng,
                                   **task.sampling)
    return curve_record(curve)


def _run_curves(tasks: list, seed: int, workers, executor, progress) -> list[dict]:
    from ...studies import run_trials

    return run_trials(curve_trial, tasks, seed=seed, executor=executor, workers=workers,
                      progress=progress, chunk_size=1)  # curves differ in cost: one per task


def _sampling(sz: dict) -> dict:
    """The adaptive sampler's settings of one study size."""
    keys = ("initial_legs", "near_legs", "batch_legs", "window_m", "step_m", "max_rounds",
            "inside_only", "stop_rate", "n_boot")
    return {k: sz[k] for k in keys}


#: The study behind the landmark-spacing design chart, in two panels of series (floor,
#: imperfection, level, profile): what the robot and the floor add to the heading error
#: ("imperfections"), and what the friction does to the paper's abrupt leg start against a
#: trapezoidal one ("friction and profile": tile's own mu is 0.6, the wet patch's 0.1). Each
#: series is a failure curve per direction of :data:`DIRECTIONS`: ``"initial_legs"`` legs at
#: every spacing of ``"legs_m"``, then ``"batch_legs"`` more at a time at each fitted crossing
#: of :data:`REQUIRED` until ``"near_legs"`` (per required rate) lie within ``"window_m"``
#: of it (crossings on a ``"step_m"`` grid, at most ``"max_rounds"`` rounds; with
#: ``"inside_only"`` a crossing beyond the spacings tested gets no extra legs, and the grid is
#: driven shortest first, stopping after a spacing where ``"stop_rate"`` of the legs fail), the
#: crossings' intervals from ``"n_boot"`` bootstrap replicates. Legs on a drifting floor
#: (carpet) cost about 25-50x a leg on tile (no steady-state shortcut: every substep is
#: integrated), so sizes without ``"drifting"`` leave those series out. "full" is the
#: committed figure (``python -m ceilnav figures --recompute physics_spacing_chart --workers
#: 2``: 30 curves of 4,900-13,100 legs, 250,000 in all, at least 3,000 within 0.5 m of every
#: 1 % crossing; on one core about 1,600 legs/s on tile and 35-70 on carpet; measured once
#: at 1,581 s on 2 workers of this machine under a load of 7-12, about 650 s of CPU, so
#: about 5-6 min on 2 idle cores), "ci" notebook 05 under CI
#: (22 curves of at most 350 legs, no carpet: 8,000 legs, 10-30 s), "smoke" the figure test
#: (the first series of each panel, no adaptive legs).
#: The legs are the paper's guidance on the cases of ``"cases"``, in batches of up to
#: ``"batch"``; the two starts of one floor, imperfection and level drive the same legs.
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
        "full": {"legs_m": (2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 14.0), "initial_legs": 300,
                 "near_legs": (3000, 3000), "batch_legs": 1000, "window_m": 0.5,
                 "step_m": 0.25, "max_rounds": 8, "inside_only": True, "stop_rate": 0.5,
                 "n_boot": 1000, "drifting": True},
        "ci": {"legs_m": (2.0, 5.0, 8.0, 11.0, 14.0), "initial_legs": 30,
               "near_legs": (100, 100), "batch_legs": 100, "window_m": 0.5, "step_m": 0.5,
               "max_rounds": 1, "inside_only": True, "stop_rate": 0.5, "n_boot": 200,
               "drifting": False},
        "smoke": {"legs_m": (2.0, 6.0), "initial_legs": 6, "near_legs": (0, 0),
                  "batch_legs": 1, "window_m": 0.5, "step_m": 0.5, "max_rounds": 0,
                  "inside_only": True, "stop_rate": 0.5, "n_boot": 20, "drifting": True},
    },
    "seed": 2016,
    "batch": 2000,
    "cases": SPACING_CASES,
}
#: Every series of the study once, panel by panel.
SPACING_STUDY["series"] = tuple(dict.fromkeys(
    s for panel in SPACING_STUDY["panels"].values() for s in panel))


def spacing_series(size: str = "full") -> tuple[tuple, ...]:
    """The series :func:`spacing_results` runs at ``size`` (the smoke size: each panel's first)."""
    st = SPACING_STUDY
    sz = study_size(st["sizes"], size)
    if size == "smoke":
        return tuple(panel[0] for panel in st["panels"].values())
    if not sz["drifting"]:
        return tuple(s for s in st["series"] if not _drifting(s))
    return st["series"]


def _drifting(series: tuple) -> bool:
    """A series on a drifting floor (carpet): its legs are integrated substep by substep."""
    from ...sim.floor import Floor

    floor, kind = series[:2]
    return kind == "drift" or Floor.preset(floor).base.drift > 0.0


def spacing_results(size: str = "full", workers: int | None = None, progress: bool = False,
                    executor=None) -> dict:
    """Run the design-chart study (:data:`SPACING_STUDY`) at ``size``; a JSON-able summary.

    ``{"required": [...], "series": [{"floor", "imperfection", "level", "profile",
    "direction", "curve": curve_record}]}``, series by series, each in the order of
    :data:`DIRECTIONS`. Results depend on the study's settings, not on the executor
    or the worker count.
    """
    st = SPACING_STUDY
    sz = study_size(st["sizes"], size)
    series = spacing_series(size)
    groups = list(dict.fromkeys(s[:3] for s in series))
    tasks, keys = [], []
    for floor, kind, level, profile in series:
        for d, (direction, travel) in enumerate(DIRECTIONS.items()):
            tasks.append(CurveTask(
                "paper", {"floor": floor, "imperfection": kind, "level": float(level),
                          "profile": profile},
                dataclasses.replace(st["cases"], travel_rad=travel), tuple(sz["legs_m"]),
                _curve_seed(st["seed"], groups.index((floor, kind, level)), d),
                _sampling(sz), st["batch"]))
            keys.append((floor, kind, float(level), profile, direction))
    curves = _run_curves(tasks, st["seed"], workers, executor, progress)
    return {"required": list(REQUIRED), "series": [
        {"floor": f, "imperfection": k, "level": lv, "profile": p, "direction": d, "curve": c}
        for (f, k, lv, p, d), c in zip(keys, curves, strict=True)]}


def panel_series(records: dict, panel: str) -> list[dict]:
    """The series entries of one panel of :data:`SPACING_STUDY` in the study's records (in the
    panel's series order, each direction in the order of :data:`DIRECTIONS`).
    """
    panels = SPACING_STUDY["panels"]
    if panel not in panels:
        raise ValueError(f"panel must be one of {sorted(panels)}, got {panel!r}")
    rank = {s: k for k, s in enumerate(panels[panel])}
    order = list(DIRECTIONS)

    def key(e):
        return (e["floor"], e["imperfection"], e["level"], e["profile"])

    mine = [e for e in records["series"] if key(e) in rank]
    return sorted(mine, key=lambda e: (rank[key(e)], order.index(e["direction"])))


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


#: The per-method study: the design-chart series (floor, imperfection, level) as failure
#: curves per method and direction of :data:`DIRECTIONS` (sampled as in
#: :data:`SPACING_STUDY`; legs of one series and direction shared by the methods wherever they
#: are asked for the same spacing), and the sweeps: one imperfection over levels at one leg
#: length (``"sweep_leg_m"``, ``"sweep_trials"`` legs per level and direction of
#: ``"sweep_directions"``), reported as failure rates with Wilson intervals. The compass sweep
#: replaces the field ``"compass_sweep"[0]`` of the case model by each level of
#: ``"compass_sweep"[1]`` (rad) on an ideal robot on tile, with legs of its own length and
#: count (``"compass_leg_m"``, ``"compass_trials"``: at full size 300 legs of 9 m, past the
#: paper's 1 % spacing, so that a compass's effect shows as a rate with a tight interval).
#: A size runs the first ``"series"``
#: chart series; the smaller sizes drive only the first level of each sweep. "full" is the
#: committed results file behind the figure and the docs' table (``python -m ceilnav figures
#: --recompute estimation_method_chart --workers 2``).
#: Its cost: the EKF methods go frame by frame, on one core of this machine 130 legs/s of
#: 4 m and 30-60 of 8 m (the paper's 1,600), about 20-30 legs/s of 6-10 m on 2 shared,
#: loaded workers; since the sandbox's converged 1968 Hz substep and creep about 15 legs/s
#: of 6 m on one core in batches of 100, and far fewer in the adaptive sampler's small
#: batches. Full size: the ideal robot's series only (the radius and mounting errors are in
#: the sweeps), 8 curves of 500 legs on the grid plus, only where a crossing lies inside
#: 2-10 m, 3,000 near the 1 % crossing in batches of 1,000 (the 0.1 % spacing read off the
#: same fit, with its bootstrap interval), and the sweeps in the worst direction, 50 legs
#: per level: up to 30,000 EKF legs. Sampling 3,000 near the 0.1 % crossing as well, as
#: SPACING_STUDY does, or a second series (46,000 EKF legs) did not finish in
#: 30 min on 2 loaded cores. Small batches cost far more per leg
#: (16 legs of 6 m: 2.3 s of one core; of 10 m, with the failures' longer travel, 8 s), so
#: "ci", notebook 06 under CI, drives the first series at 2 and 6 m and the sweeps in the
#: worst direction only (about 45 s of one core, 25 s on 2 idle workers; 2 series took 460 s
#: on 2 workers of this machine under a load of 10); "smoke" (the figure test) one series.
#: Batch j of the sweep legs draws its cases (``"cases"``) from the j-th child of ``"seed"``
#: for every method; the compass sweep's legs from ``"seed" + 1``.
METHOD_STUDY = {
    "series": (("tile", "none", 0.0), ("tile", "radius", 0.01)),
    "sweeps": {"friction": ("tile", (0.3, 0.1)), "radius": ("tile", (0.01, 0.02)),
               "mounting": ("tile", (0.01, 0.02)), "drift": ("tile", (0.01, 0.02)),
               "payload": ("tile", (5.0, 10.0))},
    "compass_sweep": ("compass_field_sd_rad",
                      (0.0, math.radians(1.0), math.radians(3.0), math.radians(5.0))),
    "sizes": {
        "full": {"legs_m": (2.0, 4.0, 6.0, 8.0, 10.0), "initial_legs": 100,
                 "near_legs": (3000, 0), "batch_legs": 1000, "window_m": 0.5,
                 "step_m": 0.25, "max_rounds": 4, "inside_only": True, "stop_rate": 0.5,
                 "n_boot": 1000, "series": 1, "sweep_leg_m": 6.0, "sweep_trials": 50,
                 "compass_leg_m": 9.0, "compass_trials": 300, "sweep_directions": ("worst",)},
        "ci": {"legs_m": (2.0, 6.0), "initial_legs": 16, "near_legs": (0, 0),
               "batch_legs": 1, "window_m": 0.5, "step_m": 0.5, "max_rounds": 0,
               "inside_only": True, "stop_rate": 0.5, "n_boot": 100, "series": 1,
               "sweep_leg_m": 6.0, "sweep_trials": 8, "compass_leg_m": 6.0,
               "compass_trials": 8, "sweep_directions": ("worst",)},
        "smoke": {"legs_m": (2.0, 3.0), "initial_legs": 3, "near_legs": (0, 0),
                  "batch_legs": 1, "window_m": 0.5, "step_m": 0.5, "max_rounds": 0,
                  "inside_only": True, "stop_rate": 0.5, "n_boot": 20, "series": 1,
                  "sweep_leg_m": 2.0, "sweep_trials": 2, "compass_leg_m": 2.0,
                  "compass_trials": 2, "sweep_directions": ("worst",)},
    },
    "seed": 2026,
    "batch": 400,
    "cases": CaseModel(),
}


def _sweep_row(records) -> dict:
    """Failure rate (Wilson 95 %), rms cross-track, time and wheel travel of one sweep cell."""
    ok = [r for r in records if r.acquired]
    lo, hi = wilson_interval(len(ok), len(records))
    return {"n": len(records), "failed": len(records) - len(ok), "low": 1.0 - hi,
            "high": 1.0 - lo,
            "cross_track_rms_m": float(np.sqrt(np.mean([r.cross_track_m ** 2
                                                        for r in records]))),
            "time_s": float(np.mean([r.time_s for r in ok])) if ok else math.nan,
            "wheel_travel_m": (float(np.mean([r.wheel_travel_m for r in ok]))
                               if ok else math.nan)}


def method_results(size: str = "full", workers: int | None = None,
                   progress: bool = False, executor=None) -> dict:
    """Run :data:`METHOD_STUDY` at ``size``; a JSON-able summary.

    ``{"size", "required", "chart": {series: {method: {direction: curve_record}}},
    "sweep_leg_m", "sweep_trials", "compass_leg_m", "compass_trials", "compass_field",
    "sweeps": {kind: {level: {method:
    {direction: {"n", "failed", "low", "high", "cross_track_rms_m", "time_s",
    "wheel_travel_m"}}}}}}``.
    """
    st = METHOD_STUDY
    sz = study_size(st["sizes"], size)
    run = dict(seed=st["seed"], batch=st["batch"], workers=workers, executor=executor,
               progress=progress)
    tasks, keys = [], []
    for i, (floor, kind, level) in enumerate(st["series"][:sz["series"]]):
        for d, (direction, travel) in enumerate(DIRECTIONS.items()):
            for m in METHODS:
                tasks.append(CurveTask(
                    m, {"floor": floor, "imperfection": kind, "level": float(level)},
                    dataclasses.replace(st["cases"], travel_rad=travel), tuple(sz["legs_m"]),
                    _curve_seed(st["seed"], i, d), _sampling(sz), st["batch"]))
                keys.append((f"{floor}/{kind}/{level:g}", m, direction))
    curves = _run_curves(tasks, st["seed"], workers, executor, progress)
    chart: dict = {}
    for (key, m, direction), c in zip(keys, curves, strict=True):
        chart.setdefault(key, {}).setdefault(m, {})[direction] = c
    full = size == "full"
    sweeps = {k: (f, lv if full else lv[:1]) for k, (f, lv) in st["sweeps"].items()}
    field, compass_levels = st["compass_sweep"]
    compass_levels = compass_levels if full else compass_levels[:1]
    out_sweeps: dict = {kind: {f"{lv:g}": {m: {} for m in METHODS} for lv in levels}
                        for kind, (_f, levels) in sweeps.items()}
    out_sweeps["compass"] = {f"{lv:g}": {m: {} for m in METHODS} for lv in compass_levels}
    for direction in sz["sweep_directions"]:
        model = dataclasses.replace(st["cases"], travel_rad=DIRECTIONS[direction])
        legs = []
        for kind, (floor, levels) in sweeps.items():
            legs += leg_specs([sz["sweep_leg_m"]], floors=(floor,),
                              imperfections=tuple((kind, lv) for lv in levels),
                              trials=sz["sweep_trials"])
        recs = run_legs(legs, METHODS, model=model, **run)
        for kind, (_floor, levels) in sweeps.items():
            for lv in levels:
                for m in METHODS:
                    mine = [r for r in recs[m]
                            if (r.config.imperfection, r.config.level) == (kind, lv)]
                    out_sweeps[kind][f"{lv:g}"][m][direction] = _sweep_row(mine)
        for lv in compass_levels:
            legs_c = leg_specs([sz["compass_leg_m"]], floors=("tile",),
                               trials=sz["compass_trials"])
            recs_c = run_legs(legs_c, METHODS, model=dataclasses.replace(model, **{field: lv}),
                              **{**run, "seed": st["seed"] + 1})
            for m in METHODS:
                out_sweeps["compass"][f"{lv:g}"][m][direction] = _sweep_row(recs_c[m])
    return {"size": size, "required": list(REQUIRED), "chart": chart,
            "sweep_leg_m": sz["sweep_leg_m"], "sweep_trials": sz["sweep_trials"],
            "compass_leg_m": sz["compass_leg_m"], "compass_trials": sz["compass_trials"],
            "compass_field": field, "sweeps": out_sweeps}


#: How each sweep's level is written in the table and the figure: format, scale.
SWEEP_UNIT = {"friction": ("mu = {}", 1.0), "radius": ("radius +-{} %", 100.0),
              "mounting": ("mounting +-{} deg", 180.0 / math.pi),
              "drift": ("drift {} %", 100.0), "payload": ("payload {} kg", 1.0),
              "compass_offset_rad": ("compass off by {} deg", 180.0 / math.pi),
              "compass_field_sd_rad": ("compass field sd {} deg", 180.0 / math.pi),
              "compass_mounting_sd_rad": ("compass mounting sd {} deg", 180.0 / math.pi),
              "compass_correlation_m": ("compass field correlation {} m", 1.0)}


def sweep_label(kind: str, level, field: str = "compass_offset_rad") -> str:
    """How one sweep level is written (:data:`SWEEP_UNIT`), e.g. ``"mu = 0.3"``; the compass
    sweep by the case-model field it sets (``field``).
    """
    key = field if kind == "compass" else kind
    fmt, scale = SWEEP_UNIT.get(key, (f"{key} = {{}}", 1.0))
    return fmt.format(f"{float(level) * scale:.3g}")


def _number(x: float) -> str:
    return f"{x:.3g}" if x < 10 else f"{x:.0f}" if x >= 100 else f"{x:.1f}".rstrip("0").rstrip(".")


def spacing_text(spacing: dict, tested_m: tuple[float, float]) -> str:
    """A spacing read off a curve with its interval, e.g. ``"7.4 m [7.1, 7.6]"``.

    ``spacing`` is a record of :func:`curve_record` (``leg_m``, ``low``, ``high``; null
    or ``inf``: never reached); a value beyond the spacings tested, ``tested_m`` (shortest,
    longest), is written as a bound (``"> 10 m"``, ``"< 2 m"``), not extrapolated.
    """
    lo_t, hi_t = tested_m

    def one(v, unit=""):
        v = math.inf if v is None else float(v)
        if v > hi_t:
            return f"> {hi_t:g}{unit}"
        if v < lo_t:
            return f"< {lo_t:g}{unit}"
        return f"{v:.1f}{unit}"

    value, low, high = one(spacing["leg_m"], " m"), one(spacing["low"]), one(spacing["high"])
    if value[0] in "<>" and value[:-2] == low == high:   # all beyond: only the bound
        return value
    return f"{value} [{low}, {high}]"


def rate_text(row: dict) -> str:
    """A failure rate with its interval in percent, e.g. ``"0.5 % [0.1, 2.8]"``."""
    def pct(x):
        return "0" if x <= 0 else f"{100 * x:.2g}"

    return f"{pct(row['failed'] / row['n'])} % [{pct(row['low'])}, {pct(row['high'])}]"


def _tested(curve: dict) -> tuple[float, float]:
    legs = [r["leg_m"] for r in curve["rates"]]
    return min(legs), max(legs)


def _series_what(key: str) -> str:
    floor, kind, level = key.split("/")
    what = "ideal robot" if kind == "none" else f"{kind} +-{100 * float(level):g} %"
    return f"{floor}, {what}"


def headline_table(results: dict) -> str:
    """The docs' table of :func:`method_results`: per method, for each chart series and
    direction, the spacing for 1 % and 0.1 % leg failure with its interval; then per sweep
    level and direction the failure rate with its Wilson interval.
    """
    lines = ["| | " + " | ".join(METHODS) + " |", "|---" * (len(METHODS) + 1) + "|"]
    for key, per in results["chart"].items():
        for direction in DIRECTIONS:
            for k, req in enumerate(results["required"]):
                vals = []
                for m in METHODS:
                    curve = per[m][direction]
                    vals.append(spacing_text(curve["spacings"][k], _tested(curve)))
                lines.append(f"| {_series_what(key)}, {direction} direction: spacing for "
                             f"{100 * req:g} % failure | " + " | ".join(vals) + " |")
    field = results["compass_field"]
    for kind, levels in results["sweeps"].items():
        for lv, row in levels.items():
            for direction in DIRECTIONS:
                if direction not in row[METHODS[0]]:
                    continue
                vals = [rate_text(row[m][direction]) for m in METHODS]
                leg_m = results["compass_leg_m" if kind == "compass" else "sweep_leg_m"]
                lines.append(f"| {leg_m:g} m legs, "
                             f"{sweep_label(kind, lv, field)}, {direction} direction: failed | "
                             + " | ".join(vals) + " |")
    lines.append(f"\nSpacings read off the fitted failure curves with 95 % bootstrap intervals "
                 f"(a bound where beyond the spacings tested); failure rates with 95 % Wilson "
                 f"intervals, {results['sweep_trials']} legs per sweep level and direction "
                 f"({results['compass_trials']} per compass level) "
                 f"(size {results['size']!r}).")
    return "\n".join(lines)


def spacing_table(records: dict) -> str:
    """The spacing study's table (:func:`spacing_results`): per series the spacing for each
    required failure rate with its interval, in the worst direction and averaged.
    """
    req = records["required"]
    cols = [f"{d}, {100 * r:g} %" for d in DIRECTIONS for r in req]
    lines = ["| series | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
    by_key: dict = {}
    for e in records["series"]:
        key = (e["floor"], e["imperfection"], e["level"], e["profile"])
        by_key.setdefault(key, {})[e["direction"]] = e["curve"]
    for (floor, kind, level, profile), per in by_key.items():
        name = f"{floor}, {kind}" + ("" if kind == "none" else f" {level:g}") + f", {profile}"
        vals = [spacing_text(per[d]["spacings"][k], _tested(per[d]))
                for d in DIRECTIONS for k in range(len(req))]
        lines.append(f"| {name} | " + " | ".join(vals) + " |")
    return "\n".join(lines)
