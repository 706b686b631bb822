"""The physics sandbox's studies (notebook 05 and its figures): the floors of the paper's
mission, one move under both profiles, and the landmark-spacing design chart's study.

Settings live here; :mod:`ceilnav.figures.physics` only draws.

References
----------
.. [1] Shih & Ku (2016), sections 4.1-4.2 and 5.2.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from .. import kinematics as kin
from ..motors import MotionProfile
from ..sim.floor import SURFACES, Floor, FloorZone
from ..sim.physics import PhysicsSimulator
from ..spacing import (
    LegBatch,
    LegTrialConfig,
    acquisition_table,
    leg_batch,
    spacing_configs,
    spacing_study,
)

__all__ = ["TRAPEZOIDAL", "WET_PATCH", "paper_floors", "slip_profiles", "mission_on_floors",
           "SPACING_STUDY", "spacing_series", "spacing_cells", "panel_cells", "ProfilePairs",
           "profile_pairs"]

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


#: The study behind the design chart, in two panels of series (floor, imperfection, level,
#: profile): what the robot and the floor add to the heading error ("imperfections"), and
#: what the friction does to the paper's abrupt leg start against a trapezoidal one
#: ("friction and profile": tile's own mu is 0.6, the wet patch's 0.1). Per size: the leg
#: lengths, the legs per cell and the required lower confidence bound. n legs all acquired
#: give a 95 % Wilson lower bound of n / (n + 3.84): 99 % needs 380 legs, 90 % needs 35.
#: "full" is the committed figure (``python -m ceilnav figures``, about five minutes on 2
#: cores, nearly all of it the carpet's), "ci" notebook 05 under CI, "smoke" the figure
#: test (the first series of each panel).
SPACING_STUDY = {
    "panels": {
        "imperfections": (
            ("tile", "none", 0.0, "rectangular"), ("tile", "radius", 0.01, "rectangular"),
            ("tile", "mounting", 0.01, "rectangular"), ("tile", "payload", 5.0, "rectangular"),
            ("carpet", "none", 0.0, "rectangular"), ("carpet", "drift", 0.02, "rectangular")),
        "friction and profile": tuple(
            ("tile", "friction", mu, profile) if mu != SURFACES["tile"].mu
            else ("tile", "none", 0.0, profile)
            for mu in (0.1, 0.2, 0.3, 0.5, SURFACES["tile"].mu)
            for profile in ("rectangular", "trapezoidal")),
    },
    "sizes": {
        "full": {"legs_m": (2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0), "trials": 400, "required": 0.99},
        "ci": {"legs_m": (2.0, 4.0, 6.0, 8.0), "trials": 40, "required": 0.90},
        "smoke": {"legs_m": (2.0, 6.0), "trials": 6, "required": 0.5},
    },
    "seed": 2016,
}
#: Every series of the study once, panel by panel.
SPACING_STUDY["series"] = tuple(dict.fromkeys(
    s for panel in SPACING_STUDY["panels"].values() for s in panel))


def spacing_series(size: str = "full") -> tuple[tuple, ...]:
    """The series :func:`spacing_cells` runs at ``size`` (the smoke size: each panel's first)."""
    st = SPACING_STUDY
    if size not in st["sizes"]:
        raise ValueError(f"size must be one of {sorted(st['sizes'])}, got {size!r}")
    if size == "smoke":
        return tuple(panel[0] for panel in st["panels"].values())
    return st["series"]


def spacing_cells(size: str = "full", workers: int | None = None, progress: bool = False):
    """Run the design-chart study (:data:`SPACING_STUDY`) at ``size``; its acquisition cells.

    Each cell's ``profile`` and ``(floor, imperfection, level)`` say which series
    (and so which panel of :data:`SPACING_STUDY`) it belongs to.
    """
    st = SPACING_STUDY
    series = spacing_series(size)
    sz = st["sizes"][size]
    legs = []
    for floor, kind, level, profile in series:
        legs += spacing_configs(sz["legs_m"], floors=(floor,), imperfections=((kind, level),),
                                trials=sz["trials"], profile=profile)
    records = spacing_study(legs, seed=st["seed"], workers=workers, progress=progress)
    return acquisition_table(records)


def panel_cells(cells, panel: str) -> list:
    """The cells of one panel of :data:`SPACING_STUDY` (in the panel's series order)."""
    panels = SPACING_STUDY["panels"]
    if panel not in panels:
        raise ValueError(f"panel must be one of {sorted(panels)}, got {panel!r}")
    rank = {s: k for k, s in enumerate(panels[panel])}
    mine = [c for c in cells if (c.floor, c.imperfection, c.level, c.profile) in rank]
    return sorted(mine, key=lambda c: (rank[(c.floor, c.imperfection, c.level, c.profile)],
                                       c.leg_m))


@dataclass(frozen=True)
class ProfilePairs:
    """The same legs driven twice, with the paper's abrupt start and with a trapezoidal one.

    Every draw (heading error, directions, target) is shared, so the two differ
    only where the profiles differ: the leg's start. ``unexplained_m`` is the
    cross-track offset after ``L`` of travel that the drawn heading error does
    not explain, ``cross_track + L sin(delta)`` (a leg without slip drives
    straight along its wrong heading), i.e. what the start's slip turned the robot by.

    Attributes
    ----------
    config : LegTrialConfig
        The rectangular cell (the trapezoidal one is the same with its profile).
    slip_m, unexplained_m : dict of str to numpy.ndarray
        Per profile, per leg: total slip of the three wheels; the unexplained offset.
    acquired : dict of str to int
        Legs that acquired the next card, per profile.
    """

    config: LegTrialConfig
    slip_m: dict
    unexplained_m: dict
    acquired: dict


def profile_pairs(mu: float, leg_m: float = 6.0, n: int = 200, seed: int = 0) -> ProfilePairs:
    """Drive ``n`` legs of ``leg_m`` on tile of friction ``mu``, each with both profiles.

    References
    ----------
    Shih & Ku (2016), sections 4.1 and 5.2 (eq. 13: the rectangular profile).
    """
    if not (isinstance(n, int) and 1 <= n <= 20_000):
        raise ValueError(f"n must be an integer in [1, 20000], got {n!r}")
    slip, unexplained, acquired = {}, {}, {}
    config = LegTrialConfig(float(leg_m), "tile", "friction", float(mu))
    for profile in ("rectangular", "trapezoidal"):
        cfg = dataclasses.replace(config, profile=profile)
        recs = leg_batch(LegBatch((cfg,) * n), np.random.default_rng(seed))   # the same draws
        slip[profile] = np.array([r.slip_m for r in recs])
        unexplained[profile] = np.array([r.cross_track_m + leg_m * math.sin(r.heading_error_rad)
                                         for r in recs])
        acquired[profile] = sum(r.acquired for r in recs)
    return ProfilePairs(config, slip, unexplained, acquired)
