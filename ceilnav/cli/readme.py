"""Keep the outputs quoted in README.md and docs/*.md true: ``python -m ceilnav.cli.readme``.

A quoted output in the README is a fenced block right after a marker line

    <!-- output of: ceilnav mission --from 2 --to 7 -->

This module runs each marked command (``python -m ceilnav ...`` in a fresh
process, from the repository's top folder) and compares its stdout with the
block (a progress bar goes to stderr, which is not compared);
``python -m ceilnav.cli.readme`` rewrites the blocks of README.md and every page
of docs/ in place (run it after a change that moves the numbers, e.g. new
cards), ``--check`` only reports and
exits 1 if a block is stale. ``tests/test_cli.py`` runs the check, so it is the
single place that fails when the README's quoted numbers go stale.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from .. import fileio

__all__ = ["QuotedOutput", "quoted_outputs", "run_command", "refresh", "documents", "main"]

_MARKER = re.compile(r"^<!-- output of: ceilnav (?P<args>.+?) -->\n```[a-z]*\n(?P<body>.*?)^```$",
                     re.MULTILINE | re.DOTALL)


@dataclass(frozen=True)
class QuotedOutput:
    """One marked block: the command's arguments, the quoted text and its span in the file."""

    args: tuple[str, ...]
    quoted: str
    start: int
    end: int


def quoted_outputs(text: str) -> list[QuotedOutput]:
    """The marked output blocks of a README text, in order."""
    return [QuotedOutput(tuple(shlex.split(m["args"])), m["body"], m.start("body"), m.end("body"))
            for m in _MARKER.finditer(text)]


def run_command(args, cwd: Path | None = None) -> str:
    """Stdout of ``python -m ceilnav ARGS`` in a fresh process (raises on an exit status > 1)."""
    cmd = [sys.executable, "-m", "ceilnav", *args]
    res = subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, check=False)
    if res.returncode > 1:
        raise RuntimeError(f"{shlex.join(cmd)} exited {res.returncode}: {res.stderr.strip()}")
    return res.stdout


def documents(top: Path) -> list[Path]:
    """The pages whose quoted outputs are kept true: README.md and docs/*.md under ``top``."""
    return [top / "README.md", *sorted((top / "docs").glob("*.md"))]


def refresh(readme: Path, check: bool = False, cwd: Path | None = None) -> list[str]:
    """Rewrite (or with ``check`` only compare) every marked block; return the stale commands.

    The commands run in ``cwd`` (default: the page's folder), where relative paths in them
    are resolved.
    """
    text = readme.read_text(encoding="utf-8")
    stale, out, pos = [], [], 0
    for q in quoted_outputs(text):
        actual = run_command(q.args, cwd=cwd or readme.parent)
        if actual != q.quoted:
            stale.append("ceilnav " + shlex.join(q.args))
        out.append(text[pos:q.start] + actual)
        pos = q.end
    out.append(text[pos:])
    if stale and not check:
        with fileio.atomic_write(readme, "w") as fh:  # whole or not at all
            fh.write("".join(out))
    return stale


def main(argv: list[str] | None = None) -> int:
    """``python -m ceilnav.cli.readme [--check] [TOP]``: README.md and docs/*.md under TOP."""
    p = argparse.ArgumentParser(prog="python -m ceilnav.cli.readme", description=__doc__)
    p.add_argument("top", nargs="?", type=Path, default=Path("."),
                   help="the repository's top folder (default: the current folder)")
    p.add_argument("--check", action="store_true", help="only compare; exit 1 if a block is stale")
    args = p.parse_args(argv)
    stale = [cmd for page in documents(args.top)
             for cmd in refresh(page, check=args.check, cwd=args.top)]
    for cmd in stale:
        print(f"{'stale' if args.check else 'refreshed'}: {cmd}")
    return 1 if (stale and args.check) else 0


if __name__ == "__main__":
    raise SystemExit(main())
