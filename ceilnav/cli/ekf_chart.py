"""``ceilnav ekf-chart``: the per-method design chart's study and the README's headline table."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ._common import EXIT_OK, UserError

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``ekf-chart`` on the subparsers ``sub``."""
    p = sub.add_parser("ekf-chart", help="run the per-method design chart's study (paper, ekf, "
                                         "ekf+gyro, ekf+gyro+compass) and print its table")
    p.add_argument("--size", choices=("full", "ci", "smoke"), default="smoke",
                   help="study size (ceilnav.experiments.legs.METHOD_STUDY); 'full' takes "
                        "several minutes")
    p.add_argument("--workers", type=int, default=None, help="processes (serial by default)")
    p.add_argument("--write", type=Path, default=None, metavar="JSON",
                   help="also write the study's results to this file")
    p.add_argument("--from", dest="source", type=Path, default=None, metavar="JSON",
                   help="print the table of results written before by --write (no study)")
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


def run(args: argparse.Namespace) -> int:
    """Run the study (or read its results) and print the headline table."""
    from ..experiments.legs import headline_table, method_results

    if args.source is not None:
        try:
            results = json.loads(args.source.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise UserError(f"cannot read results from {args.source}: {exc}") from None
    else:
        if args.workers is not None and not 1 <= args.workers <= 64:
            raise UserError(f"--workers must be in [1, 64], got {args.workers}")
        if args.write is not None and not args.write.parent.is_dir():
            raise UserError(f"--write {args.write}: folder {args.write.parent} does not exist")
        results = method_results(args.size, workers=args.workers)
        if args.write is not None:
            args.write.write_text(json.dumps(_clean(results), indent=1) + "\n", encoding="utf-8")
    print(headline_table(results))
    return EXIT_OK
