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

from .core import CeilingCamera, DegradedCamera, card_whole_in_view
from .degrade import REALISTIC_CAMERA, Degradation, bayer_mosaic, degrade
from .scene import Disc, Rectangle, SceneColours, Stripe

__all__ = [
    "SceneColours",
    "Degradation",
    "REALISTIC_CAMERA",
    "Rectangle",
    "Disc",
    "Stripe",
    "CeilingCamera",
    "DegradedCamera",
    "degrade",
    "bayer_mosaic",
    "card_whole_in_view",
]
