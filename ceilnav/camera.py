"""A synthetic ceiling camera: what the robot's upward camera sees, per eqs. (1)-(2).

The camera looks straight up; eq. (2) maps image pixels to the robot frame and
eq. (1) the robot frame to the world. A ceiling point at robot-frame
``(x_r, y_r)`` appears at pixel ``c = 400 + x_r/s``, ``r = 240 - y_r/s`` with
``s = 1.225 mm/px`` (:func:`ceilnav.frames.robot_to_pixel`). Pixel coordinates
follow OpenCV: integer (c, r) is the centre of pixel column c, row r.

Rendering is cheap by construction: a constant ceiling is copied, and each
card (an antialiased raster cached per card design, symbol and scale) is
warped with linear interpolation into its own neighbourhood only. Optional,
seeded :class:`Degradation` models a real sensor: illumination gain and
gradient, defocus and motion blur, colour cast, sensor noise and the Bayer
mosaic with demosaicing (the paper's camera delivers raw Bayer data that is
converted to RGB, section 5.1).

Measured on a 2-core CI-like machine, one OpenCV thread: a clean frame costs
about 0.4 ms with one card in view and about 0.3 ms per further card in view
(cards out of view cost almost nothing); a fully degraded frame (blur, gain
gradient, cast, Bayer, noise) about 8 ms with exact noise and about 2-3 ms with
``noise_bank=True``.

Scene extras: ``distractors`` (blue or yellow things on the ceiling that are
not landmarks, drawn under the cards) and ``occluders`` (drawn over the cards,
to hide part of a card), both world-frame :class:`Rectangle`, :class:`Disc`
or :class:`Stripe` shapes.

References
----------
.. [1] Shih & Ku (2016), section 2, eqs. (1)-(2); section 5.1.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from .frames import as_pose, robot_to_pixel, robot_to_world, rotation_matrix, world_to_robot
from .landmarks import Landmark
from .robot import RobotParams
from .validate import finite as _finite
from .validate import flag, in_range, non_negative, positive

__all__ = [
    "SceneColours",
    "Degradation",
    "Rectangle",
    "Disc",
    "Stripe",
    "CeilingCamera",
    "DegradedCamera",
    "degrade",
    "bayer_mosaic",
    "card_whole_in_view",
]


def _bgr(name, value) -> tuple[float, float, float]:
    if not (isinstance(value, Sequence) and len(value) == 3):
        raise ValueError(f"{name} must be a (b, g, r) triple in 0..255, got {value!r}")
    out = tuple(_finite(name, v) for v in value)
    if any(v < 0 or v > 255 for v in out):
        raise ValueError(f"{name} must be a (b, g, r) triple in 0..255, got {value!r}")
    return out


def _hue_deg(bgr) -> float:
    px = np.uint8([[bgr]])
    return float(cv2.cvtColor(px, cv2.COLOR_BGR2HSV_FULL)[0, 0, 0]) * 360.0 / 256.0


@dataclass(frozen=True)
class SceneColours:
    """Colours (B, G, R in 0..255) of the printed cards and of the ceiling.

    The defaults look like a real print under room light: a blue of hue
    about 220 deg and a yellow of about 52 deg, neither saturated, on an
    off-white, slightly grey ceiling.

    Parameters
    ----------
    blue_bgr, yellow_bgr, ceiling_bgr : (float, float, float)
        Colours of the glyph, of the card background and of the ceiling.
    """

    blue_bgr: tuple[float, float, float] = (188.0, 92.0, 38.0)
    yellow_bgr: tuple[float, float, float] = (62.0, 206.0, 232.0)
    ceiling_bgr: tuple[float, float, float] = (196.0, 200.0, 203.0)

    def __post_init__(self) -> None:
        for name in ("blue_bgr", "yellow_bgr", "ceiling_bgr"):
            object.__setattr__(self, name, _bgr(f"SceneColours.{name}", getattr(self, name)))

    @property
    def hues_deg(self) -> tuple[float, float]:
        """Hue of the blue and of the yellow, degrees (0-360)."""
        return _hue_deg(self.blue_bgr), _hue_deg(self.yellow_bgr)


#: Upper bounds of the Degradation fields, each the point past which a frame carries
#: no more information (or costs more than a mission can afford), so a larger value
#: is a typing error, not an experiment:
#:  - ``noise_sigma`` 255 grey levels: the whole 8-bit range; beyond it every pixel
#:    is clipped noise.
#:  - ``defocus_sigma_px`` 20 px: four times the glyph's stroke width in the paper's
#:    view; GaussianBlur costs ~0.06 s a frame at 20 px (1.9 s at 100 px, so
#:    ``--blur 1e9`` would hang a mission).
#:  - ``motion_blur_px`` 200 px: more than a card's width in the image (~160 px).
_DEGRADATION_LIMITS = {"noise_sigma": 255.0, "defocus_sigma_px": 20.0, "motion_blur_px": 200.0}
#: Illumination gain and colour-cast gains: at most 10 (at gain 10 every pixel
#: brighter than grey 25 saturates; real rooms give 0.5-1.5).
_MAX_GAIN = 10.0
#: Angles of the gradient and of the motion blur: |angle| <= 1000 rad (periodic;
#: a larger value is a unit mistake, e.g. degrees passed as radians ten times over).
_MAX_ANGLE_RAD = 1000.0


@dataclass(frozen=True)
class Degradation:
    """Seeded sensor and scene degradations applied to a clean frame.

    Applied in this order: optics (defocus, then motion blur), Bayer
    sampling, illumination (gain and gradient) times colour cast, sensor
    noise (on the raw mosaic if ``bayer``), 8-bit quantisation, demosaicing.
    (The illumination field is smooth, so applying it after the blur is the
    same as before it to well under a grey level.)

    Parameters
    ----------
    noise_sigma : float
        Standard deviation of additive Gaussian sensor noise, in 8-bit grey levels.
    gain : float
        Illumination gain (1 = as rendered; real rooms 0.5-1.5).
    gradient : float
        Relative change of illumination across the image, in [0, 2): the gain
        goes linearly from ``gain*(1 - gradient/2)`` to ``gain*(1 + gradient/2)``
        between the image's extreme points along ``gradient_angle_rad``.
    gradient_angle_rad : float
        Direction of increasing illumination in the image, measured from the
        +c (column) axis towards -r (up in the image), i.e. in the robot frame.
    defocus_sigma_px : float
        Gaussian blur sigma, pixels.
    motion_blur_px : float
        Length of a linear motion-blur kernel, pixels (0 = none).
    motion_blur_angle_rad : float
        Direction of the motion blur in the image (same convention as the gradient).
    colour_cast : (float, float, float)
        Per-channel gains (b, g, r), e.g. (0.9, 1.0, 1.1) for warm light.
    bayer : bool
        Sample through an RGGB Bayer mosaic and demosaic with OpenCV.
    noise_bank : bool
        False (default): exact, independent Gaussian noise per frame from
        ``cv2.randn`` seeded by the caller's generator (about 7 ms for a full
        BGR frame, 2.5 ms for a Bayer frame). True: a window of a pre-drawn bank
        of standard normals (fixed seed, memoised), at an offset drawn from the
        caller's generator (about 0.3 ms). Bank noise is white Gaussian within a
        frame, but different frames reuse shifted copies of one field, so do not
        average frames to estimate noise statistics with it.

    Raises
    ------
    ValueError
        For a value outside the ranges above or the bounds of ``_DEGRADATION_LIMITS``
        (noise <= 255, defocus <= 20 px, motion blur <= 200 px, gains in (0, 10],
        |angles| <= 1000 rad), naming the field and its range.
    """

    noise_sigma: float = 0.0
    gain: float = 1.0
    gradient: float = 0.0
    gradient_angle_rad: float = 0.0
    defocus_sigma_px: float = 0.0
    motion_blur_px: float = 0.0
    motion_blur_angle_rad: float = 0.0
    colour_cast: tuple[float, float, float] = (1.0, 1.0, 1.0)
    bayer: bool = False
    noise_bank: bool = False

    def __post_init__(self) -> None:
        for name, high in _DEGRADATION_LIMITS.items():
            object.__setattr__(self, name, non_negative(f"Degradation.{name}", getattr(self, name),
                                                        high))
        object.__setattr__(self, "gain", positive("Degradation.gain", self.gain, _MAX_GAIN))
        object.__setattr__(self, "gradient", in_range("Degradation.gradient", self.gradient,
                                                      0.0, 2.0, high_open=True))
        for name in ("gradient_angle_rad", "motion_blur_angle_rad"):
            object.__setattr__(self, name, in_range(f"Degradation.{name}", getattr(self, name),
                                                    -_MAX_ANGLE_RAD, _MAX_ANGLE_RAD, unit="rad"))
        cc = self.colour_cast
        if not (isinstance(cc, Sequence) and len(cc) == 3):
            raise ValueError(f"Degradation.colour_cast must be (b, g, r) gains, got {cc!r}")
        cc = tuple(positive("Degradation.colour_cast", v, _MAX_GAIN) for v in cc)
        object.__setattr__(self, "colour_cast", cc)
        for name in ("bayer", "noise_bank"):
            flag(f"Degradation.{name}", getattr(self, name))

    @property
    def needs_rng(self) -> bool:
        """True if this degradation draws random numbers (sensor noise)."""
        return self.noise_sigma > 0


# -- scene shapes -------------------------------------------------------------------
def _poly_px(points_world, world_to_px) -> np.ndarray:
    return points_world @ world_to_px[:, :2].T + world_to_px[:, 2]


_SHIFT = 4
_SHAPE_SUPERSAMPLE = 4


def _fill_aa(frame: np.ndarray, points_px: np.ndarray, radius_px, colour_bgr) -> None:
    """Blend an antialiased convex polygon (``radius_px`` None) or disc into ``frame``.

    The shape is rasterised 4x finer in its bounding box and area-averaged, so
    its coverage (and area) is exact to the supersampling, unlike OpenCV's
    LINE_AA fill, which widens edges by about half a pixel.
    """
    rows, cols = frame.shape[:2]
    pts = np.atleast_2d(points_px)
    ext = 0.0 if radius_px is None else radius_px
    x0 = max(math.floor(pts[:, 0].min() - ext) - 1, 0)
    y0 = max(math.floor(pts[:, 1].min() - ext) - 1, 0)
    x1 = min(math.ceil(pts[:, 0].max() + ext) + 2, cols)
    y1 = min(math.ceil(pts[:, 1].max() + ext) + 2, rows)
    if x1 <= x0 or y1 <= y0:
        return
    ss = _SHAPE_SUPERSAMPLE
    mask = np.zeros(((y1 - y0) * ss, (x1 - x0) * ss), np.uint8)
    # pixel-centre coordinates at the fine scale: p_fine = (p + 0.5) * ss - 0.5
    fine = (pts - (x0, y0) + 0.5) * ss - 0.5
    if radius_px is None:
        cv2.fillConvexPoly(mask, np.round(fine * (1 << _SHIFT)).astype(np.int32), 255,
                           cv2.LINE_8, _SHIFT)
    else:
        cv2.circle(mask, tuple(int(v) for v in np.round(fine[0] * (1 << _SHIFT))),
                   int(round(radius_px * ss * (1 << _SHIFT))), 255, -1, cv2.LINE_8, _SHIFT)
    cover = cv2.resize(mask, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
    alpha = cover.astype(np.float32)[..., None] * np.float32(1.0 / 255.0)
    roi = frame[y0:y1, x0:x1]
    out = roi * (1.0 - alpha) + alpha * np.asarray(colour_bgr, np.float32)
    roi[:] = np.clip(np.rint(out), 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class Rectangle:
    """A filled rectangle on the ceiling (world frame), e.g. a blue poster or a lamp.

    Parameters
    ----------
    x_m, y_m : float
        World position of the centre.
    width_m, height_m : float
        Side lengths along the rectangle's own x and y axes.
    angle_rad : float
        World angle of the rectangle's x axis.
    colour_bgr : (float, float, float)
        Colour (B, G, R, 0..255).
    """

    x_m: float
    y_m: float
    width_m: float
    height_m: float
    angle_rad: float = 0.0
    colour_bgr: tuple[float, float, float] = (188.0, 92.0, 38.0)

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "angle_rad"):
            object.__setattr__(self, name, _finite(f"Rectangle.{name}", getattr(self, name)))
        for name in ("width_m", "height_m"):
            v = _finite(f"Rectangle.{name}", getattr(self, name))
            if v <= 0:
                raise ValueError(f"Rectangle.{name} must be > 0, got {v!r}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "colour_bgr", _bgr("Rectangle.colour_bgr", self.colour_bgr))

    def corners_world(self) -> np.ndarray:
        """World corners, (4, 2)."""
        w, h = self.width_m / 2, self.height_m / 2
        local = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        return robot_to_world(local, (self.x_m, self.y_m, self.angle_rad))

    def draw(self, frame: np.ndarray, world_to_px: np.ndarray, px_per_m: float) -> None:
        """Draw onto ``frame`` (uint8 BGR) with the world->pixel affine ``world_to_px``."""
        _fill_aa(frame, _poly_px(self.corners_world(), world_to_px), None, self.colour_bgr)


@dataclass(frozen=True)
class Disc:
    """A filled disc on the ceiling (world frame), e.g. a round yellow lamp."""

    x_m: float
    y_m: float
    radius_m: float
    colour_bgr: tuple[float, float, float] = (62.0, 206.0, 232.0)

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m"):
            object.__setattr__(self, name, _finite(f"Disc.{name}", getattr(self, name)))
        r = _finite("Disc.radius_m", self.radius_m)
        if r <= 0:
            raise ValueError(f"Disc.radius_m must be > 0, got {r!r}")
        object.__setattr__(self, "radius_m", r)
        object.__setattr__(self, "colour_bgr", _bgr("Disc.colour_bgr", self.colour_bgr))

    def draw(self, frame: np.ndarray, world_to_px: np.ndarray, px_per_m: float) -> None:
        """Draw onto ``frame`` (uint8 BGR) with the world->pixel affine ``world_to_px``."""
        c = _poly_px(np.array([[self.x_m, self.y_m]]), world_to_px)[0]
        _fill_aa(frame, c, self.radius_m * px_per_m, self.colour_bgr)


@dataclass(frozen=True)
class Stripe:
    """A straight stripe of given width between two world points (a cable, a beam edge)."""

    x0_m: float
    y0_m: float
    x1_m: float
    y1_m: float
    width_m: float
    colour_bgr: tuple[float, float, float] = (188.0, 92.0, 38.0)

    def __post_init__(self) -> None:
        for name in ("x0_m", "y0_m", "x1_m", "y1_m"):
            object.__setattr__(self, name, _finite(f"Stripe.{name}", getattr(self, name)))
        w = _finite("Stripe.width_m", self.width_m)
        if w <= 0:
            raise ValueError(f"Stripe.width_m must be > 0, got {w!r}")
        if self.x0_m == self.x1_m and self.y0_m == self.y1_m:
            raise ValueError(
                f"Stripe end points must differ, got ({self.x0_m}, {self.y0_m}) twice"
            )
        object.__setattr__(self, "width_m", w)
        object.__setattr__(self, "colour_bgr", _bgr("Stripe.colour_bgr", self.colour_bgr))

    def corners_world(self) -> np.ndarray:
        """World corners of the stripe's rectangle, (4, 2)."""
        p0 = np.array([self.x0_m, self.y0_m])
        p1 = np.array([self.x1_m, self.y1_m])
        d = (p1 - p0) / np.linalg.norm(p1 - p0)
        n = np.array([-d[1], d[0]]) * self.width_m / 2
        return np.array([p0 - n, p1 - n, p1 + n, p0 + n])

    def draw(self, frame: np.ndarray, world_to_px: np.ndarray, px_per_m: float) -> None:
        """Draw onto ``frame`` (uint8 BGR) with the world->pixel affine ``world_to_px``."""
        _fill_aa(frame, _poly_px(self.corners_world(), world_to_px), None, self.colour_bgr)


