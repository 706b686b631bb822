"""Results files: what a long study wrote, read back by the figures and the notebooks.

A Monte Carlo or otherwise long study (the two design charts, the recognition
sweeps, the rejection experiment) runs once, by ``python -m ceilnav figures
--recompute NAME`` or :func:`recompute`, and writes its records to one JSON file
per study, ``figures/data/<name>.json``, committed beside the figures. The figure
generators and the notebooks read that file; nothing re-runs a study to draw it.

A file holds, besides the records, what is needed to trust and redo them: the
study's name and size, its seed and size parameters, the wall time and worker
count of the run, and the code version (the package version and, where the
source is a git checkout, ``git describe``). Files are written atomically (a
temporary file beside the target, then :func:`os.replace`), so an interrupted run
leaves the previous file whole.

:func:`load_results` trusts nothing: it refuses what is not a regular file (a
FIFO, a device) and files over :data:`MAX_RESULTS_BYTES`, parses strict JSON and
checks every key and type against the study's schema, so ``"trials": "many"`` or
``"required": NaN`` is a :class:`ValueError` that names the file and the key.

Studies are registered here (:func:`studies`, :func:`get_study`) with a full size
(the committed file) and a reduced ``"ci"`` size (what a notebook re-runs under
CI to check that its numbers agree with the file within their intervals). The
study functions themselves live with their models; this module only wraps them.

Examples
--------
>>> from ceilnav import results
>>> "physics_spacing_chart" in results.study_names()
True
>>> results.results_path("physics_spacing_chart").name
'physics_spacing_chart.json'
"""

from __future__ import annotations

import json
import math
import subprocess
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any

from . import validate
from .fileio import atomic_write, check_writable, read_json

__all__ = ["FORMAT", "FORMAT_VERSION", "MAX_RESULTS_BYTES", "DATA_DIR", "ResultsFile", "Study",
           "studies", "study_names", "get_study", "results_path", "code_version", "save_results",
           "load_results", "load_study", "run_study", "recompute", "Spec", "num", "whole", "text",
           "list_of", "map_of", "record"]

#: The ``"format"`` key of every results file.
FORMAT = "ceilnav-results"
#: The ``"format_version"`` this module writes and reads.
FORMAT_VERSION = 1
#: Largest results file :func:`load_results` reads (bytes); the largest committed one is
#: about 25 kB.
MAX_RESULTS_BYTES = 16 * 1024 * 1024
#: The committed results, ``figures/data/`` of the source checkout.
DATA_DIR = Path(__file__).resolve().parents[1] / "figures" / "data"
#: What a results file is, in messages.
_WHAT = "a ceilnav results file (JSON)"


# -- the schema of a file's values ------------------------------------------------------------
#: A check of one JSON value: ``check(value, where)`` returns it or raises a ValueError
#: that names ``where`` (the file and the key path, ``"x.json: records.trials"``).
Spec = Callable[[Any, str], Any]


def _fail(where: str, expected: str, value) -> None:
    shown = repr(value)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    raise ValueError(f"{where}: expected {expected}, got {shown}")


def num(low: float | None = None, high: float | None = None, *, integer: bool = False,
        nullable: bool = False) -> Spec:
    """A finite JSON number in ``[low, high]`` (a JSON integer with ``integer``); bools,
    strings, NaN and infinities are refused, and null unless ``nullable``.
    """
    what = "a whole number" if integer else "a finite number"
    if low is not None or high is not None:
        what += (f" in [{low:g}, {high:g}]" if low is not None and high is not None
                 else f" >= {low:g}" if low is not None else f" <= {high:g}")
    what += " or null" if nullable else ""

    def check(value, where: str):
        if value is None and nullable:
            return None
        if (isinstance(value, bool) or not isinstance(value, int if integer else (int, float))
                or not math.isfinite(value) or (low is not None and value < low)
                or (high is not None and value > high)):
            _fail(where, what, value)
        return value

    return check


def whole(low: int | None = None, high: int | None = None, *, nullable: bool = False) -> Spec:
    """A JSON integer in ``[low, high]`` (:func:`num` with ``integer=True``)."""
    return num(low, high, integer=True, nullable=nullable)


