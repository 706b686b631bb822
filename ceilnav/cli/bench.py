"""``ceilnav bench``: vision per frame vs cv2.aruco, the EKF per frame, the real-time factor,
the wall time of the whole ``python -m ceilnav mission`` process, and the survey of the
paper's world (:func:`ceilnav.mapping.bench_survey`).
"""

from __future__ import annotations

import argparse

from ._common import EXIT_OK, count_arg, seed_arg

__all__ = ["add_parser", "run", "format_mission_bench", "bench_mission_process",
           "format_process_bench", "markdown_report", "VISION_ROWS", "MARKDOWN_ROWS",
           "PROCESS_TARGET_S", "MISSION_TARGET", "PHYSICS_MISSION_TARGET", "LEGS_TARGET_PER_S",
           "SURVEY_REPEATS"]

#: The target: the whole default mission process, imports included, in at most this (s wall).
PROCESS_TARGET_S = 1.0
#: Real-time factors the missions must keep (best of the repeats, one core): the kinematic
#: mission, and the physics sandbox's (with or without the EKF).
MISSION_TARGET, PHYSICS_MISSION_TARGET = 50.0, 60.0
#: The batched Monte Carlo on 2 workers (legs per second of wall time).
LEGS_TARGET_PER_S = 400.0


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``bench`` on the subparsers ``sub``."""
    p = sub.add_parser(
        "bench", help="time vision (vs cv2.aruco), the missions' real-time factors and the survey"
    )
    p.add_argument("--frames", type=count_arg(1, 10_000), default=40,
                   help="frames of each kind, 1-10000 (40)")
    p.add_argument("--repeats", type=count_arg(1, 100), default=5,
                   help="timing passes over the frames, timed runs of each mission (the "
                        "fastest is reported) and of the whole mission process, 1-100 (5)")
    p.add_argument("--seed", type=seed_arg(), default=0,
                   help="seed of the frames, 0 <= N < 2**63 (0)")
    p.add_argument("--no-mission", action="store_true", help="skip the mission benchmarks")
    p.add_argument("--no-physics", action="store_true",
                   help="skip the physics sandbox's mission, Monte Carlo and survey benchmarks")
    p.add_argument("--no-survey", action="store_true",
                   help="skip the surveys of the paper's world (timed the fastest of "
                        "min(--repeats, 3) runs each)")
    p.add_argument("--markdown", action="store_true",
                   help="print one Markdown table of everything measured (the table of "
                        "docs/performance.md), headed by the date, machine and load")
    p.set_defaults(func=run)
    return p


def format_mission_bench(m: dict, what: str = "mission", target: float = 50.0) -> str:
    """The lines of :func:`ceilnav.mission.bench_mission`'s record."""
    return "\n".join([
        f"{what}: the paper's 2 -> 7 with camera rendering and vision, one OpenCV thread",
        f"simulated {m['sim_time_s']:.1f} s in {m['wall_time_s']:.2f} s wall "
        f"({m['cpu_time_s']:.2f} s CPU), {m['frames']} frames, {m['ms_per_frame']:.2f} ms/frame",
        f"real-time factor: {m['real_time_factor']:.0f}x wall, "
        f"{m['cpu_real_time_factor']:.0f}x CPU (target >= {target:g}x)"
        + (f"; fastest of {m['repeats']} runs, median {m['median_real_time_factor']:.0f}x wall"
           if m.get("repeats", 1) > 1 else ""),
    ])


def bench_mission_process(runs: int = 5) -> dict:
    """Wall time of ``python -m ceilnav mission`` as a whole process, ``runs`` times.

    The command a user types: the paper's 60 s mission 2 -> 7 with default settings, in
    a fresh interpreter each time (this one's ``sys.executable`` and environment), so
    Python's start-up, every import, the template table and the mission are all in it.

    Returns
    -------
    dict
        ``runs``, ``wall_s`` (the process times, sorted), ``min_s``, ``median_s``,
        ``max_s`` and ``reached`` (every run exited 0: the target was reached).
    """
    import statistics
    import subprocess
    import sys
    import time

    walls, reached = [], True
    for _ in range(runs):
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, "-m", "ceilnav", "mission"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        walls.append(time.perf_counter() - t0)
        reached = reached and res.returncode == 0
    walls.sort()
    return {"runs": runs, "wall_s": walls, "min_s": walls[0],
            "median_s": statistics.median(walls), "max_s": walls[-1], "reached": reached}


def format_process_bench(b: dict) -> str:
    """The line of :func:`bench_mission_process`'s record."""
    return (f"mission process: python -m ceilnav mission (start-up, template table, the 60 s "
            f"mission), {b['runs']} runs: {b['min_s']:.2f} s min, {b['median_s']:.2f} s "
            f"median, {b['max_s']:.2f} s max wall (target <= {PROCESS_TARGET_S:g} s)"
            + ("" if b["reached"] else "; a run did NOT reach the target"))


