"""ArUco markers of the same footprint as the cards, for comparison (``cv2.aruco`` ``DICT_4X4_50``).

The marker of symbol ``SYMBOLS[i]`` is id ``i``, drawn as a
:class:`~ceilnav.landmarks.CardDesign` (:func:`aruco_design`) in black ink on
white paper (:data:`ARUCO_COLOURS`), so the package's camera renders and
degrades it exactly as it does the cards.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..camera import SceneColours
from ..landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign

__all__ = ["ARUCO_DICTIONARY", "ARUCO_COLOURS", "aruco_glyph_mask", "aruco_design",
           "detect_aruco"]

#: The ArUco dictionary used for the comparison: 4x4 bits, 50 ids.
ARUCO_DICTIONARY = cv2.aruco.DICT_4X4_50

#: Printed ArUco colours: black ink on white paper (B, G, R), on the default ceiling.
ARUCO_COLOURS = SceneColours(blue_bgr=(32.0, 32.0, 32.0), yellow_bgr=(236.0, 236.0, 236.0))

_ARUCO_MODULES = 6  # 4 x 4 bits plus a one-module black border
_ARUCO_QUIET = 1  # white quiet zone, modules on each side


def aruco_glyph_mask(symbol: str, height_px: int, width_px: int) -> np.ndarray:
    """Black modules of the ``DICT_4X4_50`` marker with id ``SYMBOLS.index(symbol)``.

    A :class:`ceilnav.landmarks.CardDesign` ``glyph_mask``: True where the
    marker is black, resampled (nearest module) to ``height_px x width_px``.
    """
    if symbol not in SYMBOLS:
        raise ValueError(f"symbol must be one of {SYMBOLS!r}, got {symbol!r}")
    bits = _aruco_bits(SYMBOLS.index(symbol))
    last = _ARUCO_MODULES - 1
    rows = np.minimum((np.arange(height_px) + 0.5) * _ARUCO_MODULES // height_px, last).astype(int)
    cols = np.minimum((np.arange(width_px) + 0.5) * _ARUCO_MODULES // width_px, last).astype(int)
    return bits[np.ix_(rows, cols)]


def _aruco_bits(marker_id: int) -> np.ndarray:
    d = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY)
    img = cv2.aruco.generateImageMarker(d, int(marker_id), _ARUCO_MODULES, borderBits=1)
    return img == 0


def aruco_design(footprint_m: float | None = None) -> CardDesign:
    """A square ArUco card (``DICT_4X4_50``) as a :class:`~ceilnav.landmarks.CardDesign`.

    The marker (6 x 6 modules including its black border) sits in a white
    quiet zone one module wide, 8 x 8 modules in all. Symbol ``SYMBOLS[i]`` is
    marker id ``i``. Render it with :data:`ARUCO_COLOURS` (black "glyph" on a
    white "card").

    Parameters
    ----------
    footprint_m : float, optional
        Side of the square card. Default: the side of a square with the area of
        :data:`~ceilnav.landmarks.DEFAULT_DESIGN` (the same footprint).

    Returns
    -------
    CardDesign
    """
    side = (math.sqrt(DEFAULT_DESIGN.width_m * DEFAULT_DESIGN.height_m)
            if footprint_m is None else float(footprint_m))
    if not (math.isfinite(side) and side > 0):
        raise ValueError(f"footprint_m must be a positive number, got {footprint_m!r}")
    marker = side * _ARUCO_MODULES / (_ARUCO_MODULES + 2 * _ARUCO_QUIET)
    return CardDesign(
        width_m=side, height_m=side, glyph_box_m=(marker, marker), glyph_centre_m=(0.0, 0.0),
        stroke_m=marker / 10, glyph_mask=aruco_glyph_mask,
    )


def _aruco_detector():
    d = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARY)
    return cv2.aruco.ArucoDetector(d, cv2.aruco.DetectorParameters())


def detect_aruco(frame: np.ndarray, detector=None) -> tuple[np.ndarray, np.ndarray]:
    """ArUco markers in a BGR frame: ids (k,) and centres (k, 2) in pixels (c, r).

    Parameters
    ----------
    frame : numpy.ndarray of uint8, shape (rows, cols, 3)
    detector : cv2.aruco.ArucoDetector, optional
        Default: ``DICT_4X4_50`` with OpenCV's default parameters.
    """
    det = _aruco_detector() if detector is None else detector
    grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
    corners, ids, _ = det.detectMarkers(grey)
    if ids is None or len(ids) == 0:
        return np.zeros(0, int), np.zeros((0, 2))
    centres = np.array([np.asarray(c).reshape(4, 2).mean(axis=0) for c in corners])
    return np.asarray(ids).ravel().astype(int), centres