def text(choices: tuple[str, ...] | None = None, *, nullable: bool = False) -> Spec:
    """A JSON string (one of ``choices`` if given; null only if ``nullable``)."""
    what = "a string" if choices is None else f"one of {list(choices)}"

    def check(value, where: str):
        if value is None and nullable:
            return None
        if not isinstance(value, str) or (choices is not None and value not in choices):
            _fail(where, what, value)
        return value

    return check


def list_of(item: Spec, min_len: int = 0) -> Spec:
    """A JSON list of at least ``min_len`` values, each checked by ``item``."""
    def check(value, where: str):
        if not isinstance(value, list) or len(value) < min_len:
            _fail(where, f"a list of at least {min_len} values", value)
        return [item(v, f"{where}[{k}]") for k, v in enumerate(value)]

    return check


def map_of(value_spec: Spec, min_len: int = 1) -> Spec:
    """A JSON object of at least ``min_len`` entries with any keys, each value checked."""
    def check(value, where: str):
        if not isinstance(value, dict) or len(value) < min_len:
            _fail(where, f"an object of at least {min_len} entries", value)
        return {k: value_spec(v, f"{where}.{k}") for k, v in value.items()}

    return check


def _nullable(spec: Spec) -> Spec:
    """``spec``, or null."""
    def check(value, where: str):
        return None if value is None else spec(value, where)

    return check


def record(fields: Mapping[str, Spec]) -> Spec:
    """A JSON object with exactly the keys of ``fields``, each value checked by its spec."""
    keys = sorted(fields)

    def check(value, where: str):
        if not isinstance(value, dict):
            _fail(where, f"an object with the keys {keys}", value)
        for k in fields:
            if k not in value:
                raise ValueError(f"{where}: missing key {k!r} (expected the keys {keys})")
        for k in value:
            if k not in fields:
                raise ValueError(f"{where}: unexpected key {k!r} (expected the keys {keys})")
        return {k: spec(value[k], f"{where}.{k}") for k, spec in fields.items()}

    return check


#: A probability (a rate or an interval bound).
_SHARE = num(0.0, 1.0)
#: The keys of a file besides ``"sizes"`` (any object) and ``"records"`` (the study's schema).
_HEADER = record({
    "format": text((FORMAT,)),
    "format_version": whole(FORMAT_VERSION, FORMAT_VERSION),
    "study": text(),
    "size": text(),
    "seed": whole(0, 2**63 - 1, nullable=True),
    "wall_time_s": num(0.0, nullable=True),
    "workers": whole(1, nullable=True),
    "code_version": record({"package": text(), "git": text(nullable=True)}),
    "note": text(),
})


# -- the file -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ResultsFile:
    """The records of one study run, with what is needed to trust and redo them.

    Attributes
    ----------
    study : str
        The registered study's name (:func:`studies`), also the file's stem.
    size : str
        Which of the study's sizes ran (``"full"`` for committed files).
    seed : int or None
        The study's root seed.
    sizes : dict
        The size's parameters (legs per cell, leg lengths, ...), as the study defines them.
    wall_time_s : float or None
        Wall time of the run (None for a file converted from an older format).
    workers : int or None
        Worker processes of the run (None: serial, or unknown).
    code_version : dict
        ``{"package": ceilnav.__version__, "git": "git describe" output or None}``.
    note : str
        Free text: how the file came about when that is not a plain run.
    records : Any
        The study's records (JSON values, checked against the study's schema).
    """

    study: str
    size: str
    seed: int | None
    sizes: dict
    wall_time_s: float | None
    workers: int | None
    code_version: dict
    records: Any
    note: str = ""

    def to_json(self) -> dict:
        """The file's JSON object (keys in a fixed order)."""
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "study": self.study,
                "size": self.size, "seed": self.seed, "sizes": self.sizes,
                "wall_time_s": self.wall_time_s, "workers": self.workers,
                "code_version": self.code_version, "note": self.note,
                "records": self.records}


