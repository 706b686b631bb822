"""``ceilnav recognize``: the paper's recognition experiment and the degradation sweeps.

The experiment and its table are :func:`ceilnav.experiments.recognize_main`
(called as it is); this module adds the argument checks and a progress line.
"""

from __future__ import annotations

import argparse
import sys

from ._common import add_progress, progress_bar, seed_arg

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``recognize`` on the subparsers ``sub``."""
    p = sub.add_parser(
        "recognize",
        help="the paper's recognition experiment (36 x 10 orientations) and degradation sweeps",
    )
    p.add_argument("--seed", type=seed_arg(), default=0,
                   help="seed of orientations and noise, 0 <= N < 2**63 (0)")
    p.add_argument("--quick", action="store_true", help="a smaller run (for a smoke test)")
    add_progress(p)
    p.set_defaults(func=run)
    return p


class _Counting:
    """A text stream that forwards to stdout and ticks a progress bar at every line."""

    def __init__(self, bar) -> None:
        self._bar = bar

    def write(self, text: str) -> int:
        n = sys.stdout.write(text)
        sys.stdout.flush()
        if self._bar is not None and "\n" in text:
            self._bar.update(text.count("\n"))
        return n

    def flush(self) -> None:
        sys.stdout.flush()


def run(args: argparse.Namespace) -> int:
    """0 when the paper's experiment is 100 % and no non-landmark is named, else 1."""
    from ..experiments import recognize_main

    # recognize_main has no progress hook: the bar counts the table's lines as they come.
    bar = progress_bar(args, None, "recognize", "lines")
    try:
        return recognize_main(stream=_Counting(bar), seed=args.seed, quick=args.quick)
    finally:
        if bar is not None:
            bar.close()
