"""The analytic acquisition model: the probability that an open-loop leg misses the next card.

Between two cards the paper's robot holds the eq. (10) wheel rates for the
heading it read off the last card (section 4.1) and stops when the next card
is whole in view (section 4.2). With a heading error ``delta`` (estimated minus
true heading) the robot never turns, so in its own frame the next card slides
along a straight line: after ``s`` metres of travel card B's origin is at

    q(s) = L u(psi + delta) - s u(psi)

(``u(a) = (cos a, sin a)``, ``psi`` the travel direction in the robot frame,
``L`` the leg), at the signed offset ``L sin(delta)`` from the image's centre
line along ``psi``. Turned by ``beta`` in the robot frame, the card is whole in
the image (eq. 2) exactly when its origin lies in the view rectangle shrunk by
the extent of its four corners -- again an axis-parallel rectangle, since the
robot does not rotate. The leg acquires the card when the camera's frames
(every ``V / frame_rate`` metres, the phase effectively random) put at least
``arrive_frames`` of them on the chord of that line through the rectangle,
before the guidance's travel budget runs out.

:func:`acquisition_failure` integrates that over ``delta ~ N(0, sigma)`` and
the card's orientation (uniform, as the leg study draws it, or the card taken
as the disc of its radius: any orientation, the rule of
:func:`ceilnav.openloop.allowable_miss_m`), for one fixed travel direction or
averaged over a uniform one. No slip, no quantisation, no physics: the model
the batched legs must agree with on an ideal robot on tile.

References
----------
.. [1] Shih & Ku (2016), eqs. (1)-(2) (the card in the image), (9)-(10) and
   sections 4.1-4.2 (open-loop legs, stopping when the card is whole), 5.1
   (7 frames/s, the 800 x 480 view).
"""

from __future__ import annotations

import math

import numpy as np

from ...guidance import GuidanceParams
from ...landmarks import CardDesign, Landmark
from ...robot import RobotParams
from ...validate import count, in_range

__all__ = ["WORST_TRAVEL_RAD", "CARD_ORIENTATIONS", "view_rectangle_robot_m",
           "acquisition_failure", "acquisition_failure_curve"]

#: The worst travel direction in the robot frame: along the robot's x axis, the image's
#: 0.98 m axis, where the lateral margin is the short 0.588 m side's.
WORST_TRAVEL_RAD = 0.0
#: How the card's orientation enters :func:`acquisition_failure`.
CARD_ORIENTATIONS = ("uniform", "disc")


