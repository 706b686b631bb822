"""Leg studies on :func:`ceilnav.studies.run_trials`: batches of legs, cells, intervals.

:func:`run_legs` drives every leg of a list of :class:`LegSpec` by every method,
in batches (:class:`LegBatch`, the trial :func:`leg_batch`); :func:`acquisition_table`
groups the records into cells with Wilson 95 % intervals and :func:`max_spacing_m`
reads the design chart's number off a series of cells.

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ...robot import RobotParams
from ...validate import count
from .cases import SPACING_CASES, CaseModel, LegSpec, draw_cases
from .drive import METHODS, LegRecord, drive_legs

if TYPE_CHECKING:
    from ...estimation import EkfParams
    from ...guidance import GuidanceParams
    from ...sim.sensors import Compass, Gyro

__all__ = ["leg_specs", "LegBatch", "leg_batch", "run_legs", "wilson_interval",
           "AcquisitionCell", "acquisition_table", "max_spacing_m", "bench_legs"]


def leg_specs(legs_m: Iterable[float], floors: Sequence[str] = ("tile",),
              imperfections: Sequence[tuple[str, float]] = (("none", 0.0),),
              trials: int = 100, **kwargs) -> list[LegSpec]:
    """Every (floor, imperfection, leg) cell ``trials`` times: one spec per leg, cell by cell.

    ``kwargs`` go to every :class:`LegSpec` (``profile=``, ``heading_sigma_rad=``, ...).
    """
    count("trials", trials, 1, 100_000)
    cells = [LegSpec(float(L), f, kind, float(level), **kwargs)
             for f in floors for kind, level in imperfections for L in legs_m]
    if len(cells) * trials > 5_000_000:
        raise ValueError(f"{len(cells)} cells x {trials} trials is more than 5e6 legs")
    return [c for c in cells for _ in range(trials)]


@dataclass(frozen=True)
class LegBatch:
    """Legs of one method driven together (a trial of :func:`ceilnav.studies.run_trials`).

    ``case_seed`` draws the cases (``default_rng(case_seed)``: the same for every
    method), the trial's ``rng`` the sensors' noise; with ``case_seed=None`` the
    trial's ``rng`` draws the cases too. ``model`` says how (:class:`CaseModel`);
    ``ekf``, ``gyro``, ``compass`` and ``guidance`` go to :func:`drive_legs` (their
    defaults if None).
    """

    method: str
    specs: tuple
    case_seed: int | None = None
    model: CaseModel = CaseModel()
    ekf: EkfParams | None = None
    gyro: Gyro | None = None
    compass: Compass | None = None
    guidance: GuidanceParams | None = None


def leg_batch(batch: LegBatch, rng: np.random.Generator,
              params: RobotParams | None = None) -> tuple[LegRecord, ...]:
    """Draw the cases of ``batch`` and drive them by its method (:func:`drive_legs`)."""
    case_rng = rng if batch.case_seed is None else np.random.default_rng(batch.case_seed)
    cases = draw_cases(batch.specs, case_rng, batch.model)
    return drive_legs(batch.method, cases, rng, params, ekf=batch.ekf, gyro=batch.gyro,
                      compass=batch.compass, guidance=batch.guidance)


def _drifts(spec: LegSpec) -> bool:
    from ...sim.floor import Floor

    return spec.imperfection == "drift" or Floor.preset(spec.floor).base.drift > 0.0


def run_legs(specs: Sequence[LegSpec], methods: Sequence[str] = METHODS, *, seed: int = 0,
             batch: int = 400, model: CaseModel | None = None, shared_cases: bool = True,
             executor=None, workers: int | None = None, progress: bool = False,
             **settings) -> dict[str, list[LegRecord]]:
    """Drive every leg by every method, in batches of up to ``batch`` robots.

    Legs are sorted by length into batches (so that a batch drives about as long
    as its legs need; legs on drifting floors apart, since only the others reach
    the steady state that :meth:`ceilnav.sim.batch.BatchOmni.drive_rates`
    shortcuts). With ``shared_cases`` batch j draws its cases from the case seed
    ``SeedSequence(seed).spawn(...)[j]`` for every method, so the methods drive
    the same legs; without, each batch draws them from its trial's generator.
    ``model`` says how the cases are drawn (:class:`CaseModel`, its defaults if
    None). Results depend on ``seed``, ``batch`` and ``model``, not on the
    executor or the worker count. ``settings`` (``ekf=``, ``gyro=``, ``compass=``,
    ``guidance=``) go to every :class:`LegBatch`.

    Returns
    -------
    dict
        ``{method: [LegRecord in the order of specs]}``.
    """
    from ...studies import run_trials

    count("batch", batch, 1, 20_000)
    unknown = [m for m in methods if m not in METHODS]
    if unknown:
        raise ValueError(f"methods must be among {METHODS}, got {unknown}")
    specs = list(specs)
    order = sorted(range(len(specs)), key=lambda i: (_drifts(specs[i]), specs[i].leg_m))
    chunks = [order[k:k + batch] for k in range(0, len(order), batch)]
    seeds: list = [None] * len(chunks)
    if shared_cases:
        seeds = [int(s.generate_state(1)[0])
                 for s in np.random.SeedSequence(seed).spawn(len(chunks))]
    model = model if model is not None else CaseModel()
    jobs = [LegBatch(m, tuple(specs[i] for i in c), cs, model, **settings)
            for m in methods for c, cs in zip(chunks, seeds, strict=True)]
    out = run_trials(leg_batch, jobs, seed=seed, executor=executor, workers=workers,
                     progress=progress)
    result: dict = {m: [None] * len(specs) for m in methods}
    for j, (job, recs) in enumerate(zip(jobs, out, strict=True)):
        for i, r in zip(chunks[j % len(chunks)], recs, strict=True):
            result[job.method][i] = r
    return result


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (scipy's ``proportion_ci``)."""
    from scipy.stats import binomtest

    count("n", n, 1)
    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence,
                                                          method="wilson")
    return float(ci.low), float(ci.high)


