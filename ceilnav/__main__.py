"""``python -m ceilnav``: see :mod:`ceilnav.cli`."""

from .cli import main

raise SystemExit(main(prog="python -m ceilnav"))
