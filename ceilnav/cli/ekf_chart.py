"""``ceilnav ekf-chart``: the per-method design chart's study and the README's headline table.

Either runs the study (``--size``, ``--workers``, optionally ``--write`` its results)
or prints the table of results written before (``--from``), never both. The results
file is read as user input: a regular file under :data:`MAX_RESULTS_BYTES`, checked
key by key (:func:`check_results`) before the table is drawn.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from .. import fileio, validate
from ._common import EXIT_OK, UserError, add_progress, count_arg, write_failed

__all__ = ["add_parser", "run", "check_results", "MAX_RESULTS_BYTES", "SIZES"]

#: The largest results file ``--from`` reads (the full study's is about 20 kB).
MAX_RESULTS_BYTES = 16 << 20

#: The study sizes (``ceilnav.experiments.legs.METHOD_STUDY``) and what each costs
#: on a 2-core machine, for ``--help``.
SIZES = {"smoke": "4 legs per spacing, about 30 s", "ci": "36 legs per spacing, a few minutes",
         "full": "400 legs per spacing, about 18 min"}


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``ekf-chart`` on the subparsers ``sub``."""
    p = sub.add_parser("ekf-chart", help="run the per-method design chart's study (paper, ekf, "
                                         "ekf+gyro, ekf+gyro+compass) and print its table")
    p.add_argument("--size", choices=tuple(SIZES), default=None,
                   help="study size: " + "; ".join(f"{k}: {v}" for k, v in SIZES.items())
                        + " (smoke)")
    p.add_argument("--workers", type=count_arg(1, 64), default=None, metavar="N",
                   help="processes, 1-64 (serial by default)")
    p.add_argument("--write", type=Path, default=None, metavar="JSON",
                   help="also write the study's results to this file (checked before the "
                        "study starts; replaced only when the study finished)")
    p.add_argument("--from", dest="source", type=Path, default=None, metavar="JSON",
                   help="print the table of results written before by --write (no study; "
                        "not with --size, --workers or --write)")
    add_progress(p)
    p.set_defaults(func=run)
    return p


def _clean(obj):
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def _get(obj, key: str, where: str, kind=dict):
    if not isinstance(obj, dict) or key not in obj:
        raise ValueError(f"{where}: missing key {key!r}")
    value = obj[key]
    if kind is not None and not isinstance(value, kind):
        name = {dict: "an object", list: "a list", str: "a string"}[kind]
        raise ValueError(f"{where}.{key} must be {name}, got {type(value).__name__}")
    return value


def _level(name: str, text) -> float:
    try:
        return validate.finite(name, float(text))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {text!r}") from None


def check_results(data) -> dict:
    """Check a results file's content (what ``--write`` writes) before the table reads it.

    Raises
    ------
    ValueError
        Naming the key at fault and what was expected.
    """
    from ..experiments.legs import METHOD_STUDY, METHODS

    if not isinstance(data, dict):
        kind = "null" if data is None else type(data).__name__
        raise ValueError(f"expected a JSON object of results, got {kind}")
    _get(data, "size", "results", str)
    validate.count('"trials"', _get(data, "trials", "results", None))
    validate.count('"sweep_trials"', _get(data, "sweep_trials", "results", None))
    validate.positive('"sweep_leg_m"', _get(data, "sweep_leg_m", "results", None))
    validate.in_range('"required"', _get(data, "required", "results", None), 0.0, 1.0,
                      low_open=True, high_open=True)
    for key, per in _get(data, "chart", "results").items():
        parts = str(key).split("/")
        if len(parts) != 3:
            raise ValueError(f"chart key {key!r} must be 'floor/imperfection/level'")
        _level(f"the level of chart key {key!r}", parts[2])
        for m in METHODS:
            row = _get(per, m, f"chart[{key!r}]")
            cells = _get(row, "cells", f"chart[{key!r}][{m!r}]", list)
            if not cells:
                raise ValueError(f"chart[{key!r}][{m!r}].cells must not be empty")
            for i, c in enumerate(cells):
                validate.positive(f"chart[{key!r}][{m!r}].cells[{i}].leg_m",
                                  _get(c, "leg_m", f"chart[{key!r}][{m!r}].cells[{i}]", None))
            validate.non_negative(f"chart[{key!r}][{m!r}].max_spacing_m",
                                  _get(row, "max_spacing_m", f"chart[{key!r}][{m!r}]", None))
    for kind, levels in _get(data, "sweeps", "results").items():
        if kind not in METHOD_STUDY["sweeps"]:
            raise ValueError(f"sweeps: unknown sweep {kind!r}; expected one of "
                             f"{sorted(METHOD_STUDY['sweeps'])}")
        if not isinstance(levels, dict):
            raise ValueError(f"sweeps[{kind!r}] must be an object, got {type(levels).__name__}")
        for lv, row in levels.items():
            w = f"sweeps[{kind!r}][{lv!r}]"
            _level(f"the level {w}", lv)
            for m in METHODS:
                cell = _get(row, m, w)
                n = validate.count(f"{w}[{m!r}].n", _get(cell, "n", f"{w}[{m!r}]", None))
                validate.count(f"{w}[{m!r}].acquired",
                               _get(cell, "acquired", f"{w}[{m!r}]", None), 0, n)
                validate.non_negative(f"{w}[{m!r}].cross_track_rms_m",
                                      _get(cell, "cross_track_rms_m", f"{w}[{m!r}]", None))
    return data


def _read_results(path: Path) -> dict:
    try:
        data = fileio.read_json(path, max_bytes=MAX_RESULTS_BYTES,
                                what="results written by ekf-chart --write (JSON)")
        return check_results(data)
    except fileio.InputFileError as exc:
        raise UserError(f"--from {exc}") from None
    except ValueError as exc:
        raise UserError(f"--from {path}: {exc}; expected results written by "
                        f"ekf-chart --write") from None


def run(args: argparse.Namespace) -> int:
    """Run the study (or read its results) and print the headline table."""
    if args.source is not None:
        given = [flag for flag, value in (("--size", args.size), ("--workers", args.workers),
                                          ("--write", args.write)) if value is not None]
        if given:
            raise UserError(f"--from prints results read from a file; {given[0]} runs a "
                            f"study: give one or the other")
        results = _read_results(args.source)
    else:
        out = None
        if args.write is not None:
            try:
                out = fileio.check_writable(args.write, what="the study's results (JSON)")
            except fileio.InputFileError as exc:
                raise UserError(f"--write {exc}") from None
        from ..experiments.legs import method_results

        results = method_results(args.size or "smoke", workers=args.workers,
                                 progress=args.progress)
        if out is not None:
            try:
                with fileio.atomic_write(out, "w") as fh:
                    fh.write(json.dumps(_clean(results), indent=1) + "\n")
            except fileio.InputFileError as exc:
                raise write_failed("--write", exc) from None
    from ..experiments.legs import headline_table

    print(headline_table(results))
    return EXIT_OK
