"""Seeded sensor and scene degradations of a clean frame (optics, Bayer, light, noise)."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from ..validate import flag, in_range, non_negative, positive

__all__ = ["Degradation", "REALISTIC_CAMERA", "degrade", "bayer_mosaic"]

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


#: What a good real camera adds to every frame: sensor noise of 3 grey levels on the raw
#: mosaic, a slightly dim exposure (gain 0.9), a mild warm cast and the Bayer mosaic with
#: demosaicing. The bench times the vision on these frames beside noise-free ones.
REALISTIC_CAMERA = Degradation(noise_sigma=3.0, gain=0.9, colour_cast=(0.95, 1.0, 1.06),
                               bayer=True)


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