def format_legs_bench(b: dict) -> str:
    """The lines of :func:`ceilnav.experiments.legs.bench_legs`'s record."""
    return "\n".join([
        f"Monte Carlo: {b['n_legs']} open-loop legs of {b['leg_m']:g} m in the physics sandbox",
        f"without rendering (batched sandbox, geometric observer, {b['workers']} "
        f"worker{'s' if b['workers'] != 1 else ''}): {b['geometric_legs_per_s']:.1f} legs/s",
        f"with rendering and vision (pymunk sandbox, serial): "
        f"{b['rendered_legs_per_s']:.2f} legs/s",
    ])


#: The rows of :func:`markdown_report`'s two tables: the vision's (one column per kind of
#: frames and ceiling, each cell the time and the ratio against ArUco on the same frames)
#: and the rest (what was measured, its target).
VISION_ROWS = (
    ("observe + classify, full frame", "observe_classify_ms", "ratio"),
    ("tracked, the default Tracker()", "carried_ms", "carried_ratio"),
    ("tracked, region search every frame", "tracked_ms", "tracked_ratio"),
    ("cv2.aruco detectMarkers, same frames", "aruco_ms", None),
)
MARKDOWN_ROWS = (
    "EKF per frame: predict with the gyro / one card update",
    "mission 2 -> 7, kinematic simulator",
    "the same mission, physics sandbox (tile)",
    "the same, --estimator ekf",
    "the same, --estimator ekf --gyro",
    "the whole python -m ceilnav mission process",
    "Monte Carlo, batched open-loop legs",
    "survey of the paper's world, kinematic simulator",
    "the same survey, physics sandbox (tile)",
)
#: Surveys of the paper's world timed by ``bench``: at most this many runs each.
SURVEY_REPEATS = 3


def markdown_report(report: dict) -> str:
    """Two Markdown tables of a ``bench`` run (``report``: what :func:`run` measured).

    ``report`` holds ``"header"`` (a line saying when and where), ``"vision"`` (the
    :func:`ceilnav.experiments.bench_vision` records), ``"ekf"``, and optionally
    ``"missions"`` (row label of :data:`MARKDOWN_ROWS` -> :func:`ceilnav.mission.bench_mission`
    record), ``"process"``, ``"legs"`` and ``"surveys"`` (row label ->
    :func:`ceilnav.mapping.bench_survey` record).
    """
    from ..experiments.bench import BENCH_TARGETS

    vision = report["vision"]
    lines = [report["header"], "",
             "| vision, ms per frame (x: ArUco's time / ours) | "
             + " | ".join(f"{r['frames']}, {r['ceiling']}" for r in vision) + " |",
             "|---|" + "---|" * len(vision)]
    for label, key, ratio in VISION_ROWS:
        cells = [f"{r[key]:.2f}" + (f" ({r[ratio]:.1f}x)" if ratio else "") for r in vision]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "Targets: " + "; ".join(
        f"{k} frames: full frame <= {v['full_ms']:g} ms and >= {v['ratio']:g}x ArUco, "
        f"tracked <= {v['tracked_ms']:g} ms" for k, v in BENCH_TARGETS.items()) + ".", "",
        "| what | measured | target |", "|---|---|---|"]
    e = report["ekf"]
    lines.append(f"| {MARKDOWN_ROWS[0]} | {e['predict_us']:.0f} us / {e['update_us']:.0f} us | |")
    for label, m in report.get("missions", {}).items():
        target = MISSION_TARGET if label == MARKDOWN_ROWS[1] else PHYSICS_MISSION_TARGET
        lines.append(f"| {label} | {m['real_time_factor']:.0f}x real time (median "
                     f"{m['median_real_time_factor']:.0f}x) | >= {target:g}x |")
    if "process" in report:
        b = report["process"]
        lines.append(f"| {MARKDOWN_ROWS[5]} | {b['min_s']:.2f} s wall (median "
                     f"{b['median_s']:.2f} s) | <= {PROCESS_TARGET_S:g} s |")
    if "legs" in report:
        b = report["legs"]
        lines.append(f"| {MARKDOWN_ROWS[6]} | {b['geometric_legs_per_s']:.0f} legs/s, "
                     f"{b['workers']} workers | >= {LEGS_TARGET_PER_S:g} legs/s |")
    for label, b in report.get("surveys", {}).items():
        from ..mapping.bench import SURVEY_TARGET_S

        target = f"< {SURVEY_TARGET_S:g} s" if b["sim"] == "kinematic" else ""
        lines.append(f"| {label} | {b['wall_time_s']:.1f} s wall, {b['cpu_time_s']:.1f} s CPU "
                     f"(median {b['median_wall_time_s']:.1f} s wall), factor graph solved in "
                     f"{b['solve_time_s']:.2f} s | {target} |")
    return "\n".join(lines)


