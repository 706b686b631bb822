"""The landmark detection pipeline of the paper's Figure 8, with OpenCV.

The paper's FPGA pipeline is colour space transformation, histogram
equalisation, colour detection (blue and yellow), filtering, blob analysis and
tracking. Here it runs coarse to fine, on one core: a whole 800 x 480 frame in
about 0.56-0.57 ms on the plain ceiling (2.1x faster than ``cv2.aruco``
marker detection on the same frames) and 1.1 ms on a tile grid (2.0-2.1x); a
tracked frame with the default ``Tracker()`` in 0.32-0.33 ms on the plain
ceiling, where it carries the quiet card (3.6-3.7x), and 0.89-0.90 ms on the
tile grid (2.5-2.7x), where it searches the region around the last box on
every frame, as ``Tracker(carry=False)`` does everywhere (0.43 ms on the plain
ceiling) (see :func:`ceilnav.experiments.bench_vision`, ``python -m ceilnav bench``):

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
   rectangle) outline at full resolution -- or an outline lying on four
   straight edges (``edge_share``) -- and no contact with the image border.
   Wholeness is decided by the card's own evidence: only its blue and yellow
   pixels, and at its rim only mixtures of its yellow and the ceiling, carry
   weight (a T-bar, seam, speck or lamp touching the card adds none), and the
   illumination plane is fitted to its own yellow field.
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
   When the ceiling around the card and the card's own yellow field show
   noise (sensor noise does both; a textured ceiling around a clean card only
   the first, and only the gate below runs for it), the box is box-filtered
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
   whole frame every ``redetect_every`` frames or when a track is lost. With
   ``Tracker(carry=True)`` a card seen whole on a quiet ceiling is carried: the
   next frame skips the coarse
   stage and measures it straight away in the box its motion predicts, with
   its reference colours, while it stays whole, inside the box, of the same
   masses and on its ceiling colour.

Pixel coordinates follow OpenCV: integer (c, r) is the centre of pixel column c,
row r (as :mod:`ceilnav.camera` renders).

References
----------
.. [1] Shih & Ku (2016), section 5.1 and Figure 8; eqs. (2), (6)-(8).
"""

from __future__ import annotations

from .params import Observation, VisionParams, validate_frame
from .pipeline import BlobVerdict, Tracker, blob_verdicts, observe, stages

__all__ = [
    "VisionParams",
    "Observation",
    "observe",
    "stages",
    "BlobVerdict",
    "blob_verdicts",
    "Tracker",
    "validate_frame",
]
