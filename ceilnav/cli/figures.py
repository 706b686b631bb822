"""``ceilnav figures``: regenerate the registered figures into a folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from ._common import EXIT_OK, UserError, add_progress, progress_bar

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``figures`` on the subparsers ``sub``."""
    p = sub.add_parser("figures", help="regenerate every registered figure into figures/")
    p.add_argument("--out", type=Path, default=Path("figures"), help="output folder (figures/)")
    p.add_argument(
        "--only", action="append", metavar="NAME", help="make only this figure (repeatable)"
    )
    p.add_argument("--list", action="store_true", help="list the registered figures and exit")
    add_progress(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """List the figures, or write them (names checked before the first is drawn)."""
    from .. import figures

    if args.list:
        for name in figures.names():
            print(f"{name:32s} {figures.get(name).caption}")
        return EXIT_OK
    try:
        todo = figures.names() if not args.only else [figures.get(n).name for n in args.only]
    except KeyError as exc:
        raise UserError(exc.args[0]) from None
    if args.out.exists() and not args.out.is_dir():
        raise UserError(f"--out {args.out} is a file; expected a folder")
    bar = progress_bar(args, len(todo), "figures", "figure")
    try:
        for name in todo:
            written = figures.generate(args.out, only=[name])[0]
            if bar is not None:
                bar.update(1)
            print(f"{written.status:9s} {written.path}", flush=True)
    except OSError as exc:
        raise UserError(f"cannot write into {args.out}: {exc.strerror or exc}") from None
    finally:
        if bar is not None:
            bar.close()
    return EXIT_OK
