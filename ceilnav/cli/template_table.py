"""Ship the precomputed tables again: ``python -m ceilnav.cli.template_table [--check]``.

A development tool, like :mod:`.readme` (not a ``ceilnav`` subcommand). Two
files in ``ceilnav/data/`` spare every process the work of rasterising and
observing the 36 default cards:

- ``default_table.json``: :func:`ceilnav.recognition.compute_default_table` for
  the paper's camera (:mod:`ceilnav.template_store`);
- ``card_centres.json``: F and B of each default card in the card frame, from
  the design's 0.25 mm raster (``ceilnav.landmarks._raster``).

Each carries a digest of its inputs and is used only when they match. This
module recomputes and writes both; ``--check`` only compares and exits 1 if
either is stale. Run it after a change to the cards, the font, the camera, the
scene colours or the vision.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from .. import fileio

__all__ = ["main", "stale_reason", "write_centres"]


def write_centres(path=None):
    """Compute F and B of every default card from its raster and write them (returns the path)."""
    from ..landmarks import CENTRES_PATH, DEFAULT_DESIGN, design_digest, raster_centres

    path = CENTRES_PATH if path is None else path
    rows = {s: [v.tolist() for v in raster_centres(DEFAULT_DESIGN, s)]
            for s in DEFAULT_DESIGN.symbols}
    body = ",\n".join(f"  {json.dumps(s)}: {json.dumps(v)}" for s, v in rows.items())
    with fileio.atomic_write(path, "w") as fh:  # whole or not at all
        fh.write(f'{{\n "format": 1,\n "digest": "{design_digest(DEFAULT_DESIGN)}",\n'
                 f' "centres": {{\n{body}\n }}\n}}\n')
    return path


def stale_reason(tol: float = 1e-8) -> str | None:
    """Why a shipped table differs from the recomputed one, or None if neither does.

    Differs: missing or made for other inputs, another symbol order, or more
    than ``tol`` in a coordinate or |F - B| (metres), phi (radians) or a mass share.
    """
    from ..landmarks import DEFAULT_DESIGN, design_digest, raster_centres, shipped_centres
    from ..recognition import compute_default_table
    from ..robot import RobotParams
    from ..template_store import load_templates

    centres = shipped_centres(design_digest(DEFAULT_DESIGN))
    if centres is None or list(centres) != list(DEFAULT_DESIGN.symbols):
        return "no card centres are shipped for the current cards and font"
    for s, fb in centres.items():
        worst = max(float(np.abs(a - b).max())
                    for a, b in zip(fb, raster_centres(DEFAULT_DESIGN, s), strict=True))
        if worst > tol:
            return f"the centres of card {s!r} differ by {worst:.3g} m"
    stored = load_templates(RobotParams())
    if stored is None:
        return "no template table is shipped for the current cards, camera, colours and vision"
    fresh = compute_default_table(RobotParams()).templates
    if [t["symbol"] for t in stored] != [t.symbol for t in fresh]:
        return "the template table's symbols differ"
    for a, b in zip(stored, fresh, strict=True):
        worst = max(float(np.abs(a["points"] - b.points).max()), abs(a["fb_m"] - b.fb_m),
                    abs(a["phi_rad"] - b.phi_rad),
                    float(np.abs(a["mass_fractions"] - b.mass_fractions).max()))
        if worst > tol:
            return f"template {b.symbol!r} differs by {worst:.3g}"
    return None


def main(argv: list[str] | None = None) -> int:
    """Write (or with ``--check`` compare) the shipped tables; 1 if stale under ``--check``."""
    p = argparse.ArgumentParser(prog="python -m ceilnav.cli.template_table",
                                description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if stale")
    args = p.parse_args(argv)
    if args.check:
        reason = stale_reason()
        print("shipped tables are current" if reason is None
              else f"a shipped table is stale: {reason}")
        return 0 if reason is None else 1
    from ..landmarks import shipped_centres
    from ..recognition import compute_default_table
    from ..robot import RobotParams
    from ..template_store import dump_templates

    print(f"wrote {write_centres()}")
    shipped_centres.cache_clear()
    params = RobotParams()
    print(f"wrote {dump_templates(compute_default_table(params).templates, params)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