# -- the registry of studies -----------------------------------------------------------------
@dataclass(frozen=True)
class Study:
    """A registered long study.

    Attributes
    ----------
    name : str
        The results file's stem and the ``--recompute`` name.
    run : callable
        ``run(size, *, workers, executor, progress) -> records`` (JSON values; NaN
        floats are written as null).
    sizes : Mapping
        The study's sizes by name, at least ``"full"`` and ``"ci"``; each a mapping of
        its parameters (what goes into the file's ``"sizes"``).
    seed : int or None
        The study's root seed.
    records : Spec
        The schema of its records (:func:`record`, :func:`num`, ...).
    figures : tuple of str
        The figures drawn from its file.
    summary : str
        One line for ``figures --list``.
    """

    name: str
    run: Callable[..., Any]
    sizes: Mapping[str, Mapping]
    seed: int | None
    records: Spec
    figures: tuple[str, ...]
    summary: str


_STUDIES: dict[str, Study] = {}


def studies() -> Mapping[str, Study]:
    """Every registered study by name (read-only); registered on first use, so that
    importing this module imports no study.
    """
    if not _STUDIES:
        _register_all()
    return MappingProxyType(_STUDIES)


def _register(study: Study) -> Study:
    if not {"full", "ci"} <= set(study.sizes):
        raise ValueError(f"study {study.name!r} needs a 'full' and a 'ci' size")
    _STUDIES[study.name] = study
    return study


def study_names() -> list[str]:
    """Names of the registered studies."""
    return list(studies())


def get_study(name: str) -> Study:
    """The registered :class:`Study` called ``name``.

    Raises
    ------
    KeyError
        Naming the registered studies.
    """
    try:
        return studies()[name]
    except (KeyError, TypeError):
        raise KeyError(f"no study named {name!r}; registered: {', '.join(_STUDIES)}") from None


def results_path(name: str, data_dir: str | Path | None = None) -> Path:
    """The results file of study ``name`` in ``data_dir`` (default :data:`DATA_DIR`)."""
    return Path(DATA_DIR if data_dir is None else data_dir) / f"{get_study(name).name}.json"


# -- writing -------------------------------------------------------------------------------------
def code_version() -> dict:
    """``{"package": ceilnav.__version__, "git": git describe of the source, or None}``.

    ``git describe --always`` of the package's checkout, with ``-dirty`` appended when
    the package's own source (``ceilnav/``) differs from that commit; results files and
    figures being rewritten do not count. No git, no checkout or any failure gives None
    (it is never required).
    """
    from . import __version__

    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return {"package": __version__, "git": None}

    def git(*argv: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(root), *argv], capture_output=True,
                                 text=True, timeout=10, check=False)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    described = git("describe", "--always")
    changed = git("status", "--porcelain", "--", "ceilnav")
    if described and changed is None:
        described = None
    elif described and changed:
        described += "-dirty"
    return {"package": __version__, "git": described or None}


