"""The direction a leg drives: the route map's, or steered to the next card from the estimate.

One rule for every caller: :class:`ceilnav.guidance.Guidance` calls it for its one
robot on every frame of a leg, the batched legs of :mod:`ceilnav.experiments.legs`
for N robots at once. Its parameters (``steer_to_card``, ``steer_hold_m``) and
the leg's travel budget (:meth:`GuidanceParams.travel_budget_m`) come from
:class:`ceilnav.guidance.GuidanceParams`.

References
----------
.. [1] Shih & Ku (2016), eqs. (9)-(10), sections 4.1-4.2.
"""

from __future__ import annotations

import numpy as np

from .states import GuidanceParams

__all__ = ["steer_to_card"]


def steer_to_card(pose_est_world, card_xy_world, held_rad, guidance: GuidanceParams
                  ) -> np.ndarray:
    """The world direction ``theta_g`` a leg commands this frame, for N robots.

    With ``guidance.steer_to_card`` (estimate-aided guidance): the bearing from
    the estimated position to the next card's *map* position, except closer than
    ``guidance.steer_hold_m`` to it, where the held direction is kept (the
    bearing of a point one is on is undefined). Without it (the paper): the held
    direction, i.e. the route map's ``theta_g`` the leg started with. The eq.
    (10) wheel rates for the returned direction at the estimated heading are
    :func:`ceilnav.kinematics.heading_wheel_rates`.

    Parameters
    ----------
    pose_est_world : array_like, (3,) or (N, 3)
        The estimated poses ``(x_m, y_m, theta_rad)``.
    card_xy_world : array_like, (2,) or (N, 2)
        The next card's map position (one for all robots, or one per robot).
    held_rad : float or array_like (N,)
        The direction held so far (the route map's ``theta_g`` at the leg's start).
    guidance : GuidanceParams

    Returns
    -------
    numpy.ndarray, (N,)
        World directions, rad (N = 1 for a single pose).

    References
    ----------
    Shih & Ku (2016), eqs. (9)-(10): the direction ``theta_g`` of the travel command.
    """
    pose = np.asarray(pose_est_world, dtype=float).reshape(-1, 3)
    held = np.broadcast_to(np.asarray(held_rad, dtype=float), (len(pose),))
    if not guidance.steer_to_card:
        return held.copy()
    d = np.asarray(card_xy_world, dtype=float) - pose[:, :2]
    far = np.hypot(d[:, 0], d[:, 1]) > guidance.steer_hold_m
    return np.where(far, np.arctan2(d[:, 1], d[:, 0]), held)
