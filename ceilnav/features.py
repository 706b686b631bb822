"""The landmark frame and the four feature points of a ceiling landmark, eqs. (6)-(8).

A landmark card has blue foreground (the glyph) and yellow background. With F
and B the centres (centroids) of the blue and of the yellow pixels, the
landmark frame (u, v) has its origin midway between F and B (eq. 6) and its
u-axis from F to B at the angle alpha (eq. 7). The u-axis splits the card into
two halves: ``u > 0`` (the paper's "first and fourth quarters") and ``u < 0``
(the "second and third quarters"). The feature points are

``F1``, ``B1``
    the centroids of the blue and of the yellow pixels with ``u > 0``;
``F2``, ``B2``
    the centroids of the blue and of the yellow pixels with ``u < 0``,

expressed in the landmark frame with the rotation of eq. (8). They do not change
when the card is rotated or translated, which is what the recognition
(:mod:`ceilnav.recognition`) relies on.

Empty half-plane convention
---------------------------
A half-plane may hold no blue (or no yellow) pixels, e.g. a glyph that lies
entirely on the F side of the bisector. The feature point is then the landmark
frame's origin ``(0, 0)``. More generally every half-plane centroid is computed
as ``sum(w p) / (sum(w) + prior_mass)``: the origin carries a *prior mass*
(``prior_mass``, default 0, i.e. the paper's plain centroid). With a positive
prior mass the feature point moves continuously to the origin as the colour's
mass in that half-plane vanishes, so a few stray pixels cannot make it jump; with
``prior_mass = 0`` it is the exact centroid whenever the half-plane holds any
mass and the origin when it holds none. The origin is the natural limit: it is
the point of the bisector ``u = 0`` nearest to both F and B, so the 1-norm
distance between two cards of which only one has mass in a half-plane stays
bounded by the distance of the other card's point from the origin.

Points must be given in a right-handed metric frame (the robot frame of eq. (2)
in metres, or a card's design frame with y up). Image coordinates (column, row)
are left-handed (rows grow downwards) and would mirror v; use
:func:`feature_points_from_masks` for images, or convert with
:func:`ceilnav.frames.pixel_to_robot` first.

This module is pure numpy.

References
----------
.. [1] Shih & Ku (2016), section 3, eqs. (6)-(8) and Figures 2 and 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .frames import rotation_matrix

__all__ = [
    "FeaturePoints",
    "HalfPlaneSums",
    "POINT_NAMES",
    "feature_points",
    "feature_points_from_points",
    "feature_points_from_masks",
    "feature_points_from_sums",
    "landmark_frame",
    "landmark_frame_xy",
    "robot_to_landmark",
    "landmark_to_robot",
]

#: Row order of :attr:`FeaturePoints.points`.
POINT_NAMES = ("F1", "B1", "F2", "B2")


@dataclass(frozen=True, eq=False)
class FeaturePoints:
    """The four feature points of one landmark and its landmark frame.

    ``np.asarray(fp)`` gives :attr:`points`, shape (4, 2).

    Attributes
    ----------
    points : numpy.ndarray, shape (4, 2)
        F1, B1, F2, B2 in the landmark (u, v) frame, in the unit of the input
        (metres for observations), eq. (8).
    origin : numpy.ndarray, shape (2,)
        Landmark-frame origin (x_c, y_c) in the input frame (the robot frame for
        observations), eq. (6).
    alpha_rad : float
        Angle of F -> B in the input frame, eq. (7).
    F, B : numpy.ndarray, shape (2,)
        Blue and yellow centroids in the input frame.
    masses : numpy.ndarray, shape (4,)
        Colour mass (pixel count or summed weight) of each half-plane, same order
        as ``points``; 0 means the point is the origin by the empty half-plane
        convention.
    """

    points: np.ndarray
    origin: np.ndarray
    alpha_rad: float
    F: np.ndarray
    B: np.ndarray
    masses: np.ndarray

    def __array__(self, dtype=None, copy=None):
        arr = self.points if dtype is None else self.points.astype(dtype)
        return arr.copy() if copy else arr

    @property
    def origin_robot(self) -> np.ndarray:
        """The origin (eq. 6) in the robot frame, for observations."""
        return self.origin

    @property
    def separation(self) -> float:
        """Distance |F - B|, the length that makes alpha well defined."""
        (bx, by), (fx, fy) = _floats2(self.B), _floats2(self.F)
        return float(np.hypot(bx - fx, by - fy))

    @property
    def empty(self) -> np.ndarray:
        """Boolean (4,): which feature points fell back to the origin."""
        return self.masses <= 0.0

    def as_dict(self) -> dict[str, np.ndarray]:
        """The points by name, ``{"F1": (u, v), ...}``."""
        return {name: self.points[i] for i, name in enumerate(POINT_NAMES)}


@dataclass(frozen=True, eq=False)
class HalfPlaneSums:
    """Zeroth and first moments of blue and yellow split by the landmark bisector.

    This is what an image pipeline hands to :func:`feature_points_from_sums`
    after one pass over the card: the full-colour moments give F and B, the
    half-plane moments (for ``u > 0``; the ``u < 0`` half is the difference)
    give the feature points.

    Attributes
    ----------
    blue_mass, yellow_mass : float
        Total weight of the blue and of the yellow pixels.
    blue_first, yellow_first : numpy.ndarray, shape (2,)
        ``sum(w * p)`` of the blue and of the yellow pixels.
    blue_pos_mass, yellow_pos_mass : float
        Weight with ``u > 0``.
    blue_pos_first, yellow_pos_first : numpy.ndarray, shape (2,)
        ``sum(w * p)`` with ``u > 0``.
    """

    blue_mass: float
    yellow_mass: float
    blue_first: np.ndarray
    yellow_first: np.ndarray
    blue_pos_mass: float
    yellow_pos_mass: float
    blue_pos_first: np.ndarray
    yellow_pos_first: np.ndarray

    @classmethod
    def from_pixel_moments(cls, moments_px, params) -> HalfPlaneSums:
        """The sums in the robot frame from pixel moments, eq. (2).

        Parameters
        ----------
        moments_px : array_like, shape (4, 3)
            One row each for blue, yellow, blue with ``u > 0`` and yellow with
            ``u > 0``: ``(sum(w), sum(w * c), sum(w * r))`` over image pixels
            (column c, row r).
        params : RobotParams
            Camera scale and image centre.

        Returns
        -------
        HalfPlaneSums
            The masses as given, the first moments ``sum(w * p)`` in metres.

        References
        ----------
        Shih & Ku (2016), eq. (2): ``x_r = c - 400``, ``y_r = 240 - r``, scaled
        to metres as in :func:`ceilnav.frames.pixel_to_robot`.
        """
        # plain floats: this runs once per card per frame, where numpy's array calls would
        # cost more than the arithmetic
        try:
            rows = [tuple(map(float, r)) for r in moments_px]
        except TypeError:
            rows = []
        if len(rows) != 4 or any(len(r) != 3 for r in rows):
            raise ValueError("moments_px must have shape (4, 3): (mass, sum c, sum r) of blue, "
                             f"yellow, blue u > 0, yellow u > 0; got {np.shape(moments_px)}")
        s, oc, orow = params.metres_per_pixel, params.origin_col_px, params.origin_row_px
        (bm, _, _), (ym, _, _), (bpm, _, _), (ypm, _, _) = rows
        bf, yf, bpf, ypf = (np.array([s * (mc - oc * mass), s * (orow * mass - mr)])
                            for mass, mc, mr in rows)
        return cls(blue_mass=bm, yellow_mass=ym, blue_first=bf, yellow_first=yf,
                   blue_pos_mass=bpm, yellow_pos_mass=ypm, blue_pos_first=bpf,
                   yellow_pos_first=ypf)


def landmark_frame(F, B) -> tuple[np.ndarray, float]:
    """Origin and orientation of the landmark frame from F and B, eqs. (6)-(7).

    Parameters
    ----------
    F, B : array_like, shape (2,)
        Blue (foreground) and yellow (background) centres.

    Returns
    -------
    origin : numpy.ndarray, shape (2,)
        ``(F + B) / 2``, eq. (6).
    alpha_rad : float
        ``atan2(y_B - y_F, x_B - x_F)``, eq. (7).

    Raises
    ------
    ValueError
        If F or B is not a finite 2-vector, or F == B (the paper assumes F != B;
        alpha is then undefined).

    References
    ----------
    Shih & Ku (2016), eqs. (6) and (7).
    """
    F = _vec2(F, "F")
    B = _vec2(B, "B")
    if not np.any(B - F):
        raise ValueError(
            f"F and B coincide at {F.tolist()}: the landmark frame (eq. 7) needs F != B"
        )
    ox, oy, alpha = landmark_frame_xy(float(F[0]), float(F[1]), float(B[0]), float(B[1]))
    return np.array([ox, oy]), alpha


def landmark_frame_xy(fx: float, fy: float, bx: float, by: float) -> tuple[float, float, float]:
    """The landmark frame's origin and angle in plain floats, eqs. (6)-(7).

    The one definition the package uses (:func:`landmark_frame`, the feature
    points, :class:`ceilnav.vision.Observation`, guidance and
    :func:`ceilnav.recognition.pose_from_landmark` all call it); no
    validation, for per-frame loops.

    Returns
    -------
    tuple of float
        ``(x_o, y_o, alpha_rad)``: ``((F + B) / 2, atan2(y_B - y_F, x_B - x_F))``.

    References
    ----------
    Shih & Ku (2016), eqs. (6) and (7).
    """
    return 0.5 * (fx + bx), 0.5 * (fy + by), math.atan2(by - fy, bx - fx)


def robot_to_landmark(p, origin, alpha_rad: float) -> np.ndarray:
    """Map points into the landmark (u, v) frame with the rotation of eq. (8).

    ``[u, v] = [[cos a, sin a], [-sin a, cos a]] @ (p - origin)``.

    Parameters
    ----------
    p : array_like, shape (2,) or (N, 2)
        Points in the frame of ``origin`` (the robot frame for observations).
    origin : array_like, shape (2,)
        Landmark-frame origin, eq. (6).
    alpha_rad : float
        Landmark-frame orientation, eq. (7).

    Returns
    -------
    numpy.ndarray
        (u, v), same shape as ``p``.

    References
    ----------
    Shih & Ku (2016), eq. (8).
    """
    p = np.asarray(p, dtype=float)
    c, s = np.cos(alpha_rad), np.sin(alpha_rad)
    rot = np.array([[c, s], [-s, c]])  # eq. (8) as printed
    return (p - np.asarray(origin, dtype=float)) @ rot.T


def landmark_to_robot(uv, origin, alpha_rad: float) -> np.ndarray:
    """Inverse of :func:`robot_to_landmark` (inverse of eq. 8)."""
    uv = np.asarray(uv, dtype=float)
    return uv @ rotation_matrix(alpha_rad).T + np.asarray(origin, dtype=float)


def feature_points_from_sums(sums: HalfPlaneSums, prior_mass: float = 0.0) -> FeaturePoints:
    """Feature points from half-plane moments (eqs. 6-8).

    The half-plane moments must have been taken with the bisector of the F and B
    that the full moments give (``u > 0`` on the B side).

    Parameters
    ----------
    sums : HalfPlaneSums
        Moments of the blue and yellow pixels, see :class:`HalfPlaneSums`.
    prior_mass : float, optional
        Mass placed at the landmark-frame origin in every half-plane centroid
        (see the module's empty half-plane convention); 0 gives plain centroids.

    Returns
    -------
    FeaturePoints

    Raises
    ------
    ValueError
        If a colour has no mass (no blue or no yellow at all), or F == B.

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(8).
    """
    if not (math.isfinite(prior_mass) and prior_mass >= 0):
        raise ValueError(f"prior_mass must be a finite number >= 0, got {prior_mass!r}")
    if not sums.blue_mass > 0:
        raise ValueError("no blue (foreground) mass: F is undefined")
    if not sums.yellow_mass > 0:
        raise ValueError("no yellow (background) mass: B is undefined")
    bfx, bfy = _floats2(sums.blue_first)
    yfx, yfy = _floats2(sums.yellow_first)
    bm, ym = float(sums.blue_mass), float(sums.yellow_mass)
    fx, fy = bfx / bm, bfy / bm
    bx, by = yfx / ym, yfy / ym
    if fx == bx and fy == by:
        raise ValueError(f"F and B coincide at {[fx, fy]}: the landmark frame (eq. 7) needs F != B")
    ox, oy, alpha = landmark_frame_xy(fx, fy, bx, by)  # eqs. (6)-(7)
    ca, sa = math.cos(alpha), math.sin(alpha)
    bpx, bpy = _floats2(sums.blue_pos_first)
    ypx, ypy = _floats2(sums.yellow_pos_first)
    bpm, ypm = float(sums.blue_pos_mass), float(sums.yellow_pos_mass)
    halves = (
        (bpm, bpx, bpy),  # F1
        (ypm, ypx, ypy),  # B1
        (bm - bpm, bfx - bpx, bfy - bpy),  # F2
        (ym - ypm, yfx - ypx, yfy - ypy),  # B2
    )
    tiny = 1e-12 * max(bm, ym)
    # (u, v) of F1, B1, F2, B2, then the origin, F and B: rows of one (7, 2) array
    vals = [0.0] * 8 + [ox, oy, fx, fy, bx, by]
    masses = [0.0] * 4
    for i, (m, sx, sy) in enumerate(halves):
        if m <= tiny:
            continue  # empty half-plane: the origin (0, 0)
        masses[i] = m
        # centroid, shrunk towards the origin by the prior mass
        cx = (sx + prior_mass * ox) / (m + prior_mass) - ox
        cy = (sy + prior_mass * oy) / (m + prior_mass) - oy
        vals[2 * i] = ca * cx + sa * cy  # eq. (8)
        vals[2 * i + 1] = -sa * cx + ca * cy
    rows = np.array(vals).reshape(7, 2)
    return FeaturePoints(
        points=rows[:4],
        origin=rows[4],
        alpha_rad=alpha,
        F=rows[5],
        B=rows[6],
        masses=np.array(masses),
    )


def feature_points_from_points(
    blue_xy, yellow_xy, blue_w=None, yellow_w=None, prior_mass: float = 0.0
) -> FeaturePoints:
    """Landmark frame and feature points from weighted blue and yellow point sets.

    Parameters
    ----------
    blue_xy, yellow_xy : array_like, shape (N, 2) and (M, 2)
        Positions of the blue (foreground) and yellow (background) pixels in a
        right-handed metric frame (robot frame in metres, or a design frame with
        y up). Not image (column, row) coordinates: see the module notes.
    blue_w, yellow_w : array_like, shape (N,) and (M,), optional
        Non-negative weights, e.g. fractional pixel coverage; 1 by default.
    prior_mass : float, optional
        Mass at the origin in every half-plane centroid; 0 (default) gives the
        paper's centroids and the origin for an empty half-plane.

    Returns
    -------
    FeaturePoints
        F1, B1, F2, B2 in the landmark frame (``np.asarray`` gives the (4, 2)
        array), the origin and alpha in the input frame. A point with ``u == 0``
        exactly counts half to each half-plane.

    Raises
    ------
    ValueError
        On malformed input, negative or non-finite weights, an empty colour, or
        F == B.

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(8).
    """
    bxy, bw = _weighted_points(blue_xy, blue_w, "blue")
    yxy, yw = _weighted_points(yellow_xy, yellow_w, "yellow")
    bm, ym = float(bw.sum()), float(yw.sum())
    if not bm > 0:
        raise ValueError("blue point set has no mass: F is undefined")
    if not ym > 0:
        raise ValueError("yellow point set has no mass: B is undefined")
    bfirst = bw @ bxy
    yfirst = yw @ yxy
    origin, alpha = landmark_frame(bfirst / bm, yfirst / ym)
    direction = np.array([np.cos(alpha), np.sin(alpha)])

    def positive_half(xy, w):
        u = (xy - origin) @ direction
        h = np.where(u > 0, 1.0, np.where(u < 0, 0.0, 0.5)) * w
        return float(h.sum()), h @ xy

    bpm, bpf = positive_half(bxy, bw)
    ypm, ypf = positive_half(yxy, yw)
    sums = HalfPlaneSums(bm, ym, bfirst, yfirst, bpm, ypm, bpf, ypf)
    return feature_points_from_sums(sums, prior_mass=prior_mass)


def feature_points_from_masks(
    blue_mask, yellow_mask, metres_per_pixel: float = 1.0, prior_mass: float = 0.0
) -> FeaturePoints:
    """Feature points from two weight images of a card (e.g. a rendered design).

    Pixel (column c, row r) sits at ``(x, y) = (c, -r) * metres_per_pixel``, a
    right-handed frame with y up (the orientation of eq. 2), so the result is
    the same as for the card seen by the robot camera.

    Parameters
    ----------
    blue_mask, yellow_mask : array_like, shape (H, W)
        Non-negative weights (booleans, 0/255 masks or fractional coverage) of the
        blue glyph and of the yellow background.
    metres_per_pixel : float, optional
        Scale of the images; the points come out in this unit.
    prior_mass : float, optional
        See :func:`feature_points_from_points`, in pixel units of mass.

    Returns
    -------
    FeaturePoints
        ``origin``, ``F`` and ``B`` are in the (x, y) = (c, -r) * scale frame.

    Raises
    ------
    ValueError
        If the masks are not 2-D of the same shape, or a colour is empty.

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(8).
    """
    b = np.asarray(blue_mask, dtype=float)
    y = np.asarray(yellow_mask, dtype=float)
    if b.ndim != 2 or y.shape != b.shape:
        raise ValueError(
            f"blue_mask and yellow_mask must be 2-D arrays of one shape, got {b.shape} "
            f"and {y.shape}"
        )
    if not (np.isfinite(metres_per_pixel) and metres_per_pixel > 0):
        raise ValueError(f"metres_per_pixel must be > 0, got {metres_per_pixel!r}")
    rows, cols = np.nonzero((b > 0) | (y > 0))
    xy = np.column_stack([cols, -rows]).astype(float) * metres_per_pixel
    return feature_points_from_points(
        xy, xy, b[rows, cols], y[rows, cols], prior_mass=prior_mass
    )


def feature_points(observation, prior_mass: float = 0.0) -> FeaturePoints:
    """The four feature points F1, B1, F2, B2 of an observed landmark (eqs. 6-8).

    Parameters
    ----------
    observation : ceilnav.vision.Observation or HalfPlaneSums
        An observation from :func:`ceilnav.vision.observe` (its ``sums`` are
        half-plane moments in robot-frame metres), or the moments themselves.
    prior_mass : float, optional
        See :func:`feature_points_from_sums`.

    Returns
    -------
    FeaturePoints
        ``np.asarray(result).shape == (4, 2)``: F1, B1, F2, B2 in the landmark
        frame (metres); ``origin`` (robot frame) and ``alpha_rad`` of eqs. (6)-(7).

    Raises
    ------
    ValueError
        If the argument carries no half-plane moments.

    References
    ----------
    Shih & Ku (2016), eqs. (6)-(8).
    """
    if isinstance(observation, HalfPlaneSums):
        return feature_points_from_sums(observation, prior_mass)
    sums = getattr(observation, "sums", None)
    if not isinstance(sums, HalfPlaneSums):
        raise ValueError(
            "feature_points expects a ceilnav.vision.Observation (with .sums) or a "
            f"HalfPlaneSums, got {type(observation).__name__}"
        )
    return feature_points_from_sums(sums, prior_mass)


def _floats2(v) -> tuple[float, float]:
    """The two entries of a 2-vector as Python floats (fast for a float array)."""
    if type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (2,):
        return v.tolist()
    a, b = v
    return float(a), float(b)


def _vec2(v, name: str) -> np.ndarray:
    arr = np.asarray(v, dtype=float)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite 2-vector, got {v!r}")
    return arr


def _weighted_points(xy, w, name: str) -> tuple[np.ndarray, np.ndarray]:
    if xy is None:
        raise ValueError(f"{name}_xy must be an (N, 2) array of points, got None")
    arr = np.asarray(xy, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name}_xy must have shape (N, 2), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}_xy must be finite")
    if w is None:
        weights = np.ones(arr.shape[0])
    else:
        weights = np.asarray(w, dtype=float)
        if weights.shape != (arr.shape[0],):
            raise ValueError(
                f"{name}_w must have shape ({arr.shape[0]},) to match {name}_xy, "
                f"got {weights.shape}"
            )
        if not np.all(np.isfinite(weights)) or np.any(weights < 0):
            raise ValueError(f"{name}_w must be finite and >= 0")
    return arr, weights
