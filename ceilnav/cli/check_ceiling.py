"""``ceilnav check-ceiling PHOTO``: will the cards be read on this ceiling?

Before printing anything, photograph the ceiling (phone pointing straight up).
The command lays every card at many poses on the photo (tiled under the
package's camera, :class:`ceilnav.camera.CeilingCamera`), runs the vision and
the recognition (:func:`ceilnav.ceilings.survey`), and reports the share named,
any misnamed, false detections on the bare photo and the share of the photo
that looks like a card's yellow or blue (outlined on ``--plot``).

The photo's scale is ``--metres-per-pixel``, or follows from
``--ceiling-height-m`` (the phone's distance below the ceiling) with a phone's
usual main camera, a horizontal field of view of 66 deg.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .. import fileio
from ._common import (
    EXIT_OK,
    EXIT_SHORT,
    UserError,
    add_progress,
    count_arg,
    float_arg,
    one_line,
    output_file,
    progress_bar,
    say,
    seed_arg,
    write_failed,
)

__all__ = ["add_parser", "run", "PHONE_HFOV_DEG"]

#: Horizontal field of view of a phone's main camera (a 26 mm equivalent lens), degrees.
PHONE_HFOV_DEG = 66.0


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``check-ceiling`` on the subparsers ``sub``."""
    p = sub.add_parser("check-ceiling", help="will the cards be read on the ceiling in this photo?")
    p.add_argument("photo", type=Path, help="a photo of the ceiling (PNG, JPEG, ...)")
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--metres-per-pixel", type=float_arg(0.0, 0.1, low_open=True),
                       metavar="M", help="ceiling size of one photo pixel, metres, in (0, 0.1] "
                       "(default: from --ceiling-height-m)")
    scale.add_argument("--ceiling-height-m", type=float_arg(0.0, 50.0, low_open=True),
                       metavar="H", help="distance of the phone below the ceiling, metres, in "
                       f"(0, 50] (horizontal field of view {PHONE_HFOV_DEG:g} deg; 1.5)")
    p.add_argument("--symbols", default=None,
                   help="the cards to try, each once, e.g. 0123AB (all 36)")
    p.add_argument("--views", type=count_arg(1, 100000), default=72,
                   help="views with a whole card, 1-100000 (72)")
    p.add_argument("--seed", type=seed_arg(), default=0,
                   help="seed of the poses, 0 <= N < 2**63 (0)")
    p.add_argument("--plot", type=Path, default=None, metavar="OUT.png",
                   help="write the photo with its card-coloured regions outlined (.png; "
                        "appended if no extension)")
    add_progress(p)
    p.set_defaults(func=run)
    return p


def _read_photo(path: Path, ceiling_photos):
    """The photo, refused from its header when too large and with the decoder's own
    complaint (libpng, libjpeg) inside the one-line message, not beside it.
    """
    try:
        size = fileio.image_size(path)
    except fileio.InputFileError as exc:
        raise UserError(f"photo {exc}") from None
    limit = ceiling_photos.MAX_PHOTO_PIXELS
    if size is not None and size[0] * size[1] > limit:
        raise UserError(f"photo {path}: {size[0]} x {size[1]} pixels; at most {limit / 1e6:g} "
                        f"megapixels are read (scale it down first)")
    photo, error = None, None
    with fileio.captured_stderr() as said:
        try:
            photo = ceiling_photos.read_photo(path)
        except ValueError as exc:
            error = one_line(exc)
    why = " ".join(said[0].split())
    if photo is None:
        raise UserError(f"{error} (the decoder said: {why})" if why else error)
    if why:  # decoded, with a complaint (a truncated JPEG): say so on the house's line
        say("check-ceiling", "warning", f"photo {path}: the decoder said: {why}")
    return photo