_SHAPES = (Rectangle, Disc, Stripe)


# -- the camera ---------------------------------------------------------------------
class CeilingCamera:
    """The robot's upward-looking camera over a ceiling with landmark cards.

    Parameters
    ----------
    landmarks : iterable of Landmark
        Cards on the ceiling.
    params : RobotParams
        Image size, robot-origin pixel and the nominal scale (1.225 mm/px).
    colours : SceneColours
        Printed card colours and the ceiling colour.
    distractors : iterable of Rectangle, Disc or Stripe
        Coloured things on the ceiling drawn *under* the cards.
    occluders : iterable of Rectangle, Disc or Stripe
        Things drawn *over* the cards (to hide part of a card).
    true_metres_per_pixel : float, optional
        The scale the image is actually formed at; defaults to
        ``params.metres_per_pixel``. A ceiling higher than assumed gives a
        larger value (e.g. +10 %) than the one the vision uses.
    supersample : int
        Supersampling factor of the cached card rasters (antialiasing).
    ceiling_image : str, path or numpy.ndarray, optional
        A ceiling texture under everything: an image file (read with
        ``cv2.imread``) or a uint8 BGR array, e.g. from :mod:`ceilnav.ceilings`.
        It is fixed to the world (pixel (0, 0) at the world origin, columns
        along +x, rows along -y) and repeats in both directions. It is
        resampled once to the camera's true scale; each frame is one
        ``cv2.warpAffine`` of it (about 2 ms), and the cards are then
        composited over it.
    ceiling_metres_per_pixel : float, optional
        Size on the ceiling of one pixel of ``ceiling_image`` (required with it).

    Raises
    ------
    ValueError
        For a landmark or shape of the wrong type, a bad number, or a ceiling
        image that cannot be read.
    """

    def __init__(
        self,
        landmarks: Iterable[Landmark],
        params: RobotParams | None = None,
        colours: SceneColours | None = None,
        distractors: Iterable = (),
        occluders: Iterable = (),
        true_metres_per_pixel: float | None = None,
        supersample: int = 4,
        ceiling_image=None,
        ceiling_metres_per_pixel: float | None = None,
    ) -> None:
        self.params = params if params is not None else RobotParams()
        if not isinstance(self.params, RobotParams):
            raise ValueError(f"params must be a RobotParams, got {self.params!r}")
        self.colours = colours if colours is not None else SceneColours()
        if not isinstance(self.colours, SceneColours):
            raise ValueError(f"colours must be a SceneColours, got {self.colours!r}")
        if landmarks is None:
            raise ValueError("landmarks must be an iterable of Landmark (may be empty), got None")
        self.landmarks = tuple(landmarks)
        for lm in self.landmarks:
            if not isinstance(lm, Landmark):
                raise ValueError(f"landmarks must contain Landmark objects, got {lm!r}")
        for name, value in (("distractors", distractors), ("occluders", occluders)):
            if value is None or isinstance(value, (str, bytes)):
                raise ValueError(f"{name} must be an iterable of shapes (may be empty), got "
                                 f"{value!r}")
        self.distractors = tuple(distractors)
        self.occluders = tuple(occluders)
        for shape in self.distractors + self.occluders:
            if not isinstance(shape, _SHAPES):
                raise ValueError(
                    f"distractors/occluders must be Rectangle, Disc or Stripe, got {shape!r}"
                )
        s = self.params.metres_per_pixel if true_metres_per_pixel is None else true_metres_per_pixel
        s = _finite("true_metres_per_pixel", s)
        if s <= 0:
            raise ValueError(f"true_metres_per_pixel must be > 0, got {s!r}")
        self.true_metres_per_pixel = s
        self._image_params = dataclasses.replace(self.params, metres_per_pixel=s)
        try:
            ss = int(supersample)
        except (TypeError, ValueError, OverflowError):
            ss = 0
        if ss < 1 or ss != supersample:
            raise ValueError(f"supersample must be an integer >= 1, got {supersample!r}")
        self.supersample = ss
        rows, cols = self.params.image_shape
        self._base = np.empty((rows, cols, 3), np.uint8)
        self._base[:] = np.round(self.colours.ceiling_bgr).astype(np.uint8)
        self._textures: dict = {}
        self._ceiling = _ceiling_texture(ceiling_image, ceiling_metres_per_pixel, s)
        self._card_poses = [lm.card_pose_world for lm in self.landmarks]
        self._card_centres = np.array([cp[:2] for cp in self._card_poses]).reshape(-1, 2)
        # a card can touch the image only if its centre is within this of the robot
        oc, orow = self.params.origin_col_px, self.params.origin_row_px
        half_view = s * max(
            math.hypot(c - oc, r - orow) for c in (-0.5, cols - 0.5) for r in (-0.5, rows - 0.5)
        )
        self._reach_m = np.array(
            [half_view + 0.5 * lm.design.diagonal_m + 4 * s for lm in self.landmarks]
        )

    # -- geometry ------------------------------------------------------------------
    def world_to_pixel_affine(self, pose_world) -> np.ndarray:
        """2x3 affine mapping world points (metres) to pixels (c, r), eqs. (1)-(2).

        Built from :func:`ceilnav.frames.world_to_robot` and
        :func:`ceilnav.frames.robot_to_pixel` (at the true image scale,
        ``true_metres_per_pixel``) applied to three points, so the camera
        follows the frames module exactly.

        References
        ----------
        Shih & Ku (2016), eqs. (1) and (2).
        """
        pose = as_pose(pose_world)
        basis = pose[:2] + np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
        px = robot_to_pixel(world_to_robot(basis, pose), self._image_params)
        a = np.stack([px[1] - px[0], px[2] - px[0]], axis=1)
        t = px[0] - a @ pose[:2]
        return np.hstack([a, t[:, None]])

    def landmarks_in_view(self, pose_world, margin_px: float = 0.0) -> list[Landmark]:
        """Landmarks whose whole card lies in the image, ``margin_px`` from its border.

        :func:`card_whole_in_view` at the camera's true image scale.
        """
        pose = as_pose(pose_world)
        return [lm for lm in self.landmarks
                if card_whole_in_view(lm, pose, self._image_params, margin_px)]

    def _texture(self, lm: Landmark):
        """Cached card rasters at the true image scale: (over ceiling, premultiplied, 1 - alpha).

        All three are uint8 BGR; the first is the card composited on the
        ceiling colour (the fast path for a card on bare ceiling), the other two
        composite it over anything: ``out = under * (1 - alpha) + premultiplied``.
        """
        key = (lm.design, lm.symbol)
        tex = self._textures.get(key)
        if tex is None:
            k = 1.0 / self.true_metres_per_pixel
            card, blue = lm.design.render_coverage(lm.symbol, k, self.supersample, pad_px=2)
            yellow = card - blue
            col = self.colours
            premult = np.empty(card.shape + (3,), np.float32)
            for ch in range(3):
                premult[..., ch] = yellow * col.yellow_bgr[ch] + blue * col.blue_bgr[ch]
            inv_alpha = (1.0 - card)[..., None]
            over = premult + inv_alpha * np.asarray(col.ceiling_bgr, np.float32)

            def u8(a):
                return np.clip(np.rint(a), 0, 255).astype(np.uint8)

            tex = (u8(over), u8(premult), u8(np.repeat(inv_alpha * 255.0, 3, axis=2)))
            self._textures[key] = tex
        return tex

    # -- rendering -----------------------------------------------------------------
    def render(self, pose_world) -> np.ndarray:
        """Clean frame: ceiling, distractors, cards, occluders (uint8 BGR, (rows, cols, 3))."""
        m = self.world_to_pixel_affine(pose_world)
        frame = self._base.copy() if self._ceiling is None else self._warp_ceiling(m)
        rows, cols = self.params.image_shape
        k = 1.0 / self.true_metres_per_pixel
        for shape in self.distractors:
            shape.draw(frame, m, k)
        # Cards are drawn in order; a card whose box meets nothing drawn before
        # is warped in one pass with the ceiling as border (bare-ceiling fast path).
        drawn = [_shape_box_px(shape, m, k) for shape in self.distractors]
        ceiling = tuple(float(v) for v in self._base[0, 0])
        pose = np.asarray(pose_world, dtype=float)
        near = np.nonzero(
            np.hypot(*(self._card_centres - pose[:2]).T) <= self._reach_m
        )[0] if self.landmarks else ()
        for i in near:
            lm, card_pose = self.landmarks[i], self._card_poses[i]
            card_to_px = _compose(m, _pose_affine(card_pose))
            corners = lm.design.corners_card() @ card_to_px[:, :2].T + card_to_px[:, 2]
            x0 = max(math.floor(corners[:, 0].min()) - 2, 0)
            y0 = max(math.floor(corners[:, 1].min()) - 2, 0)
            x1 = min(math.ceil(corners[:, 0].max()) + 3, cols)
            y1 = min(math.ceil(corners[:, 1].max()) + 3, rows)
            if x1 <= x0 or y1 <= y0:
                continue
            box = (x0, y0, x1, y1)
            over, premult, inv_alpha = self._texture(lm)
            th, tw = over.shape[:2]
            # texture pixel centre (j, i) -> card frame metres -> pixel
            tex_to_card = np.array(
                [[1.0 / k, 0.0, (0.5 - tw / 2) / k], [0.0, -1.0 / k, (th / 2 - 0.5) / k]]
            )
            full = _compose(card_to_px, tex_to_card)
            full[:, 2] -= (x0, y0)
            size = (x1 - x0, y1 - y0)
            roi = frame[y0:y1, x0:x1]
            if self._ceiling is None and not any(_boxes_meet(box, other) for other in drawn):
                cv2.warpAffine(
                    over, full, size, dst=roi, flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=ceiling,
                )
            else:
                p = cv2.warpAffine(
                    premult, full, size, flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=(0, 0, 0),
                )
                ia = cv2.warpAffine(
                    inv_alpha, full, size, flags=cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=(255, 255, 255),
                )
                roi[:] = cv2.add(cv2.multiply(roi, ia, scale=1.0 / 255.0), p)
            drawn.append(box)
        for shape in self.occluders:
            shape.draw(frame, m, k)
        return frame

    def _warp_ceiling(self, world_to_px: np.ndarray) -> np.ndarray:
        """The ceiling texture seen through ``world_to_px`` (repeating, linear interpolation)."""
        tex = self._ceiling
        th, tw = tex.shape[:2]
        s = self.true_metres_per_pixel
        # texture pixel (j, i) sits at world (j s, -i s)
        tex_to_px = _compose(world_to_px, np.array([[s, 0.0, 0.0], [0.0, -s, 0.0]]))
        px_to_tex = cv2.invertAffineTransform(tex_to_px)
        # the texture repeats: bring the image origin's source point into the first period
        px_to_tex[0, 2] %= tw
        px_to_tex[1, 2] %= th
        rows, cols = self.params.image_shape
        return cv2.warpAffine(tex, px_to_tex, (cols, rows),
                              flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_WRAP)

    def capture(self, pose_world, degradation: Degradation | None = None, rng=None) -> np.ndarray:
        """The camera frame seen from ``pose_world``: uint8 BGR of shape (480, 800, 3).

        Parameters
        ----------
        pose_world : array_like, shape (3,)
            Robot pose (x_m, y_m, theta_rad) in the world frame.
        degradation : Degradation, optional
            Sensor and lighting effects; a clean frame if None.
        rng : numpy.random.Generator, optional
            Required when the degradation draws noise; the frame is then a
            deterministic function of the generator's state.

        Returns
        -------
        numpy.ndarray of uint8, shape (rows, cols, 3)

        Raises
        ------
        ValueError
            For a bad pose, a degradation of the wrong type, or noise without ``rng``.

        References
        ----------
        Shih & Ku (2016), eqs. (1)-(2): a ceiling point at robot-frame (x_r, y_r)
        is imaged at c = 400 + x_r/s, r = 240 - y_r/s.
        """
        frame = self.render(pose_world)
        if degradation is None:
            return frame
        if not isinstance(degradation, Degradation):
            raise ValueError(f"degradation must be a Degradation or None, got {degradation!r}")
        return degrade(frame, degradation, rng)


