"""What every subcommand shares: the error type, one error printer, argument types, progress.

Exit statuses (:data:`EXIT_OK` ...) mean one thing each:

- 0 success (``mission``: the target was reached);
- 1 the run finished with a negative outcome (``mission``: stopped short of the
  target; ``recognize``: the paper's experiment below 100 % or a non-landmark named);
- 2 a user error: bad usage, a bad value, an unreadable or undrivable map, an
  output that cannot be written (checked before the work starts);
- 3 an internal error: an unexpected exception, reported as one line
  ``ceilnav <command>: internal error: ...`` (a bug: please report it).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

from .. import fileio, validate

EXIT_OK = 0
EXIT_SHORT = 1
EXIT_USAGE = 2
EXIT_INTERNAL = 3

#: Progress bars appear only once a run has taken this long (seconds).
PROGRESS_DELAY_S = 2.0


#: glibc's mallopt parameters and the values :func:`keep_freed_heap` sets: arrays below
#: 16 MiB come from the heap, and the heap is trimmed only above 64 MiB free at its top.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_HEAP = {_M_MMAP_THRESHOLD: 16 << 20, _M_TRIM_THRESHOLD: 64 << 20}


def keep_freed_heap() -> bool:
    """Let glibc keep freed heap memory for reuse (a process-wide setting: for a command
    run as a program only, see :func:`ceilnav.cli.main`). True if it was set.

    A mission frees its frame-sized arrays in bursts; by default glibc then gives the top
    of the heap back to the system, and the next frames fault the same pages in again:
    about 20,000 page faults in the paper's 60 s mission, some 10 % of the process's CPU
    time. With a fixed 16 MiB mmap threshold and a 64 MiB trim threshold (what
    ``MALLOC_MMAP_THRESHOLD_`` and ``MALLOC_TRIM_THRESHOLD_`` would set) the pages stay.
    Nothing is done on another C library or when either variable is set by the user.
    """
    if os.environ.get("MALLOC_MMAP_THRESHOLD_") or os.environ.get("MALLOC_TRIM_THRESHOLD_"):
        return False
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version"):  # glibc only (musl's mallopt is a stub)
            return False
        return all(libc.mallopt(param, value) == 1 for param, value in _HEAP.items())
    except (OSError, AttributeError):
        return False


class UserError(Exception):
    """An error caused by the user's input; printed as one line, exit status 2."""


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (a KeyError's without its quotes)."""
    msg = exc.args[0] if (isinstance(exc, KeyError) and exc.args) else str(exc)
    return " ".join(str(msg).split()) or type(exc).__name__


def say(command: str | None, kind: str, message: str) -> None:
    """Print ``ceilnav <command>: <kind>: <message>`` as one line on stderr."""
    where = f"ceilnav {command}" if command else "ceilnav"
    text = " ".join(str(message).split())
    print(f"{where}: {kind}: {text}", file=sys.stderr, flush=True)


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line with the house prefix, status 2."""

    command: str | None = None

    def error(self, message: str):  # noqa: D102 - argparse's hook
        say(self.command, "error", f"{message} (see --help)")
        raise SystemExit(EXIT_USAGE)


# -- argument types (argparse prefixes "argument --name:") ---------------------------------
def _arg(check, name: str):
    def convert(text: str):
        try:
            return check(name, text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{name} ")) from None

    convert.__name__ = name
    return convert


def _number(name: str, text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{name} must be a number, got {text!r}") from None


def seed_arg():
    """A seed: whole number in [0, 2**63)."""
    return _arg(validate.seed, "seed")


def count_arg(low: int, high: int):
    """A whole number in [low, high]."""
    return _arg(lambda n, t: validate.count(n, t, low, high), "count")


def float_arg(low: float | None, high: float | None, *, low_open: bool = False):
    """A finite number in [low, high] (``(low, high]`` with ``low_open``)."""
    return _arg(lambda n, t: validate.in_range(n, _number(n, t), low, high, low_open=low_open),
                "number")


def add_progress(p: argparse.ArgumentParser) -> None:
    """``--progress/--no-progress`` (default on: a bar on stderr after 2 s, tty or not)."""
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=True,
                   help=f"show a progress bar on stderr once the run takes more than "
                        f"{PROGRESS_DELAY_S:g} s, also when stderr is not a terminal (on)")


def progress_bar(args, total: float | None, desc: str, unit: str):
    """A tqdm bar on stderr, or None with ``--no-progress``.

    Shown after :data:`PROGRESS_DELAY_S` and redrawn every 0.1 s on a terminal;
    otherwise first drawn after 5 s and redrawn every 5 s (a log file gets a line
    every 5 s, not a flood). The bar (and tqdm's import, ~25 ms) is made only once
    the run has lasted the delay: a short run never pays for it.
    """
    if not getattr(args, "progress", False):
        return None

    def make():
        from tqdm import tqdm

        tty = bool(getattr(sys.stderr, "isatty", lambda: False)())
        return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, delay=PROGRESS_DELAY_S,
                    mininterval=0.1 if tty else 5.0, leave=False, dynamic_ncols=tty,
                    bar_format="{desc}: {percentage:3.0f}%|{bar:20}| {n:.1f}/{total:.1f} {unit} "
                               "[{elapsed}<{remaining}]" if total else None)

    return _DeferredBar(make, PROGRESS_DELAY_S)


class _DeferredBar:
    """``update``/``close`` of a tqdm bar that is made only after ``delay_s``.

    Until then the updates are summed; the bar is then made with its clock set back
    to when this object was made (tqdm's ``start_t``, ``last_print_t``), so it shows
    what a bar made at the start would show: the same delay, rate and elapsed time.
    """

    def __init__(self, make, delay_s: float) -> None:
        self._make = make
        self._delay_s = delay_s
        self._t0 = time.time()  # tqdm's clock
        self._pending = 0.0
        self._bar = make() if delay_s <= 0 else None

    def update(self, n: float = 1) -> None:
        """Advance the bar by ``n``."""
        if self._bar is None:
            self._pending += n
            if time.time() - self._t0 < self._delay_s:
                return
            self._bar = self._make()
            self._bar.start_t = self._bar.last_print_t = self._t0
            n, self._pending = self._pending, 0.0
        self._bar.update(n)

    def close(self) -> None:
        """Close the bar (nothing to do if it was never shown)."""
        if self._bar is not None:
            self._bar.close()


# -- outputs, checked before the work --------------------------------------------------------
def output_file(option: str, path: Path, suffixes: tuple[str, ...], default: str | None, *,
                stem: str = "out") -> Path:
    """Check an output file name before any work: a file (not a folder) in an existing,
    writable folder, not an existing read-only file, with one of ``suffixes``; a name
    without a suffix gets ``default`` appended (if given). Returns the path that will be
    written (write it with :func:`ceilnav.fileio.atomic_path`).

    Raises
    ------
    UserError
        Naming the option, the path and what was expected (a folder is answered with a
        file name in it: ``stem`` plus the first suffix).
    """
    text = str(path)
    expected = "/".join(suffixes)
    if text.endswith(("/", os.sep)) or path.is_dir():
        raise UserError(f"{option} {text} is a folder; give a file name such as "
                        f"{path / (stem + suffixes[0])}")
    if path.suffix == "":
        if default is None:
            raise UserError(f"{option} {text} has no extension; expected {expected}")
        path = path.with_name(path.name + default)
    if path.suffix.lower() not in suffixes:
        raise UserError(f"{option} {text}: unsupported extension {path.suffix!r}; "
                        f"expected {expected}")
    try:
        return fileio.check_writable(path, what=f"the {option} output ({expected})")
    except fileio.InputFileError as exc:
        raise UserError(f"{option} {exc}") from None


def write_failed(option: str, exc: BaseException) -> UserError:
    """The :class:`UserError` of an output that could not be written after all (a full
    disk, an immutable file): ``--plot out.png: cannot write: No space left on device``.
    """
    return UserError(f"{option} {one_line(exc)}")


# -- route maps -------------------------------------------------------------------------------
def load_map(command: str, map_arg: str | None, force: bool | None):
    """The route map of ``--map``: a shipped name (``paper``, ``corridor``), a file, or the
    paper's map. Marginal legs (:class:`ceilnav.routemap.MapWarning`) are one warning line
    each; with ``force`` False they are an error (accept them with ``--force`` or the map
    key ``"accept_marginal_legs": true``), with ``force`` None (a command that does not
    drive) only printed.
    """
    from ..routemap import SHIPPED_MAPS, MapError, MapWarning, RouteMap, shipped_map_path

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", MapWarning)
            if map_arg is None:
                rm = RouteMap.load(shipped_map_path("paper"))
            elif map_arg in SHIPPED_MAPS:
                rm = RouteMap.load(shipped_map_path(map_arg))
            else:
                rm = RouteMap.load(map_arg)
    except MapError as exc:
        raise UserError(one_line(exc)) from None
    marginal = [str(w.message) for w in caught if issubclass(w.category, MapWarning)]
    if marginal and force is False:
        more = f" (and {len(marginal) - 1} more)" if len(marginal) > 1 else ""
        raise UserError(f"{marginal[0]}{more}; pass --force or set \"accept_marginal_legs\": "
                        f"true in the map to drive it anyway")
    for msg in marginal:
        say(command, "warning", msg)
    return rm
