"""The landmark detection pipeline of the paper's Figure 8, with OpenCV.

The paper's FPGA pipeline is colour space transformation, histogram
equalisation, colour detection (blue and yellow), filtering, blob analysis and
tracking. Here it runs coarse to fine, which keeps a whole 800 x 480 frame under
a millisecond on one core, about twice as fast as ``cv2.aruco`` marker detection
(see :func:`ceilnav.experiments.bench_vision`):

1. **Colour space transformation** -- a 1/4-scale copy of the frame
   (nearest-neighbour, so colours are not mixed) is converted to HSV.
2. **Colour detection** -- blue (hue ``blue_hue_deg``, default 180-270 deg) and
   yellow (``yellow_hue_deg``, 30-80 deg) by hue and saturation. The
   saturation bound adapts to the scene (0.15 above the mean saturation,
   i.e. the ceiling's, which a colour cast raises); the value has only a low
   bound, because equalising V over a mostly grey frame pushes the dark blue
   glyph towards V = 0 (the pitfall of a global histogram equalisation).
3. **Filtering** -- the external contours of blue | yellow are filled, which
   joins a glyph to its card across the mixed, grey-looking blue/yellow edge
   pixels and drops isolated specks (blobs smaller than a partial card).
4. **Blob analysis** -- a blob must hold both colours, a plausible blue
   fraction and almost no blue on its rim (a landmark is a yellow card
   *containing* blue). To be ``complete`` it must also have a plausible card
   area, a convex (solidity) and rectangular (fill of the minimum-area
   rectangle) outline at full resolution, and no contact with the image border.
   Under sensor noise the raw 50 % contour of the card weight is ragged (noise
   specks join the rim and inflate the convex hull, and the ramp's clipping
   shrinks the soft area), so there the outline is the 50 % contour of the
   box-filtered card weight and its area the pixel count inside
   (``outline_smooth_px``); a notch or hole left by an occluder still shows.
5. **Histogram equalisation, locally** -- inside each card's box the
   illumination is flattened with a gain plane fitted to the ceiling around the
   card, and each full-resolution pixel is unmixed (``cv2.transform``) into
   fractions of the card's own blue, yellow and ceiling colours, measured on
   the coarse image. This normalises gain, gradient and colour cast the way the
   paper's equalisation does, and gives soft (fractional) weights at edges,
   hence sub-pixel centroids (a few hundredths of a pixel on a clean frame).
   When the ceiling around the card shows noise, the box is box-filtered
   before unmixing (``noisy_smooth_px``; linear and symmetric, it moves no
   centroid and divides the noise) and soft weights are kept only within 2 px
   of each colour's 50 % contour, so noise far from an edge adds nothing. Where the
   ring is quiet (a clean frame) neither step runs; a steep illumination
   gradient also counts as noise here (the filters then run too; being
   symmetric they move no centroid).
   :func:`stages` shows the paper's V equalisation inside each box for comparison.
6. **Centroids and feature moments** -- moments of the soft weights give F and
   B (robot frame, metres, eq. 2) and, with the half-plane of the bisector of F
   and B drawn anti-aliased into the box, the moments that
   :func:`ceilnav.features.feature_points` turns into F1, B1, F2, B2 (eqs. 6-8).
7. **Tracking** -- :class:`Tracker` (or ``observe(frame, prior_boxes=...)``)
   searches only around the boxes of the previous frame and re-detects on the
   whole frame every ``redetect_every`` frames or when a track is lost.

Pixel coordinates follow OpenCV: integer (c, r) is the centre of pixel column c,
row r (as :mod:`ceilnav.camera` renders).

References
----------
.. [1] Shih & Ku (2016), section 5.1 and Figure 8; eqs. (2), (6)-(8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .features import HalfPlaneSums, feature_points, landmark_frame, landmark_to_robot
from .frames import robot_to_pixel
from .robot import RobotParams

__all__ = [
    "VisionParams",
    "Observation",
    "observe",
    "stages",
    "Tracker",
    "validate_frame",
]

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
        The same filter's side for a card whose ceiling ring shows noise (the
        larger of the two applies); 3 divides the noise by 3, so a frame at
        sigma = 36 grey levels is measured like one at 12.
    outline_smooth_px : int
        For a card whose ceiling ring shows noise, the outline behind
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
        minimum-area rectangle's sides (see :class:`VisionParams`).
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
    edge_share: float = 1.0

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


# ---------------------------------------------------------------------------------------------
# coarse stage: colour detection, filtering, blob analysis


@dataclass(frozen=True, eq=False)
class _Candidate:
    box_coarse: tuple[int, int, int, int]  # x, y, w, h in the coarse image of the region
    blob_box: tuple[int, int, int, int]  # tight x, y, w, h of the blob, coarse
    label_mask: np.ndarray  # uint8 0/255 of the blob inside box_coarse
    ref_bgr: np.ndarray  # (3, 3): columns blue, yellow, ceiling
    gain_plane: np.ndarray | None  # relative gain k0 + k1 c + k2 r (full-res pixels) or None
    region_origin: tuple[int, int]  # full-res (col, row) of the coarse image's (0, 0)
    touches_region: bool
    gate_needed: bool  # another blob lies near: restrict the weights to this blob
    noisy: bool  # sensor noise high enough to need the edge band
    plausible_shape: bool
    saturation_lo: int  # the saturation bound of the colour masks (0-255)
    card_noise: float  # largest channel standard deviation of the card's yellow (coarse)


def _fit_gain_plane(grey, ring, origin_px, f: int, min_change: float = 0.02):
    """Relative illumination gain ``k0 + k1 c + k2 r`` around a card, or None if flat.

    A least-squares plane through the brightness of the ceiling pixels in
    ``ring`` (coarse image, pixel pitch ``f`` full-resolution pixels, pixel
    (0, 0) at full-resolution ``origin_px``), normalised to mean 1 there; the
    sums come from two image-moment calls. None when there are too few ring
    pixels, they are saturated or dark, or the gain changes by less than
    ``min_change`` across the box.
    """
    mr = cv2.moments(ring, True)
    n = mr["m00"]
    if n < 12:
        return None
    ml = cv2.moments(cv2.bitwise_and(grey, ring))
    mean = ml["m00"] / n
    if mean < 15.0 or mean > 245.0:
        return None  # dark or saturated ceiling: its brightness says nothing about the gain
    xm, ym = mr["m10"] / n, mr["m01"] / n
    scc, srr, scr = mr["mu20"], mr["mu02"], mr["mu11"]
    det = scc * srr - scr * scr
    if det <= 1e-6 * max(scc * srr, 1.0):
        return None  # the ring pixels are collinear: no plane
    bc = (ml["m10"] - xm * ml["m00"]) / mean
    br = (ml["m01"] - ym * ml["m00"]) / mean
    k1 = (srr * bc - scr * br) / det / f  # per full-resolution pixel
    k2 = (scc * br - scr * bc) / det / f
    h, w = grey.shape
    if (abs(k1) * w + abs(k2) * h) * f < min_change:
        return None
    c_m = origin_px[0] + f * xm
    r_m = origin_px[1] + f * ym
    return np.array([1.0 - k1 * c_m - k2 * r_m, k1, k2])


def _hue_bounds(deg: tuple[float, float]) -> tuple[int, int]:
    return int(math.floor(deg[0] / 2.0)), min(int(math.ceil(deg[1] / 2.0)), 180)


def _saturation_bound(hsv: np.ndarray, vp: VisionParams) -> int:
    """The adaptive saturation bound of :func:`_colour_masks`, 0-255."""
    return max(int(round(vp.min_saturation * 255)), min(int(cv2.mean(hsv)[1]) + 38, 153))


def _colour_masks(hsv: np.ndarray, vp: VisionParams, s_lo: int | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Blue and yellow masks by hue and saturation.

    The saturation bound adapts to the scene: at least ``vp.min_saturation``
    and at least 0.15 above the mean saturation of the image (mostly the
    ceiling's, which a colour cast raises), but never above 0.6.
    """
    if s_lo is None:
        s_lo = _saturation_bound(hsv, vp)
    v_lo = int(round(vp.min_value * 255))
    b0, b1 = _hue_bounds(vp.blue_hue_deg)
    y0, y1 = _hue_bounds(vp.yellow_hue_deg)
    blue = cv2.inRange(hsv, (b0, s_lo, v_lo), (b1, 255, 255))
    yellow = cv2.inRange(hsv, (y0, s_lo, v_lo), (y1, 255, 255))
    return blue, yellow