@dataclass(frozen=True)
class AcquisitionCell:
    """Success rate of one (floor, imperfection, level, profile, leg) cell with its Wilson CI."""

    floor: str
    imperfection: str
    level: float
    profile: str
    leg_m: float
    n: int
    acquired: int
    low: float
    high: float

    @property
    def rate(self) -> float:
        """Share of legs that acquired the next card."""
        return self.acquired / self.n


def acquisition_table(records: Iterable[LegRecord],
                      confidence: float = 0.95) -> list[AcquisitionCell]:
    """Group leg records by cell: counts, rate and the Wilson interval."""
    groups: dict[tuple, list[bool]] = {}
    for r in records:
        c = r.config
        groups.setdefault((c.floor, c.imperfection, c.level, c.profile, c.leg_m),
                          []).append(r.acquired)
    out = []
    for key in sorted(groups):
        hits = groups[key]
        lo, hi = wilson_interval(sum(hits), len(hits), confidence)
        out.append(AcquisitionCell(*key, n=len(hits), acquired=sum(hits), low=lo, high=hi))
    return out


def max_spacing_m(cells: Iterable[AcquisitionCell], required: float = 0.99) -> float:
    """Longest leg of a cell series (one floor/imperfection/level/profile) with every
    shorter leg's lower bound >= ``required``; 0 if even the shortest fails.
    """
    best = 0.0
    for c in sorted(cells, key=lambda c: c.leg_m):
        if c.low < required:
            break
        best = c.leg_m
    return best


def bench_legs(n_legs: int = 400, leg_m: float = 4.0, *, workers: int | None = None,
               rendered_legs: int = 3, seed: int = 0) -> dict:
    """Throughput of the leg Monte Carlo, in legs per second of wall time.

    ``geometric``: :func:`run_legs` (the batched sandbox and the geometric
    observer, the paper's method, the landmark-spacing study's cases) on
    ``workers`` processes (serial by default); ``rendered``:
    :func:`ceilnav.experiments.legs.observer_check` (the pymunk sandbox with the
    camera rendering every frame and the vision reading it), serial, on
    ``rendered_legs`` legs.
    """
    import time

    from .camera import observer_check

    count("n_legs", n_legs, 1, 100_000)
    count("rendered_legs", rendered_legs, 0, 100)
    legs = leg_specs([leg_m], trials=n_legs)
    per = -(-n_legs // (workers or 1))
    t0 = time.perf_counter()
    run_legs(legs, ("paper",), seed=seed, batch=per, model=SPACING_CASES, shared_cases=False,
             workers=workers)
    geometric = n_legs / (time.perf_counter() - t0)
    rendered = math.nan
    if rendered_legs:
        t0 = time.perf_counter()
        for k in range(rendered_legs):
            observer_check(legs[0], np.random.default_rng([seed, k]))
        rendered = rendered_legs / (time.perf_counter() - t0)
    return {"n_legs": n_legs, "leg_m": float(leg_m), "workers": workers or 1,
            "geometric_legs_per_s": geometric, "rendered_legs_per_s": rendered}
