"""The open-loop leg: how far a heading error carries the robot off the next landmark.

Between two landmarks the robot drives blind (section 4.1): it estimates its
heading once, ``theta = phi_i - alpha``, under landmark i, and then holds the
wheel rates of eq. (10) until the next card shows up. If that estimate is off
by ``delta = theta_est - theta_true``, every wheel rate is computed for the
wrong heading, and the robot travels in the world direction ``theta_g - delta``
instead of ``theta_g``. After a leg of length L it passes the next landmark at
the perpendicular distance (the *lateral miss*)

    m(L, delta) = L |sin(delta)|,

and would stop ``2 L |sin(delta / 2)|`` from it if it drove for the leg's
nominal duration ``L / V``. The motors add a little: the wheels turn in whole
steps (68.33 per wheel degree, 13 um of rim each), and each free-running step
divider stays within one step of the integral of its commanded rate, which
bounds the position by :func:`quantisation_bound_m` (a few hundredths of a
millimetre plus ``L * R / (W * steps_per_rad)``, 0.14 mm on a 2.4 m leg).

The next card is only detected once it is *whole* in the 0.98 m x 0.588 m
view (section 4.2). With the worst travel direction (along the image's long
axis, so that the lateral window is the short one) and the worst card
orientation, the card fits when its origin passes within

    m_allow = H / 2 - r_card

of the robot, where H = 0.588 m is the smaller view extent and ``r_card`` the
largest distance from the landmark origin (the midpoint of F and B, which is
where the robot aims) to a card corner: roughly the card's half-diagonal,
0.128 m for a 0.16 m x 0.20 m card, slightly more because F-B's midpoint is not
the card's centre. Setting ``m(L, delta) + quantisation = m_allow`` gives the
longest leg a heading error allows (:func:`max_leg_length_m`) and the largest
heading error a leg allows (:func:`max_heading_error_rad`).

:func:`simulate_leg` checks the model with :class:`ceilnav.sim.KinematicSimulator`
by default
(no camera: eq. (10) at the wrong heading, through the step dividers and
eqs. (3), (5)), and, for a card placed at the target, counts the camera frames
in which the whole card is inside the image
(:func:`ceilnav.camera.card_whole_in_view`, the camera's own test). The
simulator is any factory of :class:`ceilnav.sim.SimulatorFactory`.
:func:`simulated_max_heading_error_rad` finds, by bisection, the largest
heading error with which a leg of a route map still brings its card whole
into view, with the card's real shape and orientation.

References
----------
.. [1] Shih & Ku (2016), sections 2, 4.1-4.2 (eqs. 9-10) and 5.2.

Modules: :mod:`ceilnav.openloop.model` (the analytic model),
:mod:`ceilnav.openloop.legs` (legs driven through a simulator, the leg study)
and :mod:`ceilnav.openloop.maplegs` (a route map's legs against the limits);
every name is importable from ``ceilnav.openloop`` (those of ``legs`` and ``maplegs`` are
imported on first use: a route map needs only the model at load). The studies run their legs
on :func:`ceilnav.studies.run_trials` (``executor=``, ``workers=``).
"""

from typing import TYPE_CHECKING

from .model import (
    allowable_miss_m,
    card_radius_m,
    endpoint_miss_m,
    lateral_miss_m,
    max_heading_error_rad,
    max_leg_length_m,
    min_leg_length_m,
    miss_bound_m,
    quantisation_bound_m,
    step_rim_m,
)

if TYPE_CHECKING:
    from ..camera import card_whole_in_view
    from .legs import LegSimulation, LegStudy, leg_study, longest_run, simulate_leg
    from .maplegs import (
        MapLeg,
        MapLegLimit,
        format_leg_limits,
        map_leg_limits,
        map_legs,
        simulate_map_leg,
        simulated_max_heading_error_rad,
        with_orientation_error,
    )

#: Names imported on first use, and their module: every route map checks its legs
#: against the analytic model at load (``python -m ceilnav mission`` too), the
#: simulated legs and studies are needed far less often.
_LAZY = {
    "card_whole_in_view": "ceilnav.camera",
    **dict.fromkeys(("LegSimulation", "LegStudy", "leg_study", "longest_run", "simulate_leg"),
                    ".legs"),
    **dict.fromkeys(("MapLeg", "MapLegLimit", "format_leg_limits", "map_leg_limits", "map_legs",
                     "simulate_map_leg", "simulated_max_heading_error_rad",
                     "with_orientation_error"), ".maplegs"),
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = globals()[name] = getattr(importlib.import_module(module, __name__), name)
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "step_rim_m",
    "quantisation_bound_m",
    "lateral_miss_m",
    "endpoint_miss_m",
    "miss_bound_m",
    "card_radius_m",
    "allowable_miss_m",
    "max_leg_length_m",
    "max_heading_error_rad",
    "min_leg_length_m",
    "card_whole_in_view",
    "LegSimulation",
    "simulate_leg",
    "longest_run",
    "MapLeg",
    "map_legs",
    "simulate_map_leg",
    "simulated_max_heading_error_rad",
    "LegStudy",
    "leg_study",
    "MapLegLimit",
    "map_leg_limits",
    "format_leg_limits",
    "with_orientation_error",
]
