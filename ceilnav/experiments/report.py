"""The text report of ``python -m ceilnav recognize``: every recognition experiment in brief.

:func:`recognize_main` is the subcommand's body; it prints to a stream and
returns the exit status.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from ..landmarks import SYMBOLS
from ..recognition import default_table
from ..studies import process_pool
from .paper import paper_experiment
from .rejection import rejection_experiment, unknown_landmark_experiment
from .sweeps import SWEEPS, sweep_pair
from .table1 import PAPER_TABLE1, table1
from .trials import CORRECT, MISNAMED, REJECTED

__all__ = ["recognize_main"]

_QUICK_SYMBOLS = "0O8BX7QI"


def recognize_main(stream=None, seed: int = 0, quick: bool = False, *, executor=None,
                   workers: int | None = None, progress: bool = False) -> int:
    """Run the recognition experiments and print their table (``python -m ceilnav recognize``).

    Prints the margin of the template table (the paper's Table 1 in brief), the
    paper's experiment (every landmark from 10 orientations, 360 trials), a
    compact version of every degradation sweep for this package's cards beside
    ArUco, and the rejection of non-landmarks and damaged cards.

    Parameters
    ----------
    stream : file-like, optional
        Where to print (default ``sys.stdout``).
    seed : int
        Seed of every random draw.
    quick : bool
        A much smaller run (a few symbols and levels; for tests), not the paper's 360.
    executor, workers, progress : optional
        Where the trials run and whether progress bars show (on stderr), as in
        :func:`ceilnav.studies.run_trials` (default: serial, silent); the
        printed results do not depend on them.

    Returns
    -------
    int
        0 when the paper's experiment is 100 % correct and no non-landmark is
        named, 1 otherwise.

    References
    ----------
    Shih & Ku (2016), section 5.1 and Table 1.
    """
    if workers is not None and executor is None:  # one pool for all the experiments
        with process_pool(workers) as pool:
            return recognize_main(stream, seed, quick, executor=pool, progress=progress)
    out = sys.stdout if stream is None else stream
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    table = default_table()
    t1 = table1(table)
    a, b = t1.closest_pair
    mode = "quick" if quick else "full"
    print(f"ceilnav recognize (seed {seed}, {mode} run)", file=out)
    print(f"templates: {len(t1.symbols)}; smallest nearest-neighbour distance "
          f"{t1.min_distance_m * 1000:.2f} mm ({a}-{b}); paper's smallest: "
          f"{min(v[1] for v in PAPER_TABLE1.values())} (its own unit)", file=out)
    syms = _QUICK_SYMBOLS if quick else SYMBOLS
    n_or = 2 if quick else 10
    run = dict(executor=executor, workers=workers, progress=progress)
    paper = paper_experiment(table, n_or, rng, symbols=syms, **run)
    tr = paper.trials
    err = np.degrees(np.nanmax(np.abs(paper.theta_error_rad)))
    print(f"paper's experiment: {len(syms)} landmarks x {n_or} orientations = {tr.n} trials: "
          f"{int(tr.correct.sum())} correct ({100 * tr.accuracy:.1f} %), "
          f"{int(tr.rejected.sum())} rejected, {int(tr.misnamed.sum())} misnamed; "
          f"heading theta = phi - alpha within {err:.2f} deg", file=out)
    sweep_syms = _QUICK_SYMBOLS[:4] if quick else SYMBOLS
    print("accuracy under degradations (ceilnav cards vs ArUco DICT_4X4_50, same footprint):",
          file=out)
    print("  level units: grey lvl = noise sigma in grey levels of 255, px = blur sigma in "
          "pixels, x = a factor (gain; scale = true / assumed m per px), frac = a fraction "
          "(offset: of the way to the border; partial: of the card beyond it)", file=out)
    print(f"  {'sweep':<8} {'level':>16} {'ceilnav':>8} {'rejected':>9} {'misnamed':>9} "
          f"{'aruco':>7}", file=out)
    for kind, spec in SWEEPS.items():
        lv = spec.levels[:: 3 if quick else 2] + ((spec.levels[-1],) if not quick else ())
        lv = tuple(dict.fromkeys(lv))
        sub = int(rng.integers(2**31))
        ours, aru = sweep_pair(kind, lv, seed=sub, n_orientations=1, table=table,
                               symbols=sweep_syms, **run)
        for i, level in enumerate(ours.levels):
            print(f"  {kind:<8} {level:>7.3g} {spec.unit:<8} {100 * ours.correct_rate[i]:>7.1f}% "
                  f"{100 * ours.rejected_rate[i]:>8.1f}% {100 * ours.misnamed_rate[i]:>8.1f}% "
                  f"{100 * aru.correct_rate[i]:>6.1f}%", file=out)
    rej = rejection_experiment(rng, n_per_kind=2 if quick else 6,
                               damage_levels=(0.2, 0.45) if quick else (0.1, 0.3, 0.6),
                               symbols=_QUICK_SYMBOLS[:4] if quick else SYMBOLS, table=table,
                               **run)
    nl = rej.non_landmarks
    print(f"non-landmarks: {nl.n} scenes, {int(nl.rejected.sum())} rejected "
          f"({100 * rej.non_landmark_rejected_rate:.1f} %), {int(nl.misnamed.sum())} named",
          file=out)
    unk = unknown_landmark_experiment(rng, n_per_symbol=1 if quick else 3,
                                      symbols=_QUICK_SYMBOLS[:4] if quick else SYMBOLS,
                                      base_table=table, **run)
    print(f"unknown landmarks (left out of the table): {unk.n} views, "
          f"{int(unk.rejected.sum())} rejected, {int(unk.misnamed.sum())} named"
          + (": " + ", ".join(sorted({f"{t}->{p}" for t, p in zip(
              unk.truth[unk.misnamed], unk.predicted[unk.misnamed], strict=True)}))
             if unk.misnamed.any() else ""), file=out)
    rates = rej.damaged_rates()
    for i, level in enumerate(rej.damage_levels):
        print(f"damaged cards, occluder {level:.2f} x glyph height: "
              f"{100 * rates[CORRECT][i]:.1f} % correct, {100 * rates[REJECTED][i]:.1f} % "
              f"rejected, {100 * rates[MISNAMED][i]:.1f} % misnamed", file=out)
    print(f"done in {time.perf_counter() - t0:.1f} s", file=out)
    ok = tr.accuracy == 1.0 and not nl.misnamed.any()
    return 0 if ok else 1
