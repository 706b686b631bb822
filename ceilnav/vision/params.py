"""Thresholds of the detection pipeline, the observation it returns, the frame check."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .. import validate
from ..features import HalfPlaneSums, feature_points, landmark_frame
from ..robot import RobotParams

__all__ = ["VisionParams", "Observation", "validate_frame"]

_DEFAULT_ROBOT = RobotParams()


@dataclass(frozen=True)
class VisionParams:
    """Thresholds of the detection pipeline (the defaults suit printed cards).

    Parameters
    ----------
    coarse_factor : int
        Down-sampling of the detection image (4: 800 x 480 -> 200 x 120).
    blue_hue_deg, yellow_hue_deg : tuple of float
        Accepted hue ranges in degrees (printed blue is roughly 200-250 deg,
        yellow 40-65 deg; the defaults leave room for colour casts).
    min_saturation : float
        Minimum HSV saturation (0-1) of a blue or yellow pixel (the bound used is
        the larger of this and the image's mean saturation + 0.15, capped at 0.6).
    min_value : float
        Minimum raw HSV value (0-1); only rejects near-black noise.
    card_side_m : tuple of float
        Side lengths (metres) between which a complete card's area must lie.
    blue_fraction : tuple of float
        Accepted blue share of a card's pixels.
    max_blue_on_rim : float
        Largest share of a blob's rim that may be blue (a card's rim is yellow).
    min_solidity, min_rect_fill : float
        Outline checks for ``complete``, at full resolution: area / convex-hull
        area and area / minimum-area-rectangle area (whole cards: >= 0.97).
    min_edge_share, edge_tolerance_px : float
        The other way to be whole, by the card's straight edges: at least
        ``min_edge_share`` of the outline's points within ``edge_tolerance_px``
        of the sides of its minimum-area rectangle, with a solidity of at least
        ``min_solidity - 0.03``. Whatever touches a card (a T-bar, a seam,
        texture) nibbles its rim by a pixel or two, which lowers the area
        ratios but leaves the edges straight; a notch or a cut corner moves a
        run of outline points off the rectangle.
    box_margin_px : int
        Margin (full-resolution pixels) of the measurement box around a blob.
    track_margin_px : int
        Search margin around a tracked box (motion between frames).
    ramp : float
        Soft weights map an unmixed colour fraction linearly from ``[ramp,
        1 - ramp]`` to ``[0, 1]``; this removes the noise floor and saturates
        the interior while keeping edges area-preserving.
    smooth_px : int
        Side of the box filter applied in the card's box before unmixing
        (1 = none). Being linear and symmetric it moves no centroid, and it
        divides the sensor and demosaicing noise by about ``smooth_px``.
    noisy_smooth_px : int
        The same filter's side for a card whose ceiling ring and own yellow
        show noise (the larger of the two applies); 3 divides the noise by 3, so a frame at
        sigma = 36 grey levels is measured like one at 12.
    max_noise_shift_px : float
        The noise measures (``noisy_smooth_px``, ``outline_smooth_px`` and the
        edge band) run for a card when the sensor noise would move its F or B
        by more than this, in pixels (predicted from the noise of its own
        yellow field, its colours and size by
        :func:`ceilnav.vision.unmix.noise_shift_px`); a good camera's noise
        (3 grey levels) stays under it and costs nothing.
    outline_smooth_px : int
        For a card whose ceiling ring and own yellow show noise, the outline behind
        ``complete`` is the 50 % contour of the card weight box-filtered over
        this side (1 = none), and its area the pixel count inside: noise
        specks on the rim then neither inflate the convex hull nor (clipped
        by the ramp) shrink the area, while a notch or hole wider than the
        filter, as an occluder leaves, still shows.
    """

    coarse_factor: int = 4
    blue_hue_deg: tuple[float, float] = (180.0, 270.0)
    yellow_hue_deg: tuple[float, float] = (30.0, 80.0)
    min_saturation: float = 0.30
    min_value: float = 0.10
    card_side_m: tuple[float, float] = (0.09, 0.40)
    blue_fraction: tuple[float, float] = (0.03, 0.75)
    max_blue_on_rim: float = 0.25
    min_solidity: float = 0.95
    min_rect_fill: float = 0.94
    min_edge_share: float = 0.93
    edge_tolerance_px: float = 3.5
    box_margin_px: int = 6
    track_margin_px: int = 40
    ramp: float = 0.12
    smooth_px: int = 1
    noisy_smooth_px: int = 3
    outline_smooth_px: int = 3
    max_noise_shift_px: float = 0.02

    def __post_init__(self) -> None:
        if not (isinstance(self.coarse_factor, int) and 1 <= self.coarse_factor <= 8):
            raise ValueError(f"coarse_factor must be an int in 1..8, got {self.coarse_factor!r}")
        for name in ("blue_hue_deg", "yellow_hue_deg", "card_side_m", "blue_fraction"):
            value = getattr(self, name)
            try:
                lo, hi = value
            except (TypeError, ValueError):
                raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
            if not (0 <= lo < hi):
                raise ValueError(
                    f"{name} must be (low, high) with 0 <= low < high, got {(lo, hi)!r}"
                )
        validate.in_range("VisionParams.max_noise_shift_px", self.max_noise_shift_px, 0.0, 10.0,
                          high_open=True, unit="px")
        if not 0 <= self.ramp < 0.5:
            raise ValueError(f"ramp must be in [0, 0.5), got {self.ramp!r}")
        smoothing = ("smooth_px", "noisy_smooth_px", "outline_smooth_px")
        for name in smoothing + ("box_margin_px", "track_margin_px"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= (1 if name in smoothing else 0)):
                raise ValueError(
                    f"{name} must be a non-negative int (an int >= 1 for the *smooth_px "
                    f"sides), got {v!r}"
                )


#: The default thresholds (an immutable instance, built once).
_DEFAULT_VISION = VisionParams()


@dataclass(frozen=True, eq=False)
class Observation:
    """One landmark seen in one frame.

    Attributes
    ----------
    F, B : numpy.ndarray, shape (2,)
        Centres of the blue (foreground) and yellow (background) pixels in the
        robot frame, metres (eq. 2).
    F_px, B_px : numpy.ndarray, shape (2,)
        The same in pixels (column, row), sub-pixel.
    n_blue, n_yellow : int
        Pixel counts (the soft weights summed and rounded).
    complete : bool
        True when the whole card is seen: no contact with the image border, a
        plausible card area and a card-like (convex, rectangular) outline (under
        noise, the outline of the smoothed card weight, see :class:`VisionParams`).
    touches_border : bool
        The card reaches the image border.
    box_px : tuple of int
        Bounding box ``(col0, row0, col1, row1)`` (end exclusive) of the card.
    sums : HalfPlaneSums
        Moments of the blue and yellow weights in robot-frame metres, split by
        the bisector of F and B; :func:`ceilnav.features.feature_points` uses them.
    area_px : int
        Card area (blue + yellow), pixels.
    solidity, rect_fill : float
        Outline measures behind ``complete`` (see :class:`VisionParams`).
    edge_share : float
        Share of the outline's points within ``edge_tolerance_px`` of the
        minimum-area rectangle's sides (see :class:`VisionParams`); worked out
        when first read if ``complete`` did not need it (a convex, rectangular
        outline is whole without it).
    """

    F: np.ndarray
    B: np.ndarray
    F_px: np.ndarray
    B_px: np.ndarray
    n_blue: int
    n_yellow: int
    complete: bool
    touches_border: bool
    box_px: tuple[int, int, int, int]
    sums: HalfPlaneSums = field(repr=False)
    area_px: int = 0
    solidity: float = 1.0
    rect_fill: float = 1.0
    #: the edge share, or what it is worked out from: (outline points, minAreaRect, tolerance)
    _edge: float | tuple = field(default=1.0, repr=False)

    @cached_property
    def edge_share(self) -> float:
        """See the class docstring."""
        e = self._edge
        return e if isinstance(e, float) else _straight_edge_share(*e)

    @property
    def origin_robot(self) -> np.ndarray:
        """Landmark-frame origin (F + B) / 2 in the robot frame, eq. (6)."""
        return landmark_frame(self.F, self.B)[0]

    @property
    def alpha_rad(self) -> float:
        """Angle of F -> B in the robot frame, eq. (7)."""
        return landmark_frame(self.F, self.B)[1]

    def feature_points(self):
        """The feature points of this observation, see :func:`ceilnav.features.feature_points`."""
        return feature_points(self)


def _chain_points(simple: np.ndarray) -> np.ndarray:
    """Every point of a contour, (n, 2), from its ``CHAIN_APPROX_SIMPLE`` form.

    The simple form keeps the ends of each horizontal, vertical or diagonal
    run; the points between them are filled in, one pixel step apart
    (``CHAIN_APPROX_NONE``'s points, in a cyclic order).
    """
    v = simple.reshape(-1, 2)
    if len(v) < 2:
        return v
    d = np.roll(v, -1, axis=0) - v
    n = np.abs(d).max(axis=1)
    k = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    return np.repeat(v, n, axis=0) + k[:, None] * np.repeat(np.sign(d), n, axis=0)


def _straight_edge_share(contour: np.ndarray, rect, tol_px: float) -> float:
    """Share of the contour's points within ``tol_px`` of the sides of ``rect`` (minAreaRect).

    ``contour`` is in ``CHAIN_APPROX_SIMPLE`` form; every point of it counts.
    """
    (cx, cy), (rw, rh), angle_deg = rect
    pts = _chain_points(contour).T.astype(float)
    px, py = pts[0] - cx, pts[1] - cy
    a = math.radians(angle_deg)
    ca, sa = math.cos(a), math.sin(a)
    # |x| and |y| of the points in the rectangle's frame, minus its half sides (written out
    # on 1-D arrays: a (n, 2) product and a minimum along its short axis cost 5x more)
    dx = np.abs(np.abs(px * ca + py * sa) - 0.5 * rw)
    dy = np.abs(np.abs(py * ca - px * sa) - 0.5 * rh)
    on_edge = np.count_nonzero(np.minimum(dx, dy) <= tol_px)
    return float(on_edge) / max(px.size, 1)


def validate_frame(frame, params: RobotParams = _DEFAULT_ROBOT) -> np.ndarray:
    """Check that ``frame`` is a uint8 BGR image of the camera's size.

    Parameters
    ----------
    frame : numpy.ndarray
        Candidate camera frame.
    params : RobotParams
        Gives the expected shape ``(image_height_px, image_width_px, 3)``.

    Returns
    -------
    numpy.ndarray
        The frame.

    Raises
    ------
    ValueError
        If the frame is None, not an array, empty, not 3-D, without 3 channels,
        not uint8, or not of the camera's size.
    """
    h, w = params.image_shape
    if type(frame) is np.ndarray and frame.dtype == np.uint8 and frame.shape == (h, w, 3):
        return frame  # the usual case, checked at once
    expected = f"a uint8 BGR image of shape ({h}, {w}, 3)"
    if frame is None:
        raise ValueError(f"frame is None; expected {expected}")
    if not isinstance(frame, np.ndarray):
        raise ValueError(f"frame must be a numpy array ({expected}), got {type(frame).__name__}")
    if frame.size == 0:
        raise ValueError(f"frame is empty (shape {frame.shape}); expected {expected}")
    if frame.ndim != 3:
        raise ValueError(
            f"frame must have 3 dimensions, got ndim={frame.ndim}; expected {expected}"
        )
    if frame.shape[2] != 3:
        raise ValueError(
            f"frame must have 3 channels (BGR), got {frame.shape[2]}; expected {expected}"
        )
    if frame.dtype != np.uint8:
        raise ValueError(f"frame dtype must be uint8, got {frame.dtype}; expected {expected}")
    if frame.shape[:2] != (h, w):
        raise ValueError(f"frame has shape {frame.shape}; expected {expected}")
    return frame
