"""``ceilnav print-landmarks``: the landmark cards at true scale, as a PDF to print."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import fileio
from ._common import EXIT_OK, UserError, one_line, output_file, write_failed

__all__ = ["add_parser", "run"]


def _papers() -> list[str]:
    from ..landmarks import PAPER_M

    return list(PAPER_M)


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``print-landmarks`` on the subparsers ``sub``."""
    papers = _papers()
    p = sub.add_parser(
        "print-landmarks", help="write the 36 landmark cards at true scale on paper pages (PDF)"
    )
    p.add_argument("out", type=Path, metavar="OUT.pdf", help="PDF file to write (.pdf)")
    p.add_argument("--symbols", default=None,
                   help="only these card symbols (0-9, A-Z), each once, e.g. 1269 (all 36)")
    p.add_argument("--paper", default=papers[0], choices=papers,
                   help=f"paper size ({papers[0]})")
    p.add_argument("--no-mirror", action="store_true",
                   help="print the cards unmirrored (see the page note on mirroring)")
    p.add_argument("--no-marks", action="store_true",
                   help="leave out the F, B and F->B arrow marks (the arrow gives phi_deg)")
    p.set_defaults(func=run)
    return p


def _symbols(text: str | None) -> str:
    from ..landmarks import SYMBOLS

    if text is None:
        return SYMBOLS
    if not text:
        raise UserError(f"--symbols is empty; give symbols of {SYMBOLS}, e.g. 1269")
    bad = sorted(set(text) - set(SYMBOLS))
    if bad:
        raise UserError(f"--symbols {text}: {''.join(bad)} not a card symbol; expected "
                        f"characters of {SYMBOLS}")
    dup = sorted({s for s in text if text.count(s) > 1})
    if dup:
        raise UserError(f"--symbols {text}: symbol(s) {''.join(dup)} given more than once; "
                        f"give each symbol once")
    return text


def run(args: argparse.Namespace) -> int:
    """Check the output, the symbols and that the card fits the paper, then write the PDF."""
    from ..landmarks import PAPER_M, cards_page_layout, write_cards_pdf

    out = output_file("OUT.pdf", args.out, (".pdf",), None, stem="landmarks")
    symbols = _symbols(args.symbols)
    try:
        cards_page_layout(paper=args.paper)
    except ValueError as exc:
        fits = []
        for name in PAPER_M:
            try:
                cards_page_layout(paper=name)
                fits.append(name)
            except ValueError:
                pass
        hint = f"use --paper {fits[0]}" if fits else "no supported paper size is large enough"
        raise UserError(f"the card design does not fit on {args.paper}: {exc}; {hint}") from None
    try:
        path = write_cards_pdf(out, symbols=symbols, mirror=not args.no_mirror, paper=args.paper,
                               marks=not args.no_marks)
    except fileio.InputFileError as exc:  # the disk filled up, the file became read-only
        raise write_failed("OUT.pdf", exc) from None
    except ValueError as exc:
        raise UserError(one_line(exc)) from None
    except OSError as exc:
        raise UserError(f"OUT.pdf {out}: cannot write: {exc.strerror or exc}") from None
    print(path)
    return EXIT_OK