def _header(args) -> str:
    import datetime
    import os
    import platform

    from ..experiments.bench import opencv_version

    load = ", ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    return (f"`python -m ceilnav bench --markdown` ({args.frames} frames, {args.repeats} "
            f"repeats, seed {args.seed}) on {when}: {platform.machine()}, "
            f"{os.cpu_count()} cores, load {load}, Python {platform.python_version()}, "
            f"OpenCV {opencv_version()}, one OpenCV thread, freed memory kept. Vision: each "
            f"frame's fastest pass, "
            f"the median over the frames; missions: the fastest of the timed runs.")


def run(args: argparse.Namespace) -> int:
    """Time vision, then (unless ``--no-mission``) the paper's mission."""
    import contextlib
    import io

    if not args.markdown:
        _run_benches(args)
        return EXIT_OK
    with contextlib.redirect_stdout(io.StringIO()):  # the text report is not wanted here
        report = _run_benches(args)
    report["header"] = _header(args)
    print(markdown_report(report))
    return EXIT_OK


def _run_benches(args: argparse.Namespace) -> dict:
    """Run the benchmarks, print their text report; return what was measured."""
    import numpy as np

    from ..camera import REALISTIC_CAMERA
    from ..ceilings import tile_grid
    from ..experiments import bench_vision, format_bench
    from ..mission import bench_mission

    report: dict = {"missions": {}}
    print("vision: observe + classify against cv2.aruco on the same frames, on the plain "
          "ceiling and on a suspended tile grid; frames as a real camera gives them (sensor "
          "noise 3 grey levels, gain 0.9, a warm cast, the Bayer mosaic: REALISTIC_CAMERA) "
          "and noise-free", flush=True)
    results = [bench_vision(n_frames=args.frames, rng=np.random.default_rng(args.seed),
                            repeats=args.repeats, ceiling=ceiling, degradation=degradation)
               for degradation in (REALISTIC_CAMERA, None)
               for ceiling in (None, tile_grid(np.random.default_rng(args.seed)))]
    print(format_bench(results), flush=True)
    report["vision"] = results
    from ..experiments.ekf import bench_ekf

    e = report["ekf"] = bench_ekf()
    print(f"EKF (x, y, theta, gyro bias), per frame: predict with gyro samples "
          f"{e['predict_us']:.0f} us, one card update with association over 6 cards "
          f"{e['update_us']:.0f} us ({e['frames']} frames)", flush=True)
    if not args.no_mission:
        print()
        m = report["missions"][MARKDOWN_ROWS[1]] = bench_mission(seed=args.seed,
                                                                 repeats=args.repeats)
        print(format_mission_bench(m, target=MISSION_TARGET), flush=True)
        b = report["process"] = bench_mission_process(args.repeats)
        print(format_process_bench(b), flush=True)
    if not args.no_mission and not args.no_physics:
        import functools
        import os

        from ..experiments.legs import bench_legs, method_setup
        from ..sim.physics import PhysicsSimulator

        print()
        m = report["missions"][MARKDOWN_ROWS[2]] = bench_mission(
            seed=args.seed, simulator=PhysicsSimulator, repeats=args.repeats)
        print(format_mission_bench(m, "physics mission (tile)", target=PHYSICS_MISSION_TARGET),
              flush=True)
        for method, label in (("ekf", MARKDOWN_ROWS[3]), ("ekf+gyro", MARKDOWN_ROWS[4])):
            sensors = method_setup(method)[0]
            m = report["missions"][label] = bench_mission(
                seed=args.seed, repeats=args.repeats,
                simulator=functools.partial(PhysicsSimulator, sensors=sensors or None),
                estimator_setup=lambda m=method: method_setup(m)[1:])
            print(format_mission_bench(m, f"physics mission (tile), EKF-aided ({method})",
                                       target=PHYSICS_MISSION_TARGET), flush=True)
        print()
        b = report["legs"] = bench_legs(workers=os.cpu_count() or 1, seed=args.seed)
        print(format_legs_bench(b))
    if not args.no_mission and not args.no_survey:
        from ..mapping.bench import bench_survey, format_survey_bench

        print()
        for sim, label in (("kinematic", MARKDOWN_ROWS[7]), ("physics", MARKDOWN_ROWS[8])):
            if sim == "physics" and args.no_physics:
                continue
            b = report.setdefault("surveys", {})[label] = bench_survey(
                sim, seed=args.seed, repeats=min(args.repeats, SURVEY_REPEATS))
            print(format_survey_bench(b), flush=True)
    return report
