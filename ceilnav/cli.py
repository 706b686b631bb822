"""Command-line interface: ``python -m ceilnav <command> ...``.

Errors a user can cause (a bad argument, a malformed file, an unknown name)
print one clear line on stderr and exit with status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["main", "build_parser"]


class UserError(Exception):
    """An error caused by the user's input; printed as one line, exit status 2."""


def _cmd_figures(args: argparse.Namespace) -> int:
    from . import figures

    if args.list:
        for name in figures.names():
            print(f"{name:32s} {figures.get(name).caption}")
        return 0
    try:
        paths = figures.generate(args.out, only=args.only)
    except KeyError as exc:
        raise UserError(exc.args[0]) from None
    for path in paths:
        print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="python -m ceilnav",
        description="Image-based robot guidance with artificial ceiling landmarks "
        "(Shih & Ku 2016), reproduced and extended.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    p = sub.add_parser("figures", help="regenerate every registered figure into figures/")
    p.add_argument("--out", type=Path, default=Path("figures"), help="output folder (figures/)")
    p.add_argument(
        "--only", action="append", metavar="NAME", help="make only this figure (repeatable)"
    )
    p.add_argument("--list", action="store_true", help="list the registered figures and exit")
    p.set_defaults(func=_cmd_figures)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"ceilnav {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