def _json_values(obj):
    """``obj`` as plain JSON values: tuples as lists, numpy scalars as numbers, NaN as None."""
    if isinstance(obj, Mapping):
        return {str(k): _json_values(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_values(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):  # numpy scalars
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _check(data, path, study: str | None) -> ResultsFile:
    """Validate a parsed file against the header and its study's schema."""
    where = str(path)
    if not isinstance(data, dict):
        raise ValueError(f"{where}: expected a JSON object (a ceilnav results file), got "
                         f"{type(data).__name__}")
    head = dict(data)
    for key in ("sizes", "records"):
        if key not in head:
            raise ValueError(f"{where}: missing key {key!r}")
    sizes, records = head.pop("sizes"), head.pop("records")
    checked = _HEADER(head, where)
    name = checked["study"]
    if study is not None and name != study:
        raise ValueError(f"{where}.study: expected {study!r}, got {name!r}")
    if name not in study_names():
        raise ValueError(f"{where}.study: expected one of {study_names()}, got {name!r}")
    spec = get_study(name)
    text(tuple(spec.sizes))(checked["size"], f"{where}.size")
    if not isinstance(sizes, dict):
        raise ValueError(f"{where}.sizes: expected an object, got {sizes!r}")
    recs = spec.records(records, f"{where}.records")
    return ResultsFile(study=name, size=checked["size"], seed=checked["seed"], sizes=sizes,
                       wall_time_s=checked["wall_time_s"], workers=checked["workers"],
                       code_version=checked["code_version"], records=recs,
                       note=checked["note"])


def save_results(results: ResultsFile, path: str | Path) -> Path:
    """Validate ``results`` against its study's schema and write it to ``path`` atomically.

    Raises
    ------
    ValueError
        If the records do not match the schema (nothing is written) or ``path``
        cannot be written (a folder, a missing or read-only folder).
    """
    path = check_writable(path, what=_WHAT)
    data = _json_values(results.to_json())
    _check(data, path, results.study)  # never write a file load_results would refuse
    with atomic_write(path, "w") as fh:
        fh.write(json.dumps(data, indent=1, allow_nan=False) + "\n")
    return path


# -- reading -------------------------------------------------------------------------------------
def load_results(path: str | Path, study: str | None = None, *,
                 max_bytes: int = MAX_RESULTS_BYTES) -> ResultsFile:
    """Read and validate a results file.

    Parameters
    ----------
    path : str or Path
    study : str, optional
        The study the file must hold (default: whichever registered study it names).
    max_bytes : int
        Size cap (:data:`MAX_RESULTS_BYTES`).

    Raises
    ------
    ValueError
        Naming the file and what was wrong: not a regular file, over the cap, not
        UTF-8 JSON (``NaN`` and ``Infinity`` are not JSON), or a key missing, extra
        or of the wrong type or range (named by its path, ``records.trials``).
    """
    data = read_json(path, max_bytes=max_bytes, what=_WHAT)
    return _check(data, path, study)


def load_study(name: str, data_dir: str | Path | None = None) -> ResultsFile:
    """The committed results of study ``name`` (:func:`results_path`, :func:`load_results`)."""
    return load_results(results_path(name, data_dir), study=name)


# -- running -------------------------------------------------------------------------------------
def run_study(name: str, size: str = "full", *, workers: int | None = None, executor=None,
              progress: bool = False) -> ResultsFile:
    """Run study ``name`` at ``size`` and return its :class:`ResultsFile` (nothing written).

    Parameters
    ----------
    name : str
        A registered study (:func:`study_names`).
    size : str
        One of the study's sizes (``"full"``, ``"ci"``, ...).
    workers : int, optional
        Worker processes (serial by default).
    executor : concurrent.futures.Executor, optional
        Run the trials on this executor instead (any ``concurrent.futures`` executor).
    progress : bool
        A progress bar on stderr.

    Raises
    ------
    ValueError
        For an unknown size or a bad worker count.
    """
    st = get_study(name)
    validate.study_size(st.sizes, size)
    if workers is not None:
        workers = validate.count("workers", workers, 1, 256)
    t0 = time.perf_counter()
    records = st.run(size, workers=workers, executor=executor, progress=progress)
    wall = time.perf_counter() - t0
    n_workers = getattr(executor, "_max_workers", None) if executor is not None else workers
    return ResultsFile(study=name, size=size, seed=st.seed, sizes=_json_values(st.sizes[size]),
                       wall_time_s=round(wall, 2), workers=n_workers, code_version=code_version(),
                       records=_json_values(records))


def recompute(name: str, size: str = "full", *, workers: int | None = None, executor=None,
              progress: bool = False, data_dir: str | Path | None = None) -> Path:
    """Re-run study ``name`` and rewrite its results file; returns the file's path.

    The output is checked before the run (a missing or read-only folder is refused
    first, not after minutes of work) and written atomically after it. See
    :func:`run_study` for the arguments; ``data_dir`` defaults to :data:`DATA_DIR`.
    """
    path = check_writable(results_path(name, data_dir), what=_WHAT)
    res = run_study(name, size, workers=workers, executor=executor, progress=progress)
    return save_results(res, path)


# -- the studies -----------------------------------------------------------------------------
# the per-method design chart (ceilnav.experiments.legs)
def _method_chart(size, *, workers, executor, progress):
    from .experiments.legs import method_results

    return method_results(size, workers=workers, progress=progress, executor=executor)


#: A failure curve (:func:`ceilnav.experiments.legs.curve_record`): failures per spacing with
#: Wilson intervals, the fitted probit curve, the spacing per required rate with its interval
#: (null: never reached).
_CURVE = record({
    "rates": list_of(record({"leg_m": num(0.0), "n": whole(1), "failed": whole(0),
                             "low": _SHARE, "high": _SHARE}), 2),
    "fit": record({"intercept": num(), "slope_m": num(high=0.0)}),
    "spacings": list_of(record({"required": _SHARE, "leg_m": num(0.0, nullable=True),
                                "low": num(0.0, nullable=True),
                                "high": num(0.0, nullable=True), "confidence": _SHARE}), 1),
})
_SWEEP_ROW = record({"n": whole(1), "failed": whole(0), "low": _SHARE, "high": _SHARE,
                     "cross_track_rms_m": num(0.0), "time_s": num(0.0, nullable=True),
                     "wheel_travel_m": num(0.0, nullable=True)})
_METHOD_RECORDS = record({
    "size": text(), "required": list_of(_SHARE, 1),
    "chart": map_of(map_of(map_of(_CURVE))),
    "sweep_leg_m": num(0.0), "sweep_trials": whole(1), "compass_leg_m": num(0.0),
    "compass_trials": whole(1), "compass_field": text(),
    "sweeps": map_of(map_of(map_of(map_of(_SWEEP_ROW)))),
})


# the landmark-spacing design chart (ceilnav.experiments.legs)
def _spacing_chart(size, *, workers, executor, progress):
    from .experiments.legs import spacing_results

    return spacing_results(size, workers=workers, progress=progress, executor=executor)


_SPACING_RECORDS = record({"required": list_of(_SHARE, 1), "series": list_of(record({
    "floor": text(), "imperfection": text(), "level": num(), "profile": text(),
    "direction": text(), "curve": _CURVE}), 1)})


# the recognition sweeps and the rejection experiment (ceilnav.experiments)
def _sweep_study(kind: str):
    def run(size, *, workers, executor, progress):
        from .experiments.settings import RECOGNITION_SIZES
        from .experiments.sweeps import sweep_counts

        return sweep_counts(kind, **RECOGNITION_SIZES[size], executor=executor, workers=workers,
                            progress=progress)

    return run


#: Trials and outcomes per level (:class:`ceilnav.experiments.sweeps.SweepCounts`).
_COUNT_FIELDS = {k: list_of(whole(0), 1) for k in ("n", "correct", "rejected", "misnamed")}
_COUNTS = record(_COUNT_FIELDS)
_SWEEP_RECORDS = record({"kind": text(), "levels": list_of(num(), 1), "methods": map_of(_COUNTS)})


def _rejection(size, *, workers, executor, progress):
    from .experiments.rejection import rejection_counts
    from .experiments.settings import REJECTION_SIZES

    return rejection_counts(**REJECTION_SIZES[size], executor=executor, workers=workers,
                            progress=progress)


_REJECTION_RECORDS = record({
    "non_landmarks": map_of(record({"n": whole(1), "detected": whole(0), "rejected": whole(0),
                                   "misnamed": whole(0)})),
    "damage_levels": list_of(num(0.0), 1),
    "damaged": record({**_COUNT_FIELDS, "ink_fraction": list_of(num(0.0, 1.0), 1)}),
})


# the fast path against the camera in the loop at the 1 % crossing (ceilnav.experiments.legs)
def _boundary(size, *, workers, executor, progress):
    from .experiments.legs import boundary_check

    return boundary_check(size, workers=workers, executor=executor, progress=progress)


_BOUNDARY_RATE = {"n": whole(1), "failed": whole(0), "low": _SHARE, "high": _SHARE}
_BOUNDARY_RECORDS = record({
    "leg_m": num(0.0), "travel_rad": num(), "floor": text(), "heading_sigma_rad": num(0.0),
    "analytic_failure": _SHARE,
    "camera": record({**_BOUNDARY_RATE, "failed_geometry": whole(0), "legs_differ": whole(0),
                      "frames": whole(0), "frames_differ": whole(0)}),
    "fast": record(_BOUNDARY_RATE),
})


# the surveyed map's covariances against the truth (ceilnav.mapping.study)
def _survey_covariance(size, *, workers, executor, progress):
    from .mapping.study import survey_covariance_results

    return survey_covariance_results(size, workers=workers, executor=executor,
                                     progress=progress)


_SURVEY_CARD = record({"symbol": text(), "error_m": list_of(num(), 2),
                       "error_phi_rad": num(), "pose": list_of(num(), 3),
                       "truth": list_of(num(), 3), "cov": list_of(list_of(num(), 3), 3),
                       "mahalanobis": num(0.0)})
_SURVEY_RECORDS = record({
    "sigma": num(0.0), "required": _SHARE, "cards": whole(1), "inside": whole(0),
    "low": _SHARE, "high": _SHARE, "max_mahalanobis": num(0.0), "median_mahalanobis": num(0.0),
    "surveys": list_of(record({
        "seed": whole(0), "wheel_radius_error": list_of(num(), 3),
        "mounting_angle_error_rad": list_of(num(), 3), "first_card": text(),
        "found": whole(0), "missed": list_of(text()), "wall_contacts": whole(0),
        "legs_failed": whole(0), "path_length_m": num(0.0), "time_s": num(0.0),
        "cards": list_of(_SURVEY_CARD), "path_map_m": list_of(list_of(num(), 2))}), 1),
})


# the surveyed map's accuracy per floor, sensor set and path length (ceilnav.mapping.study)
def _survey_accuracy(size, *, workers, executor, progress):
    from .mapping.study import survey_accuracy_results

    return survey_accuracy_results(size, workers=workers, executor=executor, progress=progress)


#: A median and a high quantile with their order-statistic intervals (null: a bound the
#: sample is too small to give).
_SUMMARY = record({"median": num(0.0), "median_low": num(0.0, nullable=True),
                   "median_high": num(0.0, nullable=True), "quantile": _SHARE,
                   "high": num(0.0), "high_low": num(0.0, nullable=True),
                   "high_high": num(0.0, nullable=True)})
_NULLABLE_SHARE = num(0.0, 1.0, nullable=True)
_ACCURACY_RECORDS = record({
    "sigma": num(0.0), "required": _SHARE,
    "cells": list_of(record({
        "floor": text(), "sensors": text(), "surveys": whole(1), "complete": whole(0),
        "max_wall_contacts": whole(0), "position_m": _nullable(_SUMMARY),
        "heading_rad": _nullable(_SUMMARY), "n": whole(0), "inside": whole(0),
        "low": _NULLABLE_SHARE, "high": _NULLABLE_SHARE}), 1),
    "by_path": list_of(record({"sensors": text(), "bins": list_of(record({
        "lo_m": num(0.0), "hi_m": num(0.0, nullable=True), "n": whole(1), "median_m": num(0.0),
        "low": num(0.0, nullable=True), "high": num(0.0, nullable=True)}))}), 1),
    "surveys": list_of(record({
        "floor": text(), "sensors": text(), "index": whole(0), "seed": whole(0),
        "wheel_radius_error": list_of(num(), 3), "mounting_angle_error_rad": list_of(num(), 3),
        "first_card": text(), "found": whole(0), "missed": list_of(text()),
        "wall_contacts": whole(0), "legs_failed": whole(0), "stopped": text(),
        "path_length_m": num(0.0), "time_s": num(0.0),
        "cards": list_of(record({"symbol": text(), "error_m": list_of(num(), 2),
                                 "error_phi_rad": num(), "sd": list_of(num(0.0), 3),
                                 "mahalanobis": num(0.0), "path_m": num()}))}), 1),
})


# starting anywhere and recovering from a missed leg (ceilnav.experiments.recovery)
def _start_anywhere(size, *, workers, executor, progress):
    from .experiments.recovery import start_anywhere_results

    return start_anywhere_results(size, workers=workers, executor=executor, progress=progress)


def _missed_leg(size, *, workers, executor, progress):
    from .experiments.recovery import missed_leg_results

    return missed_leg_results(size, workers=workers, executor=executor, progress=progress)


_RATE = {"reached": whole(0), "low": _SHARE, "high": _SHARE}
_START_RECORDS = record({"worlds": list_of(record({
    "world": text(), "area_m": list_of(num(), 4), "budget_m": num(0.0), "missions": whole(1),
    **_RATE,
    "rows": list_of(record({"lo_m": num(0.0), "hi_m": num(0.0, nullable=True), "n": whole(0),
                            "reached": whole(0), "low": _NULLABLE_SHARE,
                            "high": _NULLABLE_SHARE,
                            "mean_search_m": num(0.0, nullable=True)}), 1),
    "records": list_of(record({
        "start_pose_world": list_of(num(), 3), "target": text(), "nearest_card_m": num(0.0),
        "reached": whole(0, 1), "reason": text(), "visited": list_of(text()),
        "search_count": whole(0), "search_distance_m": num(0.0), "time_s": num(0.0)}), 1),
}), 1)})
_MISSED_RECORDS = record({
    "start": text(), "target": text(), "symbol": text(), "budget_m": num(0.0),
    "missions": whole(1), "paper": record(_RATE), "search": record(_RATE),
    "rows": list_of(record({
        "error_deg": num(), "n": whole(1), "paper_reached": whole(0), "paper_low": _SHARE,
        "paper_high": _SHARE, "search_reached": whole(0), "search_low": _SHARE,
        "search_high": _SHARE, "mean_search_m": num(0.0), "mean_searches": num(0.0),
        "reasons": list_of(text())}), 1),
})


def _register_all() -> None:
    from .experiments.legs import METHOD_STUDY, SPACING_STUDY
    from .experiments.settings import (
        RECOGNITION_SIZES,
        REJECTION_SEED,
        REJECTION_SIZES,
        SWEEP_SEED,
    )

    _register(Study(
        "estimation_method_chart", _method_chart, METHOD_STUDY["sizes"], METHOD_STUDY["seed"],
        _METHOD_RECORDS, ("estimation_method_chart",),
        "failure curves of the paper's and the EKF-aided guidance methods per travel "
        "direction (batched physics; ~1 h full on 2 loaded workers)"))
    _register(Study(
        "physics_spacing_chart", _spacing_chart, SPACING_STUDY["sizes"], SPACING_STUDY["seed"],
        _SPACING_RECORDS, ("physics_spacing_chart",),
        "failure curves of open-loop legs per floor, imperfection, start profile and travel "
        "direction (batched physics; ~5 min full on 2 workers)"))
    for kind in ("noise", "blur", "gain", "scale", "offset", "partial"):
        _register(Study(
            f"recognition_{kind}", _sweep_study(kind), RECOGNITION_SIZES, SWEEP_SEED,
            _SWEEP_RECORDS, (f"recognition_{kind}",),
            f"the {kind} sweep: cards and ArUco markers read under one degradation"))
    _register(Study(
        "recognition_rejection", _rejection, REJECTION_SIZES, REJECTION_SEED,
        _REJECTION_RECORDS, ("recognition_rejection",),
        "non-landmarks and damaged cards shown to the vision"))
    from .experiments.legs import BOUNDARY_STUDY

    _register(Study(
        "fast_path_boundary", _boundary, BOUNDARY_STUDY["sizes"], BOUNDARY_STUDY["seed"],
        _BOUNDARY_RECORDS, (),
        "camera-in-the-loop legs in the pymunk sandbox against the batched fast path at the "
        "worst direction's 1 % crossing, read by notebook 05 and docs/maps.md (~15-30 min full on "
        "2 workers)"))
    from .mapping.study import SURVEY_STUDY

    _register(Study(
        "survey_covariance", _survey_covariance, SURVEY_STUDY["sizes"], SURVEY_STUDY["seed"],
        _SURVEY_RECORDS, ("mapping_survey",),
        "surveys of the paper's world in the physics sandbox on miscalibrated wheels: each "
        "card's error against its 3-sigma ellipse (~5 min full)"))
    from .mapping.study import ACCURACY_STUDY

    _register(Study(
        "survey_accuracy", _survey_accuracy, ACCURACY_STUDY["sizes"], ACCURACY_STUDY["seed"],
        _ACCURACY_RECORDS, ("mapping_accuracy",),
        "surveys of the paper's world in the physics sandbox per floor (tile, wet) and "
        "sensor set (odometry, + gyro, + compass): card errors with intervals, against the "
        "path driven (~8-12 min full on 2 workers)"))
    from .experiments.recovery import RECOVERY_STUDY

    _register(Study(
        "recovery_start_anywhere", _start_anywhere, RECOVERY_STUDY["start_anywhere"],
        RECOVERY_STUDY["seed"], _START_RECORDS, ("mapping_recovery",),
        "missions from random start poses with a search, in the paper's map and its world with "
        "walls: reached against the distance from the nearest card (~4 min full on 2 workers)"))
    _register(Study(
        "recovery_missed_leg", _missed_leg, RECOVERY_STUDY["missed_leg"], RECOVERY_STUDY["seed"],
        _MISSED_RECORDS, ("mapping_recovery",),
        "the paper's mission with a card's orientation wrong on the map: the paper's guidance "
        "against the searching one (~1.5 min full on 2 workers)"))
