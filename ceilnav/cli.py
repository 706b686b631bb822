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


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {value}")
    return value


def _cmd_figures(args: argparse.Namespace) -> int:
    from . import figures

    if args.list:
        for name in figures.names():
            print(f"{name:32s} {figures.get(name).caption}")
        return 0
    try:
        written = figures.generate(args.out, only=args.only)
    except KeyError as exc:
        raise UserError(exc.args[0]) from None
    except OSError as exc:
        raise UserError(f"cannot write into {args.out}: {exc.strerror or exc}") from None
    for w in written:
        print(f"{w.status:9s} {w.path}")
    return 0


def _cmd_print_landmarks(args: argparse.Namespace) -> int:
    from .landmarks import SYMBOLS, write_cards_pdf

    symbols = SYMBOLS if args.symbols is None else args.symbols
    try:
        path = write_cards_pdf(args.out, symbols=symbols, mirror=not args.no_mirror)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    print(path)
    return 0


def _cmd_mission(args: argparse.Namespace) -> int:
    from .mission import mission_main

    degradation = None
    if args.noise or args.gain != 1.0 or args.blur or args.bayer:
        from .camera import Degradation

        try:
            degradation = Degradation(noise_sigma=args.noise, gain=args.gain,
                                      defocus_sigma_px=args.blur, bayer=args.bayer)
        except ValueError as exc:
            raise UserError(str(exc)) from None
    return mission_main(
        degradation=degradation,
        from_symbol=args.start,
        to_symbol=args.target,
        map_path=args.map,
        seed=args.seed,
        json_out=args.json,
        plot_path=args.plot,
        animate_path=args.animate,
    )


def _cmd_recognize(args: argparse.Namespace) -> int:
    from .experiments import recognize_main

    return recognize_main(seed=args.seed, quick=args.quick)


def _cmd_route_table(args: argparse.Namespace) -> int:
    from .routemap import table_main

    return table_main(map_path=args.map, computed=args.computed)


def _cmd_bench(args: argparse.Namespace) -> int:
    import numpy as np

    from .experiments import bench_vision, format_bench
    from .mission import bench_mission

    print("vision: observe + classify against cv2.aruco on the same frames")
    result = bench_vision(n_frames=args.frames, rng=np.random.default_rng(args.seed),
                          repeats=args.repeats)
    print(format_bench(result))
    if not args.no_mission:
        m = bench_mission(seed=args.seed)
        print()
        print("mission: the paper's 2 -> 7 with camera rendering and vision, one OpenCV thread")
        print(f"simulated {m['sim_time_s']:.1f} s in {m['wall_time_s']:.2f} s wall "
              f"({m['cpu_time_s']:.2f} s CPU), {m['frames']} frames, "
              f"{m['ms_per_frame']:.2f} ms/frame")
        print(f"real-time factor: {m['real_time_factor']:.0f}x wall, "
              f"{m['cpu_real_time_factor']:.0f}x CPU (target >= 50x)")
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

    p = sub.add_parser(
        "mission",
        help="run a guidance mission with the camera in the loop (default: the paper's 2 -> 7)",
    )
    p.add_argument("--from", dest="start", default="2", metavar="SYMBOL",
                   help="start landmark; the robot starts directly under it (2)")
    p.add_argument("--to", dest="target", default="7", metavar="SYMBOL", help="target landmark (7)")
    p.add_argument("--map", type=Path, default=None, metavar="FILE",
                   help="route map JSON file (the paper's map of Figure 5 by default)")
    p.add_argument("--seed", type=int, default=0, help="seed of the start heading (0)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")
    p.add_argument("--plot", type=Path, default=None, metavar="OUT.png", help="write the path plot")
    p.add_argument("--animate", type=Path, default=None, metavar="OUT.gif",
                   help="write an animation of the run")
    p.add_argument("--noise", type=float, default=0.0, metavar="SIGMA",
                   help="sensor noise on every frame, grey levels (0)")
    p.add_argument("--gain", type=float, default=1.0, help="illumination gain (1)")
    p.add_argument("--blur", type=float, default=0.0, metavar="PX",
                   help="defocus blur sigma, pixels (0)")
    p.add_argument("--bayer", action="store_true",
                   help="sample a Bayer mosaic and demosaic it, as the paper's sensor")
    p.set_defaults(func=_cmd_mission)

    p = sub.add_parser(
        "recognize",
        help="the paper's recognition experiment (36 x 10 orientations) and degradation sweeps",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of orientations and noise (0)")
    p.add_argument("--quick", action="store_true", help="a smaller run (for a smoke test)")
    p.set_defaults(func=_cmd_recognize)

    p = sub.add_parser(
        "print-landmarks", help="write the 36 landmark cards at true scale on A4 pages (PDF)"
    )
    p.add_argument("out", type=Path, metavar="OUT.pdf", help="PDF file to write")
    p.add_argument("--symbols", default=None, help="only these symbols, e.g. 1269 (all 36)")
    p.add_argument("--no-mirror", action="store_true",
                   help="print the cards unmirrored (see the page note on mirroring)")
    p.set_defaults(func=_cmd_print_landmarks)

    p = sub.add_parser(
        "bench", help="time vision (vs cv2.aruco) and the mission's real-time factor"
    )
    p.add_argument("--frames", type=_positive_int, default=40, help="frames of each kind (40)")
    p.add_argument("--repeats", type=_positive_int, default=5,
                   help="timing passes over the frames (5)")
    p.add_argument("--seed", type=int, default=0, help="seed of the frames (0)")
    p.add_argument("--no-mission", action="store_true", help="skip the mission benchmark")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser("route-table", help="print a route map's table in the layout of Table 2")
    p.add_argument("--map", type=Path, default=None, metavar="FILE",
                   help="route map JSON file (the paper's map by default)")
    p.add_argument("--computed", action="store_true",
                   help="recompute the routes from the links (shortest paths) before printing")
    p.set_defaults(func=_cmd_route_table)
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
    except BrokenPipeError:  # output piped into e.g. `head`
        sys.stderr.close()
        return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
