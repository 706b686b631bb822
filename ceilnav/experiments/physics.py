"""The physics sandbox's studies (notebook 05 and its figures): the floors of the paper's
mission, one move under both profiles, and the landmark-spacing design chart's study.

Settings live here; :mod:`ceilnav.figures.physics` only draws.

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import functools

import numpy as np

from .. import kinematics as kin
from ..motors import MotionProfile
from ..sim.floor import SURFACES, Floor, FloorZone
from ..sim.physics import PhysicsSimulator
from ..spacing import acquisition_table, spacing_configs, spacing_study

__all__ = ["TRAPEZOIDAL", "WET_PATCH", "paper_floors", "slip_profiles", "mission_on_floors",
           "SPACING_STUDY", "spacing_cells"]

#: The trapezoidal profile the sandbox's studies compare with the paper's rectangular one.
TRAPEZOIDAL = MotionProfile(accel_m_s2=0.5)

#: A 0.6 m wet square under the paper's card 1, where the mission stops, centres and starts
#: again (world frame, metres): slip needs a change of speed, and a patch crossed at
#: constant speed asks for no traction.
WET_PATCH = ((-0.3, -0.3), (0.3, -0.3), (0.3, 0.3), (-0.3, 0.3))


def paper_floors() -> dict[str, Floor]:
    """The floors of the mission figure: tile, carpet, and tile with :data:`WET_PATCH`."""
    return {
        "tile": Floor.preset("tile"),
        "carpet": Floor.preset("carpet"),
        "tile + wet patch": Floor(zones=(FloorZone(WET_PATCH, SURFACES["wet"]),)),
    }


def slip_profiles(mu: float = 0.3, move_m=(0.6, 0.0)) -> dict[str, PhysicsSimulator]:
    """One relative move (eqs. 12-13) on a floor of friction ``mu``, rectangular and trapezoidal.

    Each simulator also drives 0.5 s with the wheels held, so the slide after the stop counts.
    """
    out = {}
    for name, profile in (("rectangular (the paper's)", MotionProfile()),
                          ("trapezoidal, 0.5 m/s^2", TRAPEZOIDAL)):
        sim = PhysicsSimulator(None, floor=Floor.uniform(mu), profile=profile)
        sim.move(kin.move_increments(np.asarray(move_m, dtype=float)))
        sim.drive([0.0, 0.0, 0.0], 0.5)
        out[name] = sim
    return out


@functools.cache
def mission_on_floors(seed: int = 0) -> dict:
    """The paper's mission 2 -> 7 on the kinematic simulator and on each of :func:`paper_floors`."""
    from ..mission import run_mission

    out = {"kinematic (no slip)": (run_mission(None, "2", "7", seed=seed), None)}
    for name, floor in paper_floors().items():
        sims = []

        def factory(camera, params, pose_world, rng, floor=floor, sims=sims):
            sims.append(PhysicsSimulator(camera, params, pose_world, rng, floor=floor))
            return sims[-1]

        out[name] = (run_mission(None, "2", "7", seed=seed, simulator=factory), sims[0])
    return out


#: The study behind the design chart: series (floor, imperfection, level) and, per size,
#: the leg lengths, the legs per cell and the required lower confidence bound. n legs all
#: acquired give a 95 % Wilson lower bound of n / (n + 3.84): 99 % needs 380 legs, 90 %
#: needs 35. "full" is the committed figure (``python -m ceilnav figures``, about five
#: minutes on 2 cores), "ci" notebook 05 under CI, "smoke" the figure test (two series).
SPACING_STUDY = {
    "series": (("tile", "none", 0.0), ("tile", "radius", 0.01), ("tile", "mounting", 0.01),
               ("tile", "payload", 5.0), ("carpet", "none", 0.0), ("carpet", "drift", 0.02)),
    "sizes": {
        "full": {"legs_m": (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0), "trials": 400, "required": 0.99},
        "ci": {"legs_m": (2.0, 4.0, 6.0, 8.0), "trials": 40, "required": 0.90},
        "smoke": {"legs_m": (2.0, 6.0), "trials": 6, "required": 0.5},
    },
    "seed": 2016,
}


def spacing_cells(size: str = "full", workers: int | None = None, progress: bool = False):
    """Run the design-chart study (:data:`SPACING_STUDY`) at ``size``; its acquisition cells."""
    st = SPACING_STUDY
    if size not in st["sizes"]:
        raise ValueError(f"size must be one of {sorted(st['sizes'])}, got {size!r}")
    sz = st["sizes"][size]
    series = st["series"][:2] if size == "smoke" else st["series"]
    legs = []
    for floor, kind, level in series:
        legs += spacing_configs(sz["legs_m"], floors=(floor,), imperfections=((kind, level),),
                                trials=sz["trials"])
    records = spacing_study(legs, seed=st["seed"], workers=workers, progress=progress)
    return acquisition_table(records)
