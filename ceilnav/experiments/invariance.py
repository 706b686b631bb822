"""Invariance of the feature points to the robot's pose, and a busy demo ceiling (notebook 02).

References
----------
.. [1] Shih & Ku (2016), section 3 (eqs. 6-8): the feature points F1, B1, F2, B2
   in the landmark frame do not depend on where the robot stands.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import validate
from ..camera import CeilingCamera, Degradation, Disc, Rectangle, Stripe
from ..features import feature_points
from ..frames import wrap_angle
from ..landmarks import DEFAULT_DESIGN, CardDesign, Landmark
from ..robot import RobotParams
from ..vision import observe
from .scenes import _card_corners_robot, _free_travel, _pose_showing

__all__ = ["InvarianceResult", "pose_invariance", "demo_camera", "DEMO_DEGRADATION",
           "demo_frame"]


@dataclass(frozen=True, eq=False)
class InvarianceResult:
    """One card seen from several robot poses: the feature points do not move.

    Attributes
    ----------
    symbol : str
    poses_world : numpy.ndarray, shape (n, 3)
        Robot poses of the views.
    points : numpy.ndarray, shape (n, 4, 2)
        Observed F1, B1, F2, B2 in the landmark frame (eqs. 6-8), metres.
    design_points : numpy.ndarray, shape (4, 2)
        The design's feature points (:meth:`CardDesign.feature_points`).
    alpha_rad : numpy.ndarray, shape (n,)
        Observed alpha (eq. 7) of each view.
    alpha_true_rad : numpy.ndarray, shape (n,)
        phi - theta: the alpha a perfect observation would give.
    origin_robot : numpy.ndarray, shape (n, 2)
        Where the landmark origin was seen in each view (robot frame).
    landmark : Landmark
        The card on the ceiling.
    """

    symbol: str
    poses_world: np.ndarray
    points: np.ndarray
    design_points: np.ndarray
    alpha_rad: np.ndarray
    alpha_true_rad: np.ndarray
    origin_robot: np.ndarray
    landmark: Landmark

    @property
    def spread_m(self) -> float:
        """Largest deviation of any observed coordinate from its mean over the views."""
        return float(np.max(np.abs(self.points - self.points.mean(axis=0))))

    @property
    def alpha_error_rad(self) -> np.ndarray:
        """Observed minus true alpha, wrapped, (n,)."""
        return wrap_angle(self.alpha_rad - self.alpha_true_rad)


def pose_invariance(
    symbol: str = "7",
    n_poses: int = 8,
    *,
    rng: np.random.Generator,
    max_offset: float = 0.7,
    design: CardDesign = DEFAULT_DESIGN,
    degradation: Degradation | None = None,
    params: RobotParams | None = None,
) -> InvarianceResult:
    """Observe one card from ``n_poses`` rotated and translated robot poses.

    Headings are evenly spaced over a full turn (random phase); the card's
    origin is moved a random fraction (up to ``max_offset``) of the way from the
    image centre to the border, so that rotation and translation change
    together.

    Parameters
    ----------
    symbol : str
    n_poses : int
    rng : numpy.random.Generator
    max_offset : float
        Largest offset, as a fraction of the free travel to the border, in [0, 1).
    design, degradation, params : optional

    Returns
    -------
    InvarianceResult

    Raises
    ------
    ValueError
        For a bad symbol, count, offset or rng; RuntimeError if a view sees no card.

    References
    ----------
    Shih & Ku (2016), section 3: the features are invariant to rotation and translation.
    """
    rng = validate.rng("rng", rng)
    design.check_symbol(symbol)
    n_poses = validate.count("n_poses", n_poses)
    if not 0 <= max_offset < 1:
        raise ValueError(f"max_offset must be in [0, 1), got {max_offset!r}")
    params = params or RobotParams()
    phi = float(rng.uniform(-np.pi, np.pi))
    lm = Landmark(symbol, 0.4, -0.3, phi, design=design)
    cam = CeilingCamera([lm], params)
    phase = rng.uniform(0, 2 * np.pi)
    poses, pts, alphas, alpha_true, origins = [], [], [], [], []
    for k in range(n_poses):
        theta = float(wrap_angle(phase + 2 * np.pi * k / n_poses))
        a = rng.uniform(0, 2 * np.pi)
        d = np.array([math.cos(a), math.sin(a)])
        origin = rng.uniform(0, max_offset) * _free_travel(_card_corners_robot(lm, theta), d,
                                                           params) * d
        pose = _pose_showing(lm, origin, theta)
        frame = cam.capture(pose, degradation, np.random.default_rng(int(rng.integers(2**31))))
        obs = [o for o in observe(frame, params) if o.complete]
        if not obs:
            raise RuntimeError(f"no complete card seen from pose {pose.tolist()}")
        fp = feature_points(obs[0])
        poses.append(pose)
        pts.append(np.asarray(fp))
        alphas.append(fp.alpha_rad)
        alpha_true.append(float(wrap_angle(phi - theta)))
        origins.append(obs[0].origin_robot)
    arrays = [np.array(poses), np.array(pts), design.feature_points(symbol), np.array(alphas),
              np.array(alpha_true), np.array(origins)]
    for x in arrays:
        x.setflags(write=False)
    return InvarianceResult(symbol, *arrays, lm)


def demo_camera(params: RobotParams | None = None) -> tuple[CeilingCamera, np.ndarray]:
    """A busy ceiling for showing the pipeline: two cards, a blue poster, a yellow lamp.

    Returns
    -------
    camera : CeilingCamera
    pose_world : numpy.ndarray, shape (3,)
        A robot pose that sees both cards whole and the distractors.
    """
    params = params or RobotParams()
    cards = [Landmark("7", 0.12, 0.05, np.radians(35.0)), Landmark("K", -0.27, -0.08,
                                                                 np.radians(-100.0))]
    distractors = [Rectangle(0.36, -0.13, 0.16, 0.09, 0.4, (190.0, 105.0, 40.0)),
                   Disc(-0.05, -0.21, 0.05, (70.0, 200.0, 230.0)),
                   Stripe(-0.5, 0.24, 0.1, 0.26, 0.018, (175.0, 95.0, 45.0))]
    return CeilingCamera(cards, params, distractors=distractors), np.array([0.0, 0.0, 0.15])


#: The degradation of :func:`demo_frame`: dim, uneven light, warm cast, noise, Bayer sensor.
DEMO_DEGRADATION = Degradation(noise_sigma=6.0, gain=0.8, gradient=0.7, gradient_angle_rad=2.4,
                               defocus_sigma_px=0.8, colour_cast=(0.92, 1.0, 1.08), bayer=True)


def demo_frame(seed: int = 0, degradation: Degradation | None = DEMO_DEGRADATION) -> np.ndarray:
    """A real-looking degraded frame of :func:`demo_camera` (uint8 BGR, 480 x 800)."""
    cam, pose = demo_camera()
    return cam.capture(pose, degradation, np.random.default_rng(seed))