def view_rectangle_robot_m(params: RobotParams | None = None) -> tuple[float, float, float, float]:
    """The image's area on the ceiling in the robot frame, ``(x_min, x_max, y_min, y_max)`` (m).

    The pixel centres' range of :func:`ceilnav.camera.card_whole_in_view`
    (-0.5 to size - 0.5) through eq. (2).

    References
    ----------
    Shih & Ku (2016), eq. (2).
    """
    p = params if params is not None else RobotParams()
    if not isinstance(p, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {params!r}")
    rows, cols = p.image_shape
    s = p.metres_per_pixel
    return ((-0.5 - p.origin_col_px) * s, (cols - 0.5 - p.origin_col_px) * s,
            (p.origin_row_px - rows + 0.5) * s, (p.origin_row_px + 0.5) * s)


def _feasible_rectangles(corners: np.ndarray, betas: np.ndarray, view, orientation: str):
    """Per card orientation: the rectangle of card-origin positions with the card whole, (M, 4)."""
    x0, x1, y0, y1 = view
    if orientation == "disc":
        r = float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
        return np.array([[x0 + r, x1 - r, y0 + r, y1 - r]])
    c, s = np.cos(betas)[:, None], np.sin(betas)[:, None]
    cx = c * corners[None, :, 0] - s * corners[None, :, 1]
    cy = s * corners[None, :, 0] + c * corners[None, :, 1]
    return np.column_stack([x0 - cx.min(axis=1), x1 - cx.max(axis=1),
                            y0 - cy.min(axis=1), y1 - cy.max(axis=1)])


def _chord_s(px, py, dx, dy, rect):
    """Travel interval ``[s_in, s_out]`` of the line ``(px, py) + s (dx, dy)`` in ``rect``."""
    lo = np.full(np.broadcast(px, rect[..., 0]).shape, -np.inf)
    hi = np.full_like(lo, np.inf)
    for p, d, a, b in ((px, dx, rect[..., 0], rect[..., 1]), (py, dy, rect[..., 2], rect[..., 3])):
        if abs(d) < 1e-12:
            inside = (p >= a) & (p <= b)
            lo = np.where(inside, lo, np.inf)
            hi = np.where(inside, hi, -np.inf)
        else:
            t1, t2 = (a - p) / d, (b - p) / d
            lo = np.maximum(lo, np.minimum(t1, t2))
            hi = np.minimum(hi, np.maximum(t1, t2))
    return lo, hi


def acquisition_failure(leg_m: float, heading_sigma_rad: float = math.radians(0.5),
                        travel_rad: float | None = WORST_TRAVEL_RAD, *,
                        card_orientation: str = "uniform", symbol: str = "8",
                        design: CardDesign | None = None, params: RobotParams | None = None,
                        guidance: GuidanceParams | None = None, arrive_frames: int = 2,
                        heading_mean_rad=0.0, n_delta: int = 2001, n_angle: int = 180) -> float:
    """Probability that an open-loop leg of ``leg_m`` does not bring the next card whole into view.

    Parameters
    ----------
    leg_m : float
        Distance between the cards (m), 0.2-50.
    heading_sigma_rad : float
        Standard deviation of the heading error ``delta ~ N(0, sigma)`` the start
        card leaves (default 0.5 deg, the leg studies'), > 0 and <= 10 deg.
    travel_rad : float or None
        The travel direction in the robot frame (rad; :data:`WORST_TRAVEL_RAD`,
        along the image's 0.98 m axis, by default); None averages over a uniform
        direction (``n_angle`` directions).
    card_orientation : str
        ``"uniform"``: the card's exact corners, turned uniformly (as the leg
        study draws card B), averaged over ``n_angle`` orientations; ``"disc"``:
        the card as the disc of its corners' radius (any orientation: the
        conservative rule of :func:`ceilnav.openloop.allowable_miss_m`).
    symbol : str
        Card B's symbol (its corners about the landmark origin depend on it;
        the spacing study's card 8 by default).
    design : CardDesign, optional
        The card design (the default design if None).
    params : RobotParams, optional
        The camera (view, eq. 2), the speed V and the frame rate.
    guidance : GuidanceParams, optional
        The travel budget (the paper's guidance's by default).
    arrive_frames : int
        Consecutive frames with the card whole that count as acquired, 1-20.
    heading_mean_rad : float or callable, optional
        Mean of ``delta`` (0: the start card's error alone); a callable of the
        travel direction for one that depends on it (such as the sandbox's start
        yaw, :func:`ceilnav.experiments.legs.start_yaw_rad`, entering ``delta``
        with a minus sign: the robot turned by ``+y`` believes it is ``y`` less).
    n_delta, n_angle : int
        Integration points over ``delta`` (+-8 sigma) and over each angle.

    Returns
    -------
    float
        The failure probability, in [0, 1].

    Raises
    ------
    ValueError
        For an argument outside its range (the message says which and the range).

    References
    ----------
    Shih & Ku (2016), eqs. (1)-(2), (9)-(10), sections 4.1-4.2 and 5.1.
    """
    from scipy.stats import norm

    length = in_range("leg_m", leg_m, 0.2, 50.0, unit="m")
    sigma = in_range("heading_sigma_rad", heading_sigma_rad, 0.0, math.radians(10.0), unit="rad")
    if sigma <= 0.0:
        raise ValueError("heading_sigma_rad must be > 0 (a leg with no heading error either "
                         "always or never acquires: use the geometry directly)")
    if card_orientation not in CARD_ORIENTATIONS:
        raise ValueError(f"card_orientation must be one of {CARD_ORIENTATIONS}, "
                         f"got {card_orientation!r}")
    if travel_rad is not None and (isinstance(travel_rad, bool)
                                   or not isinstance(travel_rad, (int, float))
                                   or not math.isfinite(travel_rad)):
        raise ValueError(f"travel_rad must be a finite angle in rad or None (uniform), "
                         f"got {travel_rad!r}")
    count("arrive_frames", arrive_frames, 1, 20)
    count("n_delta", n_delta, 101, 1_000_000)
    count("n_angle", n_angle, 4, 10_000)
    p = params if params is not None else RobotParams()
    gp = guidance if guidance is not None else GuidanceParams()
    kwargs = {} if design is None else {"design": design}
    corners = np.asarray(Landmark(symbol, 0.0, 0.0, 0.0, **kwargs).corners_world(), dtype=float)
    angles = (np.arange(n_angle) + 0.5) * (2.0 * math.pi / n_angle)
    rects = _feasible_rectangles(corners, angles, view_rectangle_robot_m(p), card_orientation)
    frame_m = p.max_linear_speed_m_s * p.frame_period_s
    budget_m = float(gp.travel_budget_m(length))
    # delta on a midpoint grid over +-8 sigma; the tails beyond count as failures
    edges = np.linspace(-8.0, 8.0, n_delta + 1)
    weights = np.diff(norm.cdf(edges))
    delta = sigma * 0.5 * (edges[1:] + edges[:-1])
    psis = angles if travel_rad is None else np.array([float(travel_rad)])
    mean = heading_mean_rad if callable(heading_mean_rad) else (
        lambda _psi, m=float(heading_mean_rad): m)
    success = 0.0
    for psi in psis:
        delta_psi = delta + float(mean(float(psi)))
        px = length * np.cos(psi + delta_psi)[:, None]
        py = length * np.sin(psi + delta_psi)[:, None]
        s_in, s_out = _chord_s(px, py, -math.cos(psi), -math.sin(psi), rects[None, :, :])
        chord = np.minimum(s_out, budget_m) - np.maximum(s_in, 0.0)
        # frames every frame_m with a random phase: P(at least k on a chord of length c)
        p_seen = np.clip(chord / frame_m - (arrive_frames - 1), 0.0, 1.0)
        success += float(weights @ p_seen.mean(axis=1))
    return float(min(1.0, max(0.0, 1.0 - success / len(psis))))


def acquisition_failure_curve(legs_m, heading_sigma_rad: float = math.radians(0.5),
                              travel_rad: float | None = WORST_TRAVEL_RAD,
                              **kwargs) -> np.ndarray:
    """:func:`acquisition_failure` at each leg length of ``legs_m`` (same keywords).

    References
    ----------
    Shih & Ku (2016), eqs. (1)-(2), (9)-(10), sections 4.1-4.2.
    """
    return np.array([acquisition_failure(float(L), heading_sigma_rad, travel_rad, **kwargs)
                     for L in np.atleast_1d(np.asarray(legs_m, dtype=float))])
