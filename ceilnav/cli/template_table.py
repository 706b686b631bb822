"""Ship the default template table again: ``python -m ceilnav.cli.template_table [--check]``.

A development tool, like :mod:`.readme` (not a ``ceilnav`` subcommand): it
recomputes :func:`ceilnav.recognition.compute_default_table` for the paper's
camera and writes it to ``ceilnav/data/default_table.json``
(:mod:`ceilnav.template_store`); ``--check`` only compares and exits 1 if the
shipped table is stale. Run it after a change to the cards, the camera, the
scene colours or the vision.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

__all__ = ["main", "stale_reason"]


def stale_reason(tol: float = 1e-8) -> str | None:
    """Why the shipped table differs from the recomputed one, or None if it does not.

    Differs: another symbol order, or more than ``tol`` in a feature-point
    coordinate or |F - B| (metres), phi (radians) or a mass share.
    """
    from ..recognition import compute_default_table
    from ..robot import RobotParams
    from ..template_store import load_templates

    stored = load_templates(RobotParams())
    if stored is None:
        return "no table is shipped for the current inputs (cards, camera, colours, vision)"
    fresh = compute_default_table(RobotParams()).templates
    if [t["symbol"] for t in stored] != [t.symbol for t in fresh]:
        return "the symbols differ"
    for a, b in zip(stored, fresh, strict=True):
        worst = max(float(np.abs(a["points"] - b.points).max()), abs(a["fb_m"] - b.fb_m),
                    abs(a["phi_rad"] - b.phi_rad),
                    float(np.abs(a["mass_fractions"] - b.mass_fractions).max()))
        if worst > tol:
            return f"template {b.symbol!r} differs by {worst:.3g}"
    return None


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) the shipped default table; 1 if stale under --check."""
    p = argparse.ArgumentParser(prog="python -m ceilnav.cli.template_table",
                                description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if stale")
    args = p.parse_args(argv)
    if args.check:
        reason = stale_reason()
        print("shipped default table is current" if reason is None
              else f"shipped default table is stale: {reason}")
        return 0 if reason is None else 1
    from ..recognition import compute_default_table
    from ..robot import RobotParams
    from ..template_store import dump_templates

    params = RobotParams()
    print(f"wrote {dump_templates(compute_default_table(params).templates, params)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
