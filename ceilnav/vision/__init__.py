"""The landmark detection pipeline of the paper's Figure 8, with OpenCV.

The paper's FPGA pipeline is colour space transformation, histogram
equalisation, colour detection (blue and yellow), filtering, blob analysis and
tracking. Here it runs coarse to fine, on one core; ``python -m ceilnav bench``
times it beside ``cv2.aruco`` marker detection on the same frames, noise-free
and as a good camera gives them (:data:`ceilnav.camera.REALISTIC_CAMERA`), on a
plain ceiling and a tile grid (see :func:`ceilnav.experiments.bench_vision`).
The expensive stages run only when a frame needs them: the colour gate and
rim model when something touches the card (its ceiling ring varies more than
its own yellow field, or the card does not come out whole without them) -- the
rim model alone, without the gate, when all that varies around the card is a
brighter grey shade of the ceiling (a light T-bar or panel: nothing darker than
0.85 of the ring's grey, nothing saturated, no other blob near; the gate runs
if the card then does not come out whole) -- the noise measures when the noise
would move F or B by more than ``VisionParams.max_noise_shift_px``:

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
   *containing* blue). A blob that fails (or a card that does not come out
   whole) may be a card joined to clutter of a nearby colour -- warm wood, an
   amber lamp, a cyan poster, a blue duct: it is analysed again in the card's
   own hues (its yellow where it meets its blue, +-8 deg) with its blue kept
   inside its yellow field. To be ``complete`` it must also have a plausible card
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
   When the noise of the card's own yellow field would move F or B by more
   than ``max_noise_shift_px`` (a model of the soft weights and the ramp,
   :func:`ceilnav.vision.unmix.noise_shift_px`; a good camera's noise is
   enough), the box is box-filtered before unmixing (``noisy_smooth_px``;
   linear and symmetric, it moves no centroid and divides the noise); only when
   the filtered noise still reaches the ramp are the soft weights also kept
   within 2 px of each colour's 50 % contour and the outline smoothed. A clean
   frame runs neither step; a steep illumination gradient also counts as noise
   here (being symmetric, the filters move no centroid).
   :func:`stages` shows the paper's V equalisation inside each box for comparison.
6. **Centroids and feature moments** -- moments of the soft weights give F and
   B (robot frame, metres, eq. 2) and, with the half-plane of the bisector of F
   and B drawn anti-aliased into the box, the moments that
   :func:`ceilnav.features.feature_points` turns into F1, B1, F2, B2 (eqs. 6-8).
7. **Tracking** -- :class:`Tracker` (or ``observe(frame, prior_boxes=...)``)
   searches only around the boxes of the previous frame and re-detects on the
   whole frame every ``redetect_every`` frames or when a track is lost. With
   ``Tracker(carry=True)`` a card seen whole and alone is carried: the next
   frame skips the coarse stage and measures it straight away in the box its
   motion predicts, with its reference colours (and its colour gate on a
   textured ceiling), while it stays whole, inside the box, of the same masses
   and with nothing new beside it.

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
