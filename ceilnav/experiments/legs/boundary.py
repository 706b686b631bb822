"""The fast path checked where legs fail: camera-in-the-loop legs at the 1 % crossing.

:func:`boundary_check` drives many :func:`ceilnav.experiments.legs.observer_check`
legs (the pymunk sandbox, every frame rendered and read by the vision) near the
worst travel direction's 1 % failure crossing, and the batched fast path on the
same specification with many more legs, and compares their failure rates with
their intervals (:data:`BOUNDARY_STUDY`; docs/maps.md gives the last full run).

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2 and 5.1.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

from ...validate import study_size
from .acquisition import acquisition_failure
from .camera import observer_check
from .cases import SPACING_CASES, LegSpec
from .rates import start_yaw_rad
from .study import run_legs, wilson_interval

__all__ = ["BOUNDARY_STUDY", "boundary_check", "boundary_agrees"]


#: The camera-in-the-loop check of the fast path where legs fail: legs of ``leg_m`` on tile
#: in the worst travel direction (``travel_rad`` 0, along the image's 0.98 m axis), near its
#: 1 % failure crossing (the analytic model with the start yaw of the sandbox before its
#: creep and converged substep gave 1.09 % at 7.35 m; the present one 1.32 %). Per
#: size: ``camera_legs`` legs of :func:`observer_check` (the pymunk sandbox,
#: every frame rendered and read by the vision, about 3 s of one core each) and
#: ``fast_legs`` legs of the batched fast path on the same specification. "full" (the
#: committed results file ``fast_path_boundary``, ``python -m ceilnav figures --recompute
#: fast_path_boundary --workers 2``) took 9 min on the shared 2-core machine (27 min loaded), "ci"
#: (notebook 05 under CI: 8 camera legs) about 30 s of one core, "smoke" the schema test.
BOUNDARY_STUDY = {
    "seed": 2031,
    "batch": 1000,
    "sizes": {
        size: {"leg_m": 7.35, "travel_rad": 0.0, "floor": "tile", "heading_sigma_deg": 0.5,
               "camera_legs": cam, "fast_legs": fast}
        for size, cam, fast in (("full", 400, 40_000), ("ci", 8, 4_000), ("smoke", 2, 200))
    },
}


def _rate(n: int, failed: int) -> dict:
    """``n``, ``failed`` and the Wilson 95 % interval of the failure rate."""
    lo, hi = wilson_interval(n - failed, n)
    return {"n": n, "failed": failed, "low": 1.0 - hi, "high": 1.0 - lo}


def boundary_check(size: str = "full", *, workers: int | None = None, executor=None,
                   progress: bool = False) -> dict:
    """The fast path against the camera in the loop where legs fail (:data:`BOUNDARY_STUDY`).

    The same :class:`LegSpec` (the paper's guidance, an ideal robot on the
    floor of the size, the start card's heading error ``N(0, heading_sigma)``
    drawn whole) driven two ways, in the travel direction ``travel_rad``:

    - ``camera``: :func:`observer_check` legs, the pymunk sandbox with every
      frame rendered by :class:`ceilnav.camera.CeilingCamera` and read by
      :func:`ceilnav.vision.observe`; a leg fails when the vision does not see
      the card complete on ``arrive_frames`` consecutive frames within the
      travel budget. The geometric observer's verdict on the same frames is
      kept beside it (``failed_geometry``, and the legs and frames where the
      two differ);
    - ``fast``: the batched fast path (:func:`ceilnav.experiments.legs.run_legs`,
      :class:`ceilnav.sim.batch.BatchOmni` and the geometric observer), many more
      legs of the same specification.

    Each with its failure count and Wilson 95 % interval, beside the analytic
    model's failure probability with the sandbox's start yaw
    (:func:`ceilnav.experiments.legs.acquisition_failure`,
    :func:`ceilnav.experiments.legs.start_yaw_rad`). The two agree when each
    one's interval meets the other's (:func:`boundary_agrees`).

    Returns
    -------
    dict
        ``leg_m``, ``travel_rad``, ``floor``, ``heading_sigma_rad``,
        ``analytic_failure``, ``camera`` (``n``, ``failed``, ``low``, ``high``,
        ``failed_geometry``, ``legs_differ``, ``frames``, ``frames_differ``) and
        ``fast`` (``n``, ``failed``, ``low``, ``high``).

    References
    ----------
    Shih & Ku (2016), sections 4.1-4.2 (open-loop legs, stopping when the card is
    whole) and 5.1 (7 frames/s).
    """
    from ...studies import run_trials

    cfg = study_size(BOUNDARY_STUDY["sizes"], size)
    seed = BOUNDARY_STUDY["seed"]
    sigma = math.radians(cfg["heading_sigma_deg"])
    model = replace(SPACING_CASES, travel_rad=cfg["travel_rad"])
    spec = LegSpec(cfg["leg_m"], cfg["floor"], heading_sigma_rad=sigma)
    checks = run_trials(functools.partial(observer_check, model=model),
                        [spec] * cfg["camera_legs"], seed=[seed, 0], executor=executor,
                        workers=workers, progress=progress)
    fast = run_legs([spec] * cfg["fast_legs"], ("paper",), seed=seed + 1,
                    batch=BOUNDARY_STUDY["batch"], model=model, executor=executor,
                    workers=workers, progress=progress)["paper"]
    yaw = float(start_yaw_rad(spec.leg_m, [cfg["travel_rad"]], floor=spec.floor)[0])
    analytic = acquisition_failure(spec.leg_m, sigma, cfg["travel_rad"], heading_mean_rad=-yaw,
                                   symbol=model.target_symbol)
    camera = _rate(len(checks), sum(not c.acquired_vision for c in checks))
    camera.update(failed_geometry=sum(not c.acquired_geometry for c in checks),
                  legs_differ=sum(c.acquired_vision != c.acquired_geometry for c in checks),
                  frames=sum(c.frames for c in checks),
                  frames_differ=sum(c.geometry_only + c.vision_only for c in checks))
    return {"leg_m": spec.leg_m, "travel_rad": cfg["travel_rad"], "floor": spec.floor,
            "heading_sigma_rad": sigma, "analytic_failure": analytic, "camera": camera,
            "fast": _rate(len(fast), sum(not r.acquired for r in fast))}


def boundary_agrees(records: dict) -> bool:
    """Whether :func:`boundary_check`'s two failure rates agree: their Wilson 95 % intervals
    meet (with the fast path's many legs: its rate lies in the camera legs' interval).
    """
    cam, fast = records["camera"], records["fast"]
    return cam["low"] <= fast["high"] and fast["low"] <= cam["high"]