def _diagnose(args, ceiling, symbols, photo_shape):
    """:func:`ceilnav.ceilings.diagnose` with a progress bar over its views (after 2 s)."""
    import numpy as np

    from .. import ceilings

    bar = []  # made at the first view, when diagnose says how many views it runs

    def step(_done: int, total: int) -> None:
        if not bar:
            bar.append(progress_bar(args, total, f"check-ceiling {args.photo.name}", "views"))
        if bar[0] is not None:
            bar[0].update(1)

    try:
        return ceilings.diagnose(ceiling, np.random.default_rng(args.seed), args.views,
                                 symbols=symbols, photo_shape=photo_shape, progress=step)
    finally:
        if bar and bar[0] is not None:
            bar[0].close()


def run(args: argparse.Namespace) -> int:
    """0 when every whole card is named and nothing is misnamed or named on the bare photo."""
    import numpy as np

    from .. import ceiling_photos
    from ..landmarks import SYMBOLS

    symbols = None
    if args.symbols is not None:
        bad = sorted(set(args.symbols) - set(SYMBOLS))
        if bad or not args.symbols:
            raise UserError(f"--symbols must be characters of {''.join(SYMBOLS)}, got "
                            f"{args.symbols!r}")
        dup = sorted({c for c in args.symbols if args.symbols.count(c) > 1})
        if dup:
            raise UserError(f"--symbols {args.symbols}: symbol(s) {''.join(dup)} given more "
                            f"than once; give each symbol once")
        symbols = args.symbols
    plot = (None if args.plot is None
            else output_file("--plot", args.plot, (".png",), ".png", stem="ceiling-check"))
    photo = _read_photo(args.photo, ceiling_photos)
    if args.metres_per_pixel is not None:
        mpp = args.metres_per_pixel
    else:
        height = 1.5 if args.ceiling_height_m is None else args.ceiling_height_m
        mpp = 2.0 * height * math.tan(math.radians(PHONE_HFOV_DEG / 2)) / photo.shape[1]
    try:
        ceiling = ceiling_photos.from_photo(photo, mpp, name=args.photo.name)
        d = _diagnose(args, ceiling, symbols, photo.shape)
        s = d.survey
    except ValueError as exc:
        raise UserError(str(exc)) from None
    coloured = float(np.count_nonzero(ceiling_photos.card_coloured(photo))) / photo[..., 0].size
    print(f"photo {args.photo.name}: {photo.shape[1]} x {photo.shape[0]} px at {mpp * 1e3:.3g} "
          f"mm/px ({photo.shape[1] * mpp:.2f} x {photo.shape[0] * mpp:.2f} m)")
    print(f"whole cards named {s.named}/{s.whole} ({100 * s.named_share:.1f} %), "
          f"misnamed {s.misnamed}")
    print(f"half-seen cards named {s.half_named}/{s.half}, "
          f"bare views with a detection {s.bare_named}/{s.bare}")
    print(f"card-coloured share of the photo {100 * coloured:.2f} %")
    print(f"recognition margin {d.margin_m * 1e3:.2f} mm (the smallest distance between two "
          f"templates); in these views the true template was nearest by at least "
          f"{s.min_margin_m * 1e3:.1f} mm")
    for line in d.sentences():
        print(line)
    if plot is not None:
        title = f"named {s.named}/{s.whole}, misnamed {s.misnamed}, false {s.bare_named}/{s.bare}"
        try:  # whole or not at all; a full disk is a message, not libpng's line
            with fileio.captured_stderr() as said, fileio.atomic_path(plot) as tmp:
                ceiling_photos.write_check_plot(tmp, photo, title)
        except fileio.InputFileError as exc:
            raise write_failed("--plot", exc) from None
        except ValueError as exc:
            why = f" ({' '.join(said[0].split())})" if said and said[0] else ""
            raise UserError(f"--plot {plot}: cannot write the PNG{why}") from exc
        print(f"plot written to {plot}")
    ok = s.named == s.whole and s.misnamed == 0 and s.bare_named == 0 and s.half_named == 0
    return EXIT_OK if ok else EXIT_SHORT