class DegradedCamera:
    """A camera whose every frame carries the same kind of degradation, freshly drawn.

    Wraps anything with ``capture(pose_world, degradation, rng)`` (a
    :class:`CeilingCamera`) as a camera with ``capture(pose_world)``, the
    interface a simulator uses, so that a mission can fly under a noisy,
    badly lit or blurred ceiling. Each frame draws new noise from ``rng``.

    Parameters
    ----------
    camera : CeilingCamera
        The scene.
    degradation : Degradation
        What every frame suffers.
    rng : numpy.random.Generator
        Draws the noise, frame after frame.

    Raises
    ------
    ValueError
        For a degradation of the wrong type or a missing generator.
    """

    def __init__(self, camera, degradation: Degradation, rng: np.random.Generator) -> None:
        if not callable(getattr(camera, "capture", None)):
            raise ValueError(f"camera must have a capture method, got {camera!r}")
        if not isinstance(degradation, Degradation):
            raise ValueError(f"degradation must be a Degradation, got {degradation!r}")
        if not isinstance(rng, np.random.Generator):
            raise ValueError(f"rng must be a numpy.random.Generator, got {rng!r}")
        self.camera = camera
        self.degradation = degradation
        self.rng = rng

    def capture(self, pose_world) -> np.ndarray:
        """The degraded frame seen from ``pose_world`` (see :meth:`CeilingCamera.capture`)."""
        return self.camera.capture(pose_world, self.degradation, rng=self.rng)


