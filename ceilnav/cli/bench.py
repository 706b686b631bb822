"""``ceilnav bench``: vision per frame vs cv2.aruco, the EKF per frame, the real-time factor,
and the wall time of the whole ``python -m ceilnav mission`` process.
"""

from __future__ import annotations

import argparse

from ._common import EXIT_OK, count_arg, seed_arg

__all__ = ["add_parser", "run", "format_mission_bench", "bench_mission_process",
           "format_process_bench"]

#: The target: the whole default mission process, imports included, in at most this (s wall).
PROCESS_TARGET_S = 1.0


def add_parser(sub) -> argparse.ArgumentParser:
    """Register ``bench`` on the subparsers ``sub``."""
    p = sub.add_parser(
        "bench", help="time vision (vs cv2.aruco) and the mission's real-time factor"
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
                   help="skip the physics sandbox's mission and Monte Carlo benchmarks")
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


def run(args: argparse.Namespace) -> int:
    """Time vision, then (unless ``--no-mission``) the paper's mission."""
    import numpy as np

    from ..camera import REALISTIC_CAMERA
    from ..ceilings import tile_grid
    from ..experiments import bench_vision, format_bench
    from ..mission import bench_mission

    print("vision: observe + classify against cv2.aruco on the same frames, on the plain "
          "ceiling and on a suspended tile grid; frames as a real camera gives them (sensor "
          "noise 3 grey levels, gain 0.9, a warm cast, the Bayer mosaic: REALISTIC_CAMERA) "
          "and noise-free", flush=True)
    results = [bench_vision(n_frames=args.frames, rng=np.random.default_rng(args.seed),
                            repeats=args.repeats, ceiling=ceiling, degradation=degradation)
               for degradation in (REALISTIC_CAMERA, None)
               for ceiling in (None, tile_grid(np.random.default_rng(args.seed)))]
    print(format_bench(results), flush=True)
    from ..experiments.ekf import bench_ekf

    e = bench_ekf()
    print(f"EKF (x, y, theta, gyro bias), per frame: predict with gyro samples "
          f"{e['predict_us']:.0f} us, one card update with association over 6 cards "
          f"{e['update_us']:.0f} us ({e['frames']} frames)", flush=True)
    if not args.no_mission:
        print()
        print(format_mission_bench(bench_mission(seed=args.seed, repeats=args.repeats)),
              flush=True)
        print(format_process_bench(bench_mission_process(args.repeats)), flush=True)
    if not args.no_mission and not args.no_physics:
        import functools
        import os

        from ..experiments.legs import bench_legs, method_setup
        from ..sim.physics import PhysicsSimulator

        print()
        print(format_mission_bench(bench_mission(seed=args.seed, simulator=PhysicsSimulator,
                                                 repeats=args.repeats),
                                   "physics mission (tile)", target=100.0), flush=True)
        for method in ("ekf", "ekf+gyro"):
            sensors = method_setup(method)[0]
            print(format_mission_bench(
                bench_mission(seed=args.seed, repeats=args.repeats,
                              simulator=functools.partial(PhysicsSimulator,
                                                          sensors=sensors or None),
                              estimator_setup=lambda m=method: method_setup(m)[1:]),
                f"physics mission (tile), EKF-aided ({method})", target=100.0), flush=True)
        print()
        print(format_legs_bench(bench_legs(workers=os.cpu_count() or 1, seed=args.seed)))
    return EXIT_OK
