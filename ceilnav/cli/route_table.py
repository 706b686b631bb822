"""``ceilnav route-table``: a route map's table in the layout of the paper's Table 2."""

from __future__ import annotations

import argparse

from ._common import EXIT_OK, load_map

__all__ = ["add_parser", "run"]


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``route-table`` on the subparsers ``sub``."""
    p = sub.add_parser("route-table", help="print a route map's table in the layout of Table 2")
    p.add_argument("--map", default=None, metavar="FILE|NAME",
                   help="route map: a JSON file or a shipped map (paper, corridor); "
                        "the paper's map by default")
    p.add_argument("--computed", action="store_true",
                   help="recompute the routes from the links (shortest paths) before printing")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Print Table 2 of the map (marginal legs are printed as warnings, not refused)."""
    rm = load_map("route-table", args.map, force=None)
    if args.computed:
        rm = rm.with_computed_routes()
    print(rm.format_table())
    return EXIT_OK