def _ceiling_texture(image, metres_per_pixel, camera_metres_per_pixel: float):
    """The ceiling image resampled to the camera's scale (uint8 BGR), or None without one."""
    if image is None:
        if metres_per_pixel is not None:
            raise ValueError("ceiling_metres_per_pixel needs a ceiling_image")
        return None
    if metres_per_pixel is None:
        raise ValueError("ceiling_image needs ceiling_metres_per_pixel (metres on the ceiling "
                         "per pixel of the image)")
    mpp = positive("ceiling_metres_per_pixel", metres_per_pixel, 1.0)
    if isinstance(image, np.ndarray):
        img = image
    else:
        img = cv2.imread(str(image), cv2.IMREAD_COLOR)
        if img is None:
            raise ValueError(f"ceiling_image {str(image)!r} cannot be read as an image "
                             "(expected a PNG, JPEG or other file OpenCV reads)")
    if not (img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and min(img.shape[:2])
            >= 8):
        raise ValueError(f"ceiling_image must be a uint8 BGR image of at least 8 x 8 pixels, "
                         f"got dtype {img.dtype} and shape {img.shape}")
    k = mpp / camera_metres_per_pixel
    size = (max(int(round(img.shape[1] * k)), 8), max(int(round(img.shape[0] * k)), 8))
    if size[0] * size[1] > 64e6:
        raise ValueError(f"ceiling_image would be {size[0]} x {size[1]} pixels at the camera's "
                         "scale; expected at most 64 megapixels (check ceiling_metres_per_pixel)")
    interp = cv2.INTER_AREA if k < 1 else cv2.INTER_LINEAR
    return np.ascontiguousarray(cv2.resize(img, size, interpolation=interp))