_K3 = np.ones((3, 3), np.uint8)
_K5 = np.ones((5, 5), np.uint8)
_K9 = np.ones((9, 9), np.uint8)


def _coarse(frame: np.ndarray, region, vp: VisionParams):
    """Coarse image of a region, its colour masks and the card mask (blue | yellow)."""
    x0, y0, x1, y1 = region
    f = vp.coarse_factor
    wc, hc = (x1 - x0) // f, (y1 - y0) // f
    small = cv2.resize(frame[y0:y1, x0:x1], (wc, hc), interpolation=cv2.INTER_NEAREST)
    hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
    s_lo = _saturation_bound(hsv, vp)
    blue, yellow = _colour_masks(hsv, vp, s_lo)
    return small, hsv, blue, yellow, cv2.bitwise_or(blue, yellow), s_lo


def _candidates(frame, region, params: RobotParams, vp: VisionParams, keep_rejected=False):
    """Blob analysis on the coarse image of ``region``: landmark-like blobs.

    The blobs are the external contours of blue | yellow, filled (so a glyph
    separated from its background by mixed, grey-looking edge pixels stays
    inside its card).
    """
    small, hsv, blue, yellow, card, s_lo = _coarse(frame, region, vp)
    f = vp.coarse_factor
    hc, wc = card.shape
    contours, _ = cv2.findContours(card, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    s_c = params.metres_per_pixel * f
    min_full = (vp.card_side_m[0] / s_c) ** 2
    max_full = (vp.card_side_m[1] / s_c) ** 2 * 2.0  # the largest card at any angle
    min_partial = 0.08 * min_full
    out, rejected = [], []
    boxes = [cv2.boundingRect(cnt) for cnt in contours]
    for i, cnt in enumerate(contours):
        x, y, w, h = boxes[i]
        if w * h < min_partial:
            continue
        # the blob's pixels, in its box with a 3-pixel frame for the rim and the ring
        xa, ya = max(x - 3, 0), max(y - 3, 0)
        xb, yb = min(x + w + 3, wc), min(y + h + 3, hc)
        lab = np.zeros((yb - ya, xb - xa), np.uint8)
        cv2.drawContours(lab, [cnt], 0, 255, -1, offset=(-xa, -ya))
        area = cv2.countNonZero(lab)
        reason = None
        if area < min_partial or area > max_full:
            reason = "area"
        else:
            bl = cv2.bitwise_and(blue[ya:yb, xa:xb], lab)
            yl = cv2.bitwise_and(yellow[ya:yb, xa:xb], lab)
            nb, ny = cv2.countNonZero(bl), cv2.countNonZero(yl)
            if nb == 0 or ny == 0:
                reason = "one colour"
            elif not vp.blue_fraction[0] <= nb / (nb + ny) <= vp.blue_fraction[1]:
                reason = "blue fraction"
            else:
                # the rim: the blob's outline pixels (the contour, all points)
                rim = cnt[:, 0, :]
                n_blue_rim = int(np.count_nonzero(blue[rim[:, 1], rim[:, 0]]))
                if n_blue_rim > vp.max_blue_on_rim * len(rim):
                    reason = "blue on rim"
        if reason is not None:
            if keep_rejected:
                rejected.append(((x, y, w, h), reason))
            continue
        touches = x == 0 or y == 0 or x + w == wc or y + h == hc
        gate_needed = any(
            bx < xb + 1 and xa - 1 < bx + bw and by < yb + 1 and ya - 1 < by + bh
            for j, (bx, by, bw, bh) in enumerate(boxes)
            if j != i
        )
        plausible = min_full <= area <= max_full  # the outline is checked at full resolution
        # reference colours: blue and yellow of the blob, the ceiling ring around it
        ssub = small[ya:yb, xa:xb]
        # the ceiling ring: the box's 3-pixel frame around the blob, minus the blob's
        # immediate neighbours (mixed edge colours) and anything coloured
        ring = cv2.bitwise_not(cv2.bitwise_or(cv2.dilate(lab, _K3), card[ya:yb, xa:xb]))
        ring = _ceiling_ring(ssub, ring)
        n_ring = cv2.countNonZero(ring)
        ref_b = cv2.mean(ssub, bl)[:3]
        ref_y, sd_y = cv2.meanStdDev(ssub, mask=yl)
        ref_y = ref_y.ravel().tolist()
        inner_y = cv2.erode(yl, _K3)
        if cv2.countNonZero(inner_y) >= 8:
            sd_y = cv2.meanStdDev(ssub, mask=inner_y)[1]
        card_noise = float(sd_y.max())
        spread = math.inf
        if n_ring >= 3:
            mean_c, sd_c = cv2.meanStdDev(ssub, mask=ring)
            ref_c = mean_c.ravel().tolist()
            spread = max(sd_c.ravel().tolist())
        else:
            ref_c = [max(ref_y)] * 3
        # the ring's spread (noise, texture, illumination) against the ramp's noise floor
        contrast = max(abs(a - b) for a, b in zip(ref_y, ref_c, strict=True))
        noisy = spread > 0.08 * vp.ramp * contrast
        refs = np.array([ref_b, ref_y, ref_c], dtype=float).T
        # illumination: a gain plane fitted to the ceiling ring (when the ring is not
        # flat); the references are brought to the ring's mean gain (blue and yellow
        # measured near the blob centre)
        ox, oy = region[0] + xa * f, region[1] + ya * f  # full-res pixel of ssub[0, 0]
        gain_plane = None
        n_inner = cv2.countNonZero(inner_y)
        if n_inner >= 12 and card_noise > 1.0:
            # the card's own yellow field is one colour: its brightness is the illumination,
            # whatever the ceiling around it (a vent, a lamp, a bar) looks like
            grey = cv2.cvtColor(ssub, cv2.COLOR_BGR2GRAY)
            gain_plane = _fit_gain_plane(grey, inner_y, (ox, oy), f)
        elif n_ring >= 12 and spread > 1.0:
            grey = cv2.cvtColor(ssub, cv2.COLOR_BGR2GRAY)
            gain_plane = _fit_gain_plane(grey, ring, (ox, oy), f)
        if gain_plane is not None:
            cx, cy = region[0] + f * (x + 0.5 * w), region[1] + f * (y + 0.5 * h)
            g = gain_plane[0] + gain_plane[1] * cx + gain_plane[2] * cy
            refs[:, :2] /= min(max(g, 0.2), 5.0)
        out.append(
            _Candidate(
                box_coarse=(xa, ya, xb - xa, yb - ya),
                blob_box=(x, y, w, h),
                label_mask=lab,
                ref_bgr=refs,
                gain_plane=gain_plane,
                region_origin=(region[0], region[1]),
                touches_region=touches,
                gate_needed=gate_needed,
                noisy=noisy,
                plausible_shape=plausible,
                saturation_lo=s_lo,
                card_noise=card_noise,
            )
        )
    if keep_rejected:
        return out, rejected, (small, hsv, blue, yellow, card)
    return out


def _ceiling_ring(ssub: np.ndarray, ring: np.ndarray) -> np.ndarray:
    """The ring pixels that show the ceiling itself, not a bar, seam, lamp or stain crossing it.

    Pixels whose grey level is more than 20 % (+ 8 levels) from the ring's
    median are dropped, so a T-bar, a seam or a light panel touching the card
    neither sets the ceiling's reference colour nor tilts the gain plane; an
    illumination gradient (a few per cent across a card) stays in.
    """
    grey = cv2.cvtColor(ssub, cv2.COLOR_BGR2GRAY)
    vals = grey[ring > 0]
    if vals.size < 8:
        return ring
    med = float(np.median(vals))
    tol = 0.2 * med + 8.0
    near = cv2.inRange(grey, max(med - tol, 0.0), min(med + tol, 255.0))
    kept = cv2.bitwise_and(ring, near)
    return kept if cv2.countNonZero(kept) >= max(8, vals.size // 4) else ring


# ---------------------------------------------------------------------------------------------
# fine stage: soft weights, sub-pixel centroids, half-plane moments


def _unmix_matrix(ref_bgr: np.ndarray, ramp: float) -> np.ndarray | None:
    """3x4 affine map from BGR to soft weights (0-255) of blue, yellow and the whole card.

    Each pixel is modelled as the ceiling colour C plus fractions a, b of the
    differences (blue - C) and (yellow - C), i.e. a mixture whose fractions sum
    to one; (a, b) is the least-squares solution. (A free-gain model, fractions
    not summing to one, is ill-conditioned: blue and yellow are complementary,
    their mixture is grey like the ceiling; the gain is removed beforehand.)
    The fractions are then mapped from ``[ramp, 1 - ramp]`` to 0-255. None if
    the colours are too close to tell apart.
    """
    (b0, y0, c0), (b1, y1, c1), (b2, y2, c2) = ref_bgr.tolist()
    u = (b0 - c0, b1 - c1, b2 - c2)  # blue - ceiling
    v = (y0 - c0, y1 - c1, y2 - c2)  # yellow - ceiling
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    vv = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    uv = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    det = uu * vv - uv * uv
    # well conditioned: both colours differ from the ceiling and from each other
    if min(uu, vv) < 100.0 or det < (0.05 * max(uu, vv)) ** 2:
        return None
    gain = 255.0 / (1.0 - 2.0 * ramp)
    off = gain * ramp
    # rows of the pseudo-inverse (written out: this runs once per card and frame)
    pa0 = gain * (vv * u[0] - uv * v[0]) / det
    pa1 = gain * (vv * u[1] - uv * v[1]) / det
    pa2 = gain * (vv * u[2] - uv * v[2]) / det
    pb0 = gain * (uu * v[0] - uv * u[0]) / det
    pb1 = gain * (uu * v[1] - uv * u[1]) / det
    pb2 = gain * (uu * v[2] - uv * u[2]) / det
    oa = -sum((pa0 * c0, pa1 * c1, pa2 * c2)) - off
    ob = -sum((pb0 * c0, pb1 * c1, pb2 * c2)) - off
    # card = blue + yellow fractions
    return np.array(
        [
            [pa0, pa1, pa2, oa],
            [pb0, pb1, pb2, ob],
            [pa0 + pb0, pa1 + pb1, pa2 + pb2, oa + ob + off],
        ],
        np.float32,
    )


def _flatten_gain(roi: np.ndarray, cand: _Candidate, c0: int, r0: int, f: int) -> np.ndarray:
    """Divide a box of the frame by the fitted relative illumination gain (a plane).

    The inverse gain is sampled on a coarse grid and bilinearly up-sampled, which
    reproduces a plane exactly.
    """
    h, w = roi.shape[:2]
    k = cand.gain_plane
    hs, ws = -(-h // f) + 1, -(-w // f) + 1
    cols = c0 - 0.5 + f * (np.arange(ws) + 0.5)
    rows = r0 - 0.5 + f * (np.arange(hs) + 0.5)
    g = k[0] + k[1] * cols[None, :] + k[2] * rows[:, None]
    inv = np.clip(np.rint(128.0 / np.maximum(g, 0.2)), 0, 255).astype(np.uint8)
    inv3 = cv2.merge([inv, inv, inv])
    full = cv2.resize(inv3, (ws * f, hs * f), interpolation=cv2.INTER_LINEAR)[:h, :w]
    return cv2.multiply(roi, full, scale=1.0 / 128.0)


def _half_plane_mask(shape, origin_px, direction, lo=(0, 0)) -> np.ndarray:
    """Anti-aliased 0-255 mask of the half-plane ``(p - origin) . direction > 0``.

    ``shape`` is (h, w) or (h, w, channels); the mask has that shape.
    """
    h, w = shape[:2]
    big = 2.0 * (h + w)
    ox, oy = float(origin_px[0]) - lo[0], float(origin_px[1]) - lo[1]
    dx, dy = float(direction[0]) * big, float(direction[1]) * big
    nx, ny = -dy, dx
    # corners in 1/16 pixel (fixed point with 4 fractional bits), truncated like astype(int32)
    poly = np.array(
        [
            [int((ox + nx) * 16.0), int((oy + ny) * 16.0)],
            [int((ox - nx) * 16.0), int((oy - ny) * 16.0)],
            [int((ox - nx + dx) * 16.0), int((oy - ny + dy) * 16.0)],
            [int((ox + nx + dx) * 16.0), int((oy + ny + dy) * 16.0)],
        ],
        np.int32,
    )
    mask = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(mask, poly, (255, 255, 255), cv2.LINE_AA, 4)
    return mask


#: Pixel indices 0, 1, 2, ... as floats (read-only), sliced for the moments of a box.
_INDEX = np.arange(4096, dtype=float)
_INDEX.setflags(write=False)
#: Rows 1 and c: one product with a box's column sums gives the zeroth and first moments.
_ONES_INDEX = np.stack([np.ones_like(_INDEX), _INDEX])
_ONES_INDEX.setflags(write=False)


def _index(lo: int, hi: int) -> np.ndarray:
    """``[lo, ..., hi - 1]`` as floats."""
    return _INDEX[lo:hi] if hi <= _INDEX.size else np.arange(lo, hi, dtype=float)


def _index_rows(lo: int, hi: int) -> np.ndarray:
    """``[[1, ...], [lo, ..., hi - 1]]`` as a (2, hi - lo) float array."""
    if hi <= _INDEX.size:
        return _ONES_INDEX[:, lo:hi]
    return np.stack([np.ones(hi - lo), np.arange(lo, hi, dtype=float)])


def _colour_gate(roi: np.ndarray, cand: _Candidate, vp: VisionParams, smooth: int = 1
                 ) -> np.ndarray:
    """0/255 mask of the pixels of ``roi`` that may carry card weight.

    The card's region is its blue and yellow pixels grown by 2 px, holes
    filled. Within 2 px of that region's outline a pixel must also be a
    mixture of the card's blue, yellow and the ceiling: its distance from the
    plane through those three colours under ``10 + 3 x`` the noise of the
    card's own yellow (grey levels, divided by the side ``smooth`` of the box
    filter the box went through; the ceiling's texture does not count),
    its blue fraction a within +-0.15 (a card's rim is yellow: the designs
    keep 7 mm of yellow around the ink; a dark pit or bar looks like ink, a
    bright bar or lamp like "negative ink"), its yellow fraction b at least
    -0.15 and a + b at most 1.12. A bar, seam, lamp or dark
    fixture touching the card fails one or the other, so it adds no weight to
    the card and does not bend its outline.
    """
    blue, yellow = _colour_masks(cv2.cvtColor(roi, cv2.COLOR_BGR2HSV), vp, cand.saturation_lo)
    colour = cv2.bitwise_or(blue, yellow)
    near = cv2.dilate(colour, _K5)
    contours, _ = cv2.findContours(near, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    gate = np.zeros_like(near)
    cv2.drawContours(gate, contours, -1, 255, -1)
    refs = cand.ref_bgr
    u, v = refs[:, 0] - refs[:, 2], refs[:, 1] - refs[:, 2]
    normal = np.cross(u, v)
    norm = float(np.linalg.norm(normal))
    if norm < 1e-9:
        return gate
    k = 4.0  # residual grey levels -> mask units
    normal *= k / norm
    # the blue + yellow fraction a + b of the least-squares mixture (pseudo-inverse rows)
    pinv = np.linalg.pinv(np.stack([u, v], axis=1))
    c = refs[:, 2]
    rows = np.array([[*normal, 128.0 - float(normal @ c)]]
                    + [[*(100.0 * p), 128.0 - 100.0 * float(p @ c)]
                       for p in (pinv[0], pinv[1], pinv[0] + pinv[1])], np.float32)
    check = cv2.transform(roi, rows)
    tol = k * (10.0 + 3.0 * cand.card_noise / smooth)  # the box filter divides the noise
    # on the plane of the three colours, with fractions |a| <= 0.15 (no ink at the rim),
    # b >= -0.15 and a + b <= 1.12
    ok = cv2.inRange(check, (max(128.0 - tol, 0.0), 113.0, 113.0, 0.0),
                     (min(128.0 + tol, 255.0), 143.0, 255.0, 240.0))
    # the card's interior (more than 2 px inside its colours) is kept as it is: uneven light
    # moves its colours off the plane, but only its rim can meet something else
    return cv2.bitwise_and(gate, cv2.bitwise_or(ok, cv2.erode(gate, _K9)))


def _measure(frame, cand: _Candidate, params: RobotParams, vp: VisionParams, weights_out=None):
    """Sub-pixel F, B and the half-plane moments of one candidate, at full resolution.

    The pixel moments are mapped to robot-frame metres with eq. (2) and split
    by the bisector of F and B for the feature points of eqs. (6)-(8).
    None if the card's colours cannot be unmixed, a colour has (almost) no weight,
    or F and B coincide.
    """
    f = vp.coarse_factor
    hf, wf = frame.shape[:2]
    xa, ya, wa, ha = cand.box_coarse
    ox, oy = cand.region_origin
    m = vp.box_margin_px
    # full-resolution box of the blob's coarse pixels plus a margin
    bx, by, bw, bh = cand.blob_box
    c0 = max(ox + bx * f - m, 0)
    r0 = max(oy + by * f - m, 0)
    c1 = min(ox + (bx + bw) * f + m, wf)
    r1 = min(oy + (by + bh) * f + m, hf)
    unmix = _unmix_matrix(cand.ref_bgr, vp.ramp)
    if unmix is None:
        return None
    roi = frame[r0:r1, c0:c1]
    if cand.gain_plane is not None:
        roi = _flatten_gain(roi, cand, c0, r0, f)
    else:
        roi = roi.copy()  # contiguous: cv2.transform runs faster on it than on the frame's view
    smooth = max(vp.smooth_px, vp.noisy_smooth_px) if cand.noisy else vp.smooth_px
    if smooth > 1:
        # a linear, symmetric filter moves no centroid but divides the noise
        roi = cv2.blur(roi, (smooth, smooth))
    weights = cv2.transform(roi, unmix)
    # the card's own evidence: only pixels within 2 px of blue or yellow ones (holes filled)
    # carry weight, so a seam, bar or dark fixture touching the card adds nothing to it
    weights = cv2.bitwise_and(weights, weights, mask=_colour_gate(roi, cand, vp, smooth))
    if cand.gate_needed:
        # gate: the blob (dilated by one coarse pixel), at full resolution
        gate_full = cv2.resize(
            cv2.dilate(cand.label_mask, _K3), (wa * f, ha * f), interpolation=cv2.INTER_NEAREST
        )
        gate = np.zeros((r1 - r0, c1 - c0), np.uint8)
        gx, gy = ox + xa * f - c0, oy + ya * f - r0
        sx0, sy0 = max(-gx, 0), max(-gy, 0)
        sx1 = min(wa * f, gate.shape[1] - gx)
        sy1 = min(ha * f, gate.shape[0] - gy)
        gate[gy + sy0 : gy + sy1, gx + sx0 : gx + sx1] = gate_full[sy0:sy1, sx0:sx1]
        weights = cv2.bitwise_and(weights, weights, mask=gate)
    if cand.noisy:
        # soft weights only within 2 px of each colour's 50 % contour: no noise far from edges
        band = cv2.dilate(cv2.threshold(weights, 127, 255, cv2.THRESH_BINARY)[1], _K5)
        weights = cv2.bitwise_and(weights, band)
    # blue, yellow, card (blue + yellow); splitting into given planes is faster than into new ones
    planes = np.empty((3,) + weights.shape[:2], np.uint8)
    wb, wy, wc = cv2.split(weights, [planes[0], planes[1], planes[2]])
    cols = _index_rows(c0, c1)
    rows = _index(r0, r1)
    # zeroth and column moments of blue and yellow from one reduction of the 3 channels
    (bm, ym, _), (bc, yc, _) = (
        cols @ cv2.reduce(weights, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[0]
    ).tolist()
    bm, ym, bc, yc = bm / 255.0, ym / 255.0, bc / 255.0, yc / 255.0
    # row moments of blue and yellow from one reduction of the two stacked planes
    hh, ww = wb.shape
    row_sums = cv2.reduce(planes[:2].reshape(2 * hh, ww), 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
    br, yr = (row_sums.reshape(2, hh) @ rows).tolist()
    br, yr = br / 255.0, yr / 255.0
    if bm < 4.0 or ym < 4.0:
        return None
    fc, fr, bc_px, br_px = bc / bm, br / bm, yc / ym, yr / ym
    dc, dr = bc_px - fc, br_px - fr
    norm = math.hypot(dc, dr)
    if norm < 1e-6:
        return None
    half = _half_plane_mask(
        wb.shape, (0.5 * (fc + bc_px), 0.5 * (fr + br_px)), (dc / norm, dr / norm), lo=(c0, r0)
    )
    # blue and yellow times the half-plane, stacked: one reduction gives both row moments
    prod = np.empty((2 * hh, ww), np.uint8)
    pb = cv2.multiply(wb, half, prod[:hh], 1.0 / 255.0)
    py = cv2.multiply(wy, half, prod[hh:], 1.0 / 255.0)
    row_sums = cv2.reduce(prod, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S)
    bpr, ypr = (row_sums.reshape(2, hh) @ rows).tolist()
    bpm, bpc = (cols @ cv2.reduce(pb, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[0]).tolist()
    ypm, ypc = (cols @ cv2.reduce(py, 0, cv2.REDUCE_SUM, dtype=cv2.CV_32S)[0]).tolist()
    bpm, bpc, bpr = bpm / 255.0, bpc / 255.0, bpr / 255.0
    ypm, ypc, ypr = ypm / 255.0, ypc / 255.0, ypr / 255.0
    if weights_out is not None:
        weights_out.append(((r0, r1, c0, c1), wb, wy))

    s = params.metres_per_pixel
    oc, orow = params.origin_col_px, params.origin_row_px

    # first moments in the robot frame (eq. 2), one row each: blue, yellow, blue u > 0, yellow u > 0
    firsts = np.array(
        [
            [s * (mc - oc * mass), s * (orow * mass - mr)]
            for mass, mc, mr in ((bm, bc, br), (ym, yc, yr), (bpm, bpc, bpr), (ypm, ypc, ypr))
        ]
    )
    sums = HalfPlaneSums(
        blue_mass=bm,
        yellow_mass=ym,
        blue_first=firsts[0],
        yellow_first=firsts[1],
        blue_pos_mass=bpm,
        yellow_pos_mass=ypm,
        blue_pos_first=firsts[2],
        yellow_pos_first=firsts[3],
    )
    # contact with the image border: card weight on the frame's outermost pixels
    touches = bool(
        (r0 == 0 and wc[0].max() > 64)
        or (r1 == hf and wc[-1].max() > 64)
        or (c0 == 0 and wc[:, 0].max() > 64)
        or (c1 == wf and wc[:, -1].max() > 64)
    )
    # outline of the card at full resolution: convex and rectangular when seen whole; under
    # noise, the 50 % contour of the smoothed card weight (no specks on the rim) and its area
    k = vp.outline_smooth_px
    clean_outline = cand.noisy and k > 1
    card = cv2.threshold(cv2.blur(wc, (k, k)) if clean_outline else wc, 127, 255,
                         cv2.THRESH_BINARY)[1]
    if clean_outline:
        # a rim nibbled by what touches the card (specks, a bar's edge) is closed again; a
        # notch wider than 4 px, as an occluder leaves, still shows
        card = cv2.morphologyEx(card, cv2.MORPH_CLOSE, _K5)
    contours, _ = cv2.findContours(card, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    solidity = rect_fill = edge_share = 0.0
    if contours:
        cnt = contours[0] if len(contours) == 1 else max(contours, key=cv2.contourArea)
        half_perimeter = 0.5 * cv2.arcLength(cnt, True)
        hull_pts = cv2.convexHull(cnt)
        hull = cv2.contourArea(hull_pts) + half_perimeter
        rect = cv2.minAreaRect(hull_pts)  # the rectangle of the hull is the same
        (_, (rw, rh), _) = rect
        area = float(cv2.countNonZero(card)) if clean_outline else bm + ym
        solidity = min(area / max(hull, 1.0), 1.0)
        rect_fill = min(area / max((rw + 1.0) * (rh + 1.0), 1.0), 1.0)
        edge_share = _straight_edge_share(cnt, rect, vp.edge_tolerance_px)
    # whole: a convex, rectangular outline, or one whose points lie on four straight edges
    # (what touches the card may nibble its rim by a pixel or two; a notch cannot hide)
    whole = (solidity >= vp.min_solidity and rect_fill >= vp.min_rect_fill) or (
        edge_share >= vp.min_edge_share and solidity >= vp.min_solidity - 0.03)
    return Observation(
        F=sums.blue_first / bm,
        B=sums.yellow_first / ym,
        F_px=np.array([fc, fr]),
        B_px=np.array([bc_px, br_px]),
        n_blue=int(round(bm)),
        n_yellow=int(round(ym)),
        complete=bool(cand.plausible_shape and whole and not touches),
        touches_border=touches,
        box_px=(c0, r0, c1, r1),
        sums=sums,
        area_px=int(round(bm + ym)),
        solidity=solidity,
        rect_fill=rect_fill,
        edge_share=edge_share,
    )


def _straight_edge_share(contour: np.ndarray, rect, tol_px: float) -> float:
    """Share of the contour's points within ``tol_px`` of the sides of ``rect`` (minAreaRect)."""
    (cx, cy), (rw, rh), angle_deg = rect
    pts = contour.reshape(-1, 2).astype(float) - (cx, cy)
    a = math.radians(angle_deg)
    ca, sa = math.cos(a), math.sin(a)
    x = np.abs(pts[:, 0] * ca + pts[:, 1] * sa)
    y = np.abs(-pts[:, 0] * sa + pts[:, 1] * ca)
    d = np.minimum(np.abs(x - 0.5 * rw), np.abs(y - 0.5 * rh))
    return float(np.count_nonzero(d <= tol_px)) / max(len(pts), 1)


def _merge_regions(regions):
    regions = [list(r) for r in regions]
    merged = True
    while merged:
        merged = False
        for i in range(len(regions)):
            for j in range(i + 1, len(regions)):
                a, b = regions[i], regions[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    regions[i] = [
                        min(a[0], b[0]),
                        min(a[1], b[1]),
                        max(a[2], b[2]),
                        max(a[3], b[3]),
                    ]
                    del regions[j]
                    merged = True
                    break
            if merged:
                break
    return [tuple(r) for r in regions]


def _track_regions(prior_boxes, shape, vp: VisionParams):
    h, w = shape
    f = vp.coarse_factor
    m = vp.track_margin_px
    regions = []
    for box in prior_boxes:
        try:
            c0, r0, c1, r1 = (int(round(float(v))) for v in box)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"prior box must be (col0, row0, col1, row1), got {box!r}") from exc
        if not (c0 < c1 and r0 < r1):
            raise ValueError(f"prior box must have col0 < col1 and row0 < row1, got {box!r}")
        c0, r0 = max(c0 - m, 0), max(r0 - m, 0)
        c1, r1 = min(c1 + m, w), min(r1 + m, h)
        # align to the coarse grid so that coarse pixels sample the same columns and rows
        c0, r0 = c0 - c0 % f, r0 - r0 % f
        c1, r1 = min(c1 + (-c1) % f, w), min(r1 + (-r1) % f, h)
        if c1 - c0 >= 2 * f and r1 - r0 >= 2 * f:
            regions.append((c0, r0, c1, r1))
    return _merge_regions(regions)


def observe(
    frame,
    params: RobotParams = _DEFAULT_ROBOT,
    *,
    vision: VisionParams | None = None,
    prior_boxes=None,
) -> list[Observation]:
    """Detect and measure the landmark cards in one camera frame.

    Parameters
    ----------
    frame : numpy.ndarray
        uint8 BGR image of shape ``(params.image_height_px, params.image_width_px, 3)``.
    params : RobotParams, optional
        Camera geometry (eq. 2): image size, robot origin pixel, metres per pixel.
    vision : VisionParams, optional
        Pipeline thresholds; ``VisionParams()`` by default.
    prior_boxes : sequence of (col0, row0, col1, row1), optional
        Boxes of the cards in the previous frame (``Observation.box_px``). Only
        these neighbourhoods (plus ``vision.track_margin_px``) are searched; if a
        card reaches the edge of its search region the whole frame is searched.
        An empty sequence searches the whole frame.

    Returns
    -------
    list of Observation
        One per landmark-like blob, sorted by distance of the landmark origin
        from the robot origin; ``[]`` when there is none.

    Raises
    ------
    ValueError
        If the frame is not a uint8 BGR image of the camera's size, or a prior box
        is malformed.

    References
    ----------
    Shih & Ku (2016), Figure 8, eqs. (2), (6)-(8).
    """
    validate_frame(frame, params)
    vp = vision if vision is not None else _DEFAULT_VISION
    h, w = frame.shape[:2]
    full = (0, 0, w - w % vp.coarse_factor, h - h % vp.coarse_factor)
    cands = None
    if prior_boxes is not None and len(prior_boxes) > 0:
        cands = []
        for region in _track_regions(prior_boxes, (h, w), vp):
            found = _candidates(frame, region, params, vp)
            at_edge = [
                c
                for c in found
                if c.touches_region
                and _touches_inner_edge(c, region, (h, w), vp)
            ]
            if at_edge or not found:
                cands = None
                break
            cands.extend(found)
    if cands is None:
        cands = _candidates(frame, full, params, vp)
    obs = [o for o in (_measure(frame, c, params, vp) for c in cands) if o is not None]
    if len(obs) > 1:
        obs.sort(key=lambda o: float(np.hypot(*o.origin_robot)))
    return obs


def _touches_inner_edge(c: _Candidate, region, shape, vp: VisionParams) -> bool:
    """True if a candidate touches an edge of its search region that is not the frame edge."""
    f = vp.coarse_factor
    x0, y0, x1, y1 = region
    h, w = shape
    xa, ya, wa, ha = c.box_coarse
    wc, hc = (x1 - x0) // f, (y1 - y0) // f
    return bool(
        (xa == 0 and x0 > 0)
        or (ya == 0 and y0 > 0)
        or (xa + wa >= wc and x1 < w - f)
        or (ya + ha >= hc and y1 < h - f)
    )


class Tracker:
    """Carry the cards' boxes from frame to frame (the paper's tracking stage).

    Parameters
    ----------
    params : RobotParams, optional
        Camera geometry.
    vision : VisionParams, optional
        Pipeline thresholds.
    redetect_every : int, optional
        Search the whole frame every this many frames (7: once a second at the
        paper's 7 frames/s) so that cards entering the view are picked up.

    Examples
    --------
    >>> tracker = Tracker()
    >>> # for frame in frames: observations = tracker.update(frame)
    """

    def __init__(
        self,
        params: RobotParams = _DEFAULT_ROBOT,
        vision: VisionParams | None = None,
        redetect_every: int = 7,
    ) -> None:
        if not (isinstance(redetect_every, int) and redetect_every >= 1):
            raise ValueError(f"redetect_every must be an int >= 1, got {redetect_every!r}")
        self.params = params
        self.vision = vision if vision is not None else _DEFAULT_VISION
        self.redetect_every = redetect_every
        self.reset()

    def reset(self) -> None:
        """Forget the tracked boxes."""
        self.boxes: list[tuple[int, int, int, int]] = []
        self.frame_index = 0

    def update(self, frame) -> list[Observation]:
        """Observe one frame, searching near the previous boxes when there are any.

        Parameters
        ----------
        frame : numpy.ndarray
            uint8 BGR camera frame.

        Returns
        -------
        list of Observation
            As :func:`observe`.
        """
        full = not self.boxes or self.frame_index % self.redetect_every == 0
        obs = observe(
            frame, self.params, vision=self.vision, prior_boxes=None if full else self.boxes
        )
        self.boxes = [o.box_px for o in obs]
        self.frame_index += 1
        return obs


def stages(
    frame, params: RobotParams = _DEFAULT_ROBOT, vision: VisionParams | None = None
) -> dict[str, np.ndarray]:
    """The intermediate images of the pipeline, for display (Figure 8).

    Parameters
    ----------
    frame : numpy.ndarray
        uint8 BGR camera frame.
    params : RobotParams, optional
        Camera geometry.
    vision : VisionParams, optional
        Pipeline thresholds.

    Returns
    -------
    dict of str to numpy.ndarray
        In pipeline order: ``"input"`` (BGR), ``"hsv"`` (the coarse HSV image
        shown as BGR of its channels H, S, V), ``"equalised"`` (BGR with V
        equalised inside each card box), ``"blue"`` and ``"yellow"`` (coarse
        colour masks), ``"filtered"`` (coarse blobs: filled external contours),
        ``"blobs"`` (BGR with accepted boxes in green and rejected blobs in red),
        ``"weights_blue"`` and ``"weights_yellow"`` (full-resolution soft weights,
        0-255) and ``"tracking"`` (BGR with F, B, the u-axis and the feature
        points drawn).

    Raises
    ------
    ValueError
        As :func:`validate_frame`.
    """
    validate_frame(frame, params)
    vp = vision if vision is not None else _DEFAULT_VISION
    h, w = frame.shape[:2]
    f = vp.coarse_factor
    full = (0, 0, w - w % f, h - h % f)
    cands, rejected, (_, hsv, blue, yellow, card) = _candidates(
        frame, full, params, vp, keep_rejected=True
    )
    contours, _ = cv2.findContours(card, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(card)
    cv2.drawContours(filled, contours, -1, 255, -1)
    weights = []
    obs = [o for o in (_measure(frame, c, params, vp, weights) for c in cands) if o is not None]
    equalised = frame.copy()
    wb_full = np.zeros((h, w), np.uint8)
    wy_full = np.zeros((h, w), np.uint8)
    for (r0, r1, c0, c1), wb, wy in weights:
        box_hsv = cv2.cvtColor(frame[r0:r1, c0:c1], cv2.COLOR_BGR2HSV)
        box_hsv[:, :, 2] = cv2.equalizeHist(np.ascontiguousarray(box_hsv[:, :, 2]))
        equalised[r0:r1, c0:c1] = cv2.cvtColor(box_hsv, cv2.COLOR_HSV2BGR)
        wb_full[r0:r1, c0:c1] = np.maximum(wb_full[r0:r1, c0:c1], wb)
        wy_full[r0:r1, c0:c1] = np.maximum(wy_full[r0:r1, c0:c1], wy)
    blobs = frame.copy()
    for (x, y, bw, bh), reason in rejected:
        p0, p1 = (x * f, y * f), ((x + bw) * f, (y + bh) * f)
        cv2.rectangle(blobs, p0, p1, (0, 0, 255), 2)
        cv2.putText(blobs, reason, (p0[0], max(p0[1] - 4, 12)), 0, 0.45, (0, 0, 255), 1)
    tracking = frame.copy()
    for o in obs:
        c0, r0, c1, r1 = o.box_px
        colour = (0, 200, 0) if o.complete else (0, 140, 255)
        cv2.rectangle(blobs, (c0, r0), (c1, r1), colour, 2)
        cv2.rectangle(tracking, (c0, r0), (c1, r1), colour, 1)
        fpx, bpx = o.F_px, o.B_px
        cv2.arrowedLine(tracking, _ipt(fpx), _ipt(bpx), (0, 0, 255), 2, cv2.LINE_AA, 0, 0.3)
        cv2.circle(tracking, _ipt(fpx), 4, (255, 0, 0), -1, cv2.LINE_AA)
        cv2.circle(tracking, _ipt(bpx), 4, (0, 255, 255), -1, cv2.LINE_AA)
        fp = feature_points(o)
        pts_px = robot_to_pixel(landmark_to_robot(fp.points, fp.origin, fp.alpha_rad), params)
        for i, p in enumerate(pts_px):
            col = (255, 0, 0) if i % 2 == 0 else (0, 160, 255)
            cv2.circle(tracking, _ipt(p), 6 if i == 0 else 3, col, 2 if i == 0 else -1, cv2.LINE_AA)
    hsv_show = hsv.copy()
    hsv_show[:, :, 0] = (hsv[:, :, 0].astype(np.uint16) * 255 // 180).astype(np.uint8)
    return {
        "input": frame.copy(),
        "hsv": hsv_show,
        "equalised": equalised,
        "blue": blue,
        "yellow": yellow,
        "filtered": filled,
        "blobs": blobs,
        "weights_blue": wb_full,
        "weights_yellow": wy_full,
        "tracking": tracking,
    }


def _ipt(p) -> tuple[int, int]:
    return int(round(float(p[0]))), int(round(float(p[1])))
