"""Scene colours and the shapes drawn on the ceiling (world frame)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from ..frames import robot_to_world
from ..validate import finite as _finite

__all__ = ["SceneColours", "Rectangle", "Disc", "Stripe"]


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