def _pose_affine(pose) -> np.ndarray:
    """2x3 affine of a planar pose (x, y, angle): child-frame points to parent frame."""
    x, y, a = pose
    return np.hstack([rotation_matrix(a), np.array([[x], [y]])])


def _boxes_meet(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _shape_box_px(shape, world_to_px: np.ndarray, px_per_m: float):
    """Pixel bounding box (x0, y0, x1, y1) of a scene shape, with a 2 px margin."""
    if isinstance(shape, Disc):
        c = _poly_px(np.array([[shape.x_m, shape.y_m]]), world_to_px)[0]
        r = shape.radius_m * px_per_m
        pts = np.array([c - r, c + r])
    else:
        pts = _poly_px(shape.corners_world(), world_to_px)
    lo = np.floor(pts.min(axis=0)) - 2
    hi = np.ceil(pts.max(axis=0)) + 3
    return (lo[0], lo[1], hi[0], hi[1])


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Compose 2x3 affines: (a o b)(p) = a(b(p))."""
    out = np.empty((2, 3))
    out[:, :2] = a[:, :2] @ b[:, :2]
    out[:, 2] = a[:, :2] @ b[:, 2] + a[:, 2]
    return out


def _image_ramp(shape, angle_rad: float) -> np.ndarray:
    """Linear ramp over an image from -1 to +1 along ``angle_rad`` (robot-frame sense)."""
    rows, cols = shape
    dc, dr = math.cos(angle_rad), -math.sin(angle_rad)  # image rows grow downwards
    c = (np.arange(cols, dtype=np.float32) - (cols - 1) / 2) * dc
    r = (np.arange(rows, dtype=np.float32) - (rows - 1) / 2) * dr
    extent = abs(dc) * (cols - 1) / 2 + abs(dr) * (rows - 1) / 2
    return (r[:, None] + c[None, :]) / np.float32(max(extent, 1e-9))


def _motion_kernel(length_px: float, angle_rad: float) -> np.ndarray:
    """Normalised line kernel of the given length (antialiased) and image direction."""
    half = int(math.ceil(length_px / 2)) + 1
    size = 2 * half + 1
    k = np.zeros((size, size), np.float32)
    n = max(int(math.ceil(length_px * 4)), 2)
    t = np.linspace(-length_px / 2, length_px / 2, n)
    xs = half + t * math.cos(angle_rad)
    ys = half - t * math.sin(angle_rad)
    for x, y in zip(xs, ys, strict=True):  # bilinear splat of the line samples
        x0, y0 = int(math.floor(x)), int(math.floor(y))
        fx, fy = x - x0, y - y0
        k[y0, x0] += (1 - fx) * (1 - fy)
        k[y0, x0 + 1] += fx * (1 - fy)
        k[y0 + 1, x0] += (1 - fx) * fy
        k[y0 + 1, x0 + 1] += fx * fy
    return k / k.sum()


_NOISE_BANK_SEED = 20160908  # the paper's publication date
_NOISE_BANK_SLACK = 1 << 16


@functools.lru_cache(maxsize=4)
def _noise_bank(n: int) -> np.ndarray:
    """Memoised bank of ``n + 65536`` standard normals (float32) from a fixed seed."""
    bank = np.random.default_rng(_NOISE_BANK_SEED).standard_normal(
        n + _NOISE_BANK_SLACK, dtype=np.float32
    )
    bank.setflags(write=False)
    return bank


@functools.lru_cache(maxsize=16)
def _gain_map(shape, gain, gradient, angle_rad, cast, bayer):
    """Per-pixel gain (illumination x colour cast), float32 of ``shape``; None if all 1.

    For a Bayer mosaic (2-D ``shape``) each site gets its own channel's cast.
    Memoised: the map depends on the parameters only.
    """
    if gradient == 0 and gain == 1.0 and cast == (1.0, 1.0, 1.0):
        return None
    rows, cols = shape[:2]
    if gradient > 0:
        field = np.float32(gain) * (1 + np.float32(gradient / 2) * _image_ramp(
            (rows, cols), angle_rad))
    else:
        field = np.full((rows, cols), np.float32(gain), np.float32)
    b, g, r = (np.float32(c) for c in cast)
    if bayer:  # RGGB: R at (0, 0), G at (0, 1) and (1, 0), B at (1, 1)
        field[0::2, 0::2] *= r
        field[0::2, 1::2] *= g
        field[1::2, 0::2] *= g
        field[1::2, 1::2] *= b
        out = field
    else:
        out = field[..., None] * np.array([b, g, r], np.float32)
    out.setflags(write=False)
    return out


def bayer_mosaic(frame_bgr: np.ndarray) -> np.ndarray:
    """Sample a BGR image through an RGGB Bayer mosaic (R at row 0, column 0).

    OpenCV names this layout ``Bayer BG``: demosaic with ``cv2.COLOR_BayerBG2BGR``.
    """
    raw = np.empty(frame_bgr.shape[:2], frame_bgr.dtype)
    raw[0::2, 0::2] = frame_bgr[0::2, 0::2, 2]
    raw[0::2, 1::2] = frame_bgr[0::2, 1::2, 1]
    raw[1::2, 0::2] = frame_bgr[1::2, 0::2, 1]
    raw[1::2, 1::2] = frame_bgr[1::2, 1::2, 0]
    return raw


def degrade(frame: np.ndarray, degradation: Degradation, rng=None) -> np.ndarray:
    """Apply a :class:`Degradation` to a clean uint8 BGR frame (order: see its docstring).

    The gain map (illumination x colour cast) depends only on the
    degradation's parameters and is memoised, so a sequence of frames with one
    degradation pays for it once.

    Parameters
    ----------
    frame : numpy.ndarray of uint8, shape (rows, cols, 3)
        A clean frame (e.g. :meth:`CeilingCamera.render`); not modified.
    degradation : Degradation
    rng : numpy.random.Generator, optional
        Needed when ``degradation.noise_sigma > 0``. One integer is drawn from
        it to seed OpenCV's Gaussian generator, so the result is a
        deterministic function of the generator's state.

    Returns
    -------
    numpy.ndarray of uint8, same shape

    Raises
    ------
    ValueError
        For a frame that is not uint8 (rows, cols, 3) with even sides when
        ``bayer``, or for noise without a ``numpy.random.Generator``.
    """
    if not isinstance(degradation, Degradation):
        raise ValueError(f"degradation must be a Degradation, got {degradation!r}")
    if not (isinstance(frame, np.ndarray) and frame.dtype == np.uint8 and frame.ndim == 3
            and frame.shape[2] == 3):
        raise ValueError("frame must be a uint8 BGR array of shape (rows, cols, 3)")
    if degradation.needs_rng and not isinstance(rng, np.random.Generator):
        raise ValueError(
            f"rng must be a numpy.random.Generator when noise_sigma > 0, got {rng!r}"
        )
    d = degradation
    rows, cols = frame.shape[:2]
    if d.bayer and (rows % 2 or cols % 2):
        raise ValueError(f"bayer needs even image sides, got {(rows, cols)}")
    img = frame
    # optics first: the illumination field is smooth, so blurring before or after
    # multiplying by it gives the same image to well under a grey level
    if d.defocus_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), d.defocus_sigma_px)
    if d.motion_blur_px > 0:
        img = cv2.filter2D(
            img, -1, _motion_kernel(d.motion_blur_px, d.motion_blur_angle_rad),
            borderType=cv2.BORDER_REFLECT,
        )
    if d.bayer:
        img = bayer_mosaic(img)
    x = img.astype(np.float32)
    gain_map = _gain_map(img.shape, d.gain, d.gradient, d.gradient_angle_rad,
                         d.colour_cast, d.bayer)
    if gain_map is not None:
        cv2.multiply(x, gain_map, dst=x)
    if d.noise_sigma > 0:
        if d.noise_bank:
            bank = _noise_bank(x.size)
            offset = int(rng.integers(0, bank.size - x.size + 1))
            noise = bank[offset : offset + x.size].reshape(x.shape)
            cv2.scaleAdd(noise, d.noise_sigma, x, dst=x)
        else:
            # a 2-D view: cv2.randn's scalar sigma would reach only channel 0 of a
            # 3-channel Mat
            noise = np.empty((x.shape[0], x.size // x.shape[0]), np.float32)
            cv2.setRNGSeed(int(rng.integers(0, 2**31 - 1)))
            cv2.randn(noise, 0.0, d.noise_sigma)
            x += noise.reshape(x.shape)
    np.clip(x, 0.0, 255.0, out=x)
    x += 0.5
    out = x.astype(np.uint8)
    if d.bayer:
        out = cv2.cvtColor(out, cv2.COLOR_BayerBG2BGR)
    return out


def card_whole_in_view(landmark: Landmark, poses_world, params: RobotParams | None = None,
                       margin_px: float = 0.0) -> np.ndarray:
    """Whether the whole card of ``landmark`` is inside the image, for each robot pose.

    The card's corners go through eqs. (1)-(2) (world -> robot -> pixel) and
    must lie inside the image (pixel centres from -0.5 to size - 0.5), in numpy
    and for many poses. The package's one definition of "whole in view":
    :meth:`CeilingCamera.landmarks_in_view` and :mod:`ceilnav.openloop` call it.

    Parameters
    ----------
    landmark : Landmark
    poses_world : array_like, shape (3,) or (n, 3)
    params : RobotParams, optional
    margin_px : float
        Required distance of the corners from the image border.

    Returns
    -------
    numpy.ndarray of bool, shape (n,) (or a bool for one pose)

    References
    ----------
    Shih & Ku (2016), eqs. (1) and (2).
    """
    p = params if params is not None else RobotParams()
    if not isinstance(p, RobotParams):
        raise ValueError(f"params must be a RobotParams, got {params!r}")
    if not isinstance(landmark, Landmark):
        raise ValueError(f"landmark must be a Landmark, got {landmark!r}")
    poses = np.asarray(poses_world, dtype=float)
    single = poses.ndim == 1
    poses = poses.reshape(-1, 3)
    if not np.all(np.isfinite(poses)):
        raise ValueError("poses_world must be finite (x, y, theta) rows")
    corners = np.asarray(landmark.corners_world(), dtype=float)
    rows, cols = p.image_shape
    # eq. (1) inverted for every pose at once, then eq. (2)
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    dx = corners[None, :, 0] - poses[:, None, 0]
    dy = corners[None, :, 1] - poses[:, None, 1]
    p_robot = np.stack([c * dx + s * dy, -s * dx + c * dy], axis=-1)
    px = robot_to_pixel(p_robot.reshape(-1, 2), p).reshape(-1, corners.shape[0], 2)
    out = (
        (px[..., 0].min(axis=1) >= margin_px - 0.5)
        & (px[..., 1].min(axis=1) >= margin_px - 0.5)
        & (px[..., 0].max(axis=1) <= cols - 0.5 - margin_px)
        & (px[..., 1].max(axis=1) <= rows - 0.5 - margin_px)
    )
    return bool(out[0]) if single else out
