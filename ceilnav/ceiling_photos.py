"""A user's own ceiling: read a photo, mark what looks like a card's colours, plot it.

The photo becomes a :class:`ceilnav.ceilings.Ceiling` (``from_photo``) on which
:func:`ceilnav.ceilings.survey` places every card at many poses; ``python -m
ceilnav check-ceiling`` is the command line of it.
"""

from __future__ import annotations

import cv2
import numpy as np

from .ceilings.textures import METRES_PER_PIXEL, Ceiling, card_coloured

__all__ = ["MAX_PHOTO_PIXELS", "card_coloured", "read_photo", "from_photo", "write_check_plot"]


#: Largest photo check-ceiling reads (pixels): a 50-megapixel camera frame.
MAX_PHOTO_PIXELS = 50_000_000


def read_photo(path) -> np.ndarray:
    """A user's ceiling photo as a BGR uint8 array.

    Raises
    ------
    ValueError
        If the file is missing, is not an image OpenCV reads, or is larger than
        :data:`MAX_PHOTO_PIXELS`.
    """
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"photo {str(p)!r} is not a file")
    image = cv2.imread(str(p), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(f"photo {str(p)!r} cannot be read as an image "
                         "(expected a PNG, JPEG or other file OpenCV reads)")
    if image.shape[0] * image.shape[1] > MAX_PHOTO_PIXELS:
        raise ValueError(f"photo {str(p)!r} has {image.shape[1]} x {image.shape[0]} pixels; "
                         f"at most {MAX_PHOTO_PIXELS / 1e6:g} megapixels are read")
    return image


def from_photo(image_bgr: np.ndarray, metres_per_pixel: float, name: str = "photo") -> Ceiling:
    """A user's ceiling photo as a :class:`Ceiling` at the camera's scale.

    The photo is resampled to 1.225 mm/px and mirrored into a 2 x 2 block,
    so that it repeats without a seam; ``coloured`` marks what looks like a
    card's blue or yellow (:func:`card_coloured`), grown by 10 mm.
    """
    if not (isinstance(image_bgr, np.ndarray) and image_bgr.dtype == np.uint8
            and image_bgr.ndim == 3 and image_bgr.shape[2] == 3 and min(image_bgr.shape[:2]) >= 8):
        raise ValueError("the photo must be a uint8 BGR image of at least 8 x 8 pixels")
    if not (np.isfinite(metres_per_pixel) and metres_per_pixel > 0):
        raise ValueError(f"metres_per_pixel must be > 0, got {metres_per_pixel!r}")
    k = metres_per_pixel / METRES_PER_PIXEL
    w, h = int(round(image_bgr.shape[1] * k)), int(round(image_bgr.shape[0] * k))
    if w * h > 16e6 or min(w, h) < 64:
        raise ValueError(f"the photo covers {w * METRES_PER_PIXEL:.2f} x {h * METRES_PER_PIXEL:.2f}"
                         f" m at {metres_per_pixel:g} m/px; expected between 0.08 m and about "
                         "5 m a side (check --metres-per-pixel or --ceiling-height-m)")
    img = cv2.resize(image_bgr, (w, h), interpolation=cv2.INTER_AREA if k < 1 else
                     cv2.INTER_LINEAR)
    top = np.hstack([img, img[:, ::-1]])
    tex = np.ascontiguousarray(np.vstack([top, top[::-1]]))
    grow = 2 * int(round(0.01 / METRES_PER_PIXEL)) + 1
    coloured = cv2.dilate(card_coloured(tex), np.ones((grow, grow), np.uint8))
    tex.setflags(write=False)
    coloured.setflags(write=False)
    return Ceiling(name, tex, METRES_PER_PIXEL, coloured)


def write_check_plot(path, photo_bgr: np.ndarray, title: str) -> None:
    """Write the photo with its card-coloured regions outlined in red and a title line (PNG)."""
    out = photo_bgr.copy()
    mask = card_coloured(photo_bgr)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    big = [c for c in contours if cv2.contourArea(c) >= 4]
    cv2.drawContours(out, big, -1, (0, 0, 255), max(1, out.shape[1] // 400), cv2.LINE_AA)
    scale = max(out.shape[1] / 1000.0, 0.4)
    cv2.putText(out, title, (8, int(24 * scale) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.6 * scale,
                (0, 0, 255), max(1, int(2 * scale)), cv2.LINE_AA)
    if not cv2.imwrite(str(path), out):
        raise ValueError(f"could not write the plot to {str(path)!r}")
