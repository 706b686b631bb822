"""Coarse stage (Figure 8): colour detection, filtering and blob analysis on a 1/4-scale image."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..robot import RobotParams
from .params import VisionParams
from .unmix import noise_shift_px, unmix_matrix, weight_noise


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
    noisy: bool  # sensor noise that would move F or B: box-filter the box before unmixing
    leaky: bool  # noise that passes the ramp even after the box filter: edge band, smooth outline
    plausible_shape: bool
    saturation_lo: int  # the saturation bound of the colour masks (0-255)
    card_noise: float  # largest channel standard deviation of the card's yellow (coarse)
    touched: bool  # something other than quiet ceiling lies around the card: gate its weights
    hues: tuple | None  # the card's own hue windows when clutter joined its blob, else None
    unmix: np.ndarray | None  # unmix_matrix of ref_bgr (None: the colours cannot be told apart)
    noise_shift_px: float  # how far the sensor noise would move F or B without the noise measures
    #: touched only by brighter, grey shades of the ceiling (a light bar, a lamp's rim): the rim
    #: model without the colour gate (only ever set on a touched card)
    shade_only: bool = False

    @property
    def gated(self) -> bool:
        """The card's weights go through the colour gate and the rim model (:func:`fine._gated`)."""
        return self.touched and not self.shade_only


def _fit_gain_plane(grey, ring, origin_px, f: int, noise: float = 0.0,
                    min_change: float = 0.02):
    """Relative illumination gain ``k0 + k1 c + k2 r`` around a card, or None if flat.

    A least-squares plane through the brightness of the ceiling pixels in
    ``ring`` (coarse image, pixel pitch ``f`` full-resolution pixels, pixel
    (0, 0) at full-resolution ``origin_px``), normalised to mean 1 there; the
    sums come from two image-moment calls. None when there are too few ring
    pixels, they are saturated or dark, or the gain changes across the box by
    less than ``min_change`` or than three standard errors of the fit (``noise``:
    the spread of the pixels' brightness about the plane, grey levels; the
    texture of a speckled tile tilts a plane through a few dozen pixels by
    chance, not the light).
    """
    # the moments of the 0/255 mask over 255 are its binary moments (exactly: integer sums),
    # without the binary flag's slower per-pixel pass
    mr = cv2.moments(ring)
    n = mr["m00"] / 255.0
    if n < 12:
        return None
    ml = cv2.moments(cv2.bitwise_and(grey, ring))
    mean = ml["m00"] / n
    if mean < 15.0 or mean > 245.0:
        return None  # dark or saturated ceiling: its brightness says nothing about the gain
    xm, ym = mr["m10"] / 255.0 / n, mr["m01"] / 255.0 / n
    scc, srr, scr = mr["mu20"] / 255.0, mr["mu02"] / 255.0, mr["mu11"] / 255.0
    det = scc * srr - scr * scr
    if det <= 1e-6 * max(scc * srr, 1.0):
        return None  # the ring pixels are collinear: no plane
    bc = (ml["m10"] - xm * ml["m00"]) / mean
    br = (ml["m01"] - ym * ml["m00"]) / mean
    k1 = (srr * bc - scr * br) / det / f  # per full-resolution pixel
    k2 = (scc * br - scr * bc) / det / f
    h, w = grey.shape
    change = (abs(k1) * w + abs(k2) * h) * f
    # standard error of the change: the slopes' errors (noise / mean) / sqrt(second moment)
    se = noise / mean * (w / math.sqrt(max(scc, 1e-9)) + h / math.sqrt(max(srr, 1e-9)))
    if change < max(min_change, 3.0 * se):
        return None
    c_m = origin_px[0] + f * xm
    r_m = origin_px[1] + f * ym
    return np.array([1.0 - k1 * c_m - k2 * r_m, k1, k2])


def convert_colour(image: np.ndarray, code: int) -> np.ndarray:
    """``cv2.cvtColor(image, code)`` of a per-pixel conversion, run on the image as one row.

    OpenCV converts each row of an image separately and rows narrower than 64
    pixels without its vector code: BGR to HSV then takes 6.6 ns a pixel instead
    of about 1, 24 us instead of 3.5 us on a card's region of 62 x 58 coarse
    pixels (BGR to grey 4.0 against 1.2 us). A per-pixel conversion gives the
    same numbers in any shape, so the image is converted as a single row and
    given its shape back (a test compares).
    """
    image = np.ascontiguousarray(image)
    out = cv2.cvtColor(image.reshape((1, -1) + image.shape[2:]), code)
    return out.reshape(image.shape[:2] + out.shape[2:])


def in_range(plane: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """``cv2.inRange(plane, lo, hi)`` of a uint8 plane, from two thresholds and an ``and``.

    The same pixels (both bounds rounded half to even, as ``inRange`` rounds
    them) in about half the time: OpenCV's single-channel ``inRange`` is not
    vectorised, its ``threshold`` and ``bitwise_and`` are.
    """
    above = cv2.threshold(plane, round(lo) - 1, 255, cv2.THRESH_BINARY)[1]
    return cv2.bitwise_and(above, cv2.threshold(plane, round(hi), 255,
                                                cv2.THRESH_BINARY_INV)[1], dst=above)


def near_128(plane: np.ndarray, tol: float, out: np.ndarray | None = None) -> np.ndarray:
    """:func:`in_range` of a uint8 plane from ``128 - tol`` to ``128 + tol``, in one pass fewer.

    ``|plane - 128| <= round(tol)`` from an absolute difference and one threshold: the
    same pixels as the range (128 is even, so rounding half to even gives ``128 -+
    round(tol)`` at both bounds), for ``tol`` up to 127 (beyond, the range's clipped bounds).
    ``out``: a contiguous plane of the same shape to write the mask into (``plane`` itself
    if it is no longer needed), else a new one.
    """
    if tol > 127.0:
        return in_range(plane, max(128.0 - tol, 0.0), min(128.0 + tol, 255.0))
    diff = cv2.absdiff(plane, 128, dst=out)
    return cv2.threshold(diff, round(tol), 255, cv2.THRESH_BINARY_INV, dst=diff)[1]


def _hue_bounds(deg: tuple[float, float]) -> tuple[int, int]:
    return int(math.floor(deg[0] / 2.0)), min(int(math.ceil(deg[1] / 2.0)), 180)


def _saturation_bound(hsv: np.ndarray, vp: VisionParams, sampled: bool = False) -> int:
    """The adaptive saturation bound of :func:`colour_masks`, 0-255.

    From the mean saturation of every second pixel of every second row of the
    coarse image (``sampled``: ``hsv`` is that sample already), which is the
    image :func:`_lean_candidates` finds the cards in: the same bound whether a
    frame is searched whole or by regions.
    """
    mean_s = cv2.mean(hsv if sampled else np.ascontiguousarray(hsv[::2, ::2]))[1]
    return max(int(round(vp.min_saturation * 255)), min(int(mean_s) + 38, 153))


def _value_bound(vp: VisionParams) -> int:
    """The colour masks' lowest value (V of HSV), 0-255."""
    return int(round(vp.min_value * 255))


def vivid_mask(hsv: np.ndarray, vp: VisionParams, s_lo: int) -> np.ndarray:
    """The pixels as saturated and bright as :func:`colour_masks` asks, of any hue.

    A superset of blue | yellow in one three-channel range: where it has no
    pixel, neither colour mask has one.
    """
    return cv2.inRange(hsv, (0, s_lo, _value_bound(vp)), (255, 255, 255))


def colour_masks(hsv: np.ndarray, vp: VisionParams, s_lo: int | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Blue and yellow masks by hue and saturation.

    The saturation bound adapts to the scene: at least ``vp.min_saturation``
    and at least 0.15 above the mean saturation of the image (mostly the
    ceiling's, which a colour cast raises), but never above 0.6.
    """
    if s_lo is None:
        s_lo = _saturation_bound(hsv, vp)
    if hsv.shape[0] * hsv.shape[1] <= _SMALL_IMAGE_PX:
        # a small image (a region around a card): two ranges on the three channels, the same
        # pixels in fewer calls (on a whole coarse frame the planes' passes are faster)
        v_lo = _value_bound(vp)
        (b0, b1), (y0, y1) = _hue_bounds(vp.blue_hue_deg), _hue_bounds(vp.yellow_hue_deg)
        return (cv2.inRange(hsv, (b0, s_lo, v_lo), (b1, 255, 255)),
                cv2.inRange(hsv, (y0, s_lo, v_lo), (y1, 255, 255)))
    h, sv, (b0, b1), (y0, y1) = _hue_plane_and_bounds(hsv, vp, s_lo)
    blue = cv2.bitwise_and(in_range(h, b0, b1), sv)
    yellow = cv2.bitwise_and(in_range(h, y0, y1), sv)
    return blue, yellow


#: Images up to this many pixels are masked by :func:`colour_masks` with two three-channel
#: ranges (12 us against 22 us on a card's region of 45 x 45 coarse pixels), larger ones on
#: the planes (35 us against 48 us on a whole coarse frame of 200 x 120).
_SMALL_IMAGE_PX = 6000


def _hue_plane_and_bounds(hsv: np.ndarray, vp: VisionParams, s_lo: int):
    """The hue plane, the mask of the saturation and value bounds (once for both colours:
    the same pixels as an ``inRange`` of each colour on the three channels, in half the
    time) and the blue and yellow hue bounds (OpenCV units) of ``vp``.
    """
    v_lo = _value_bound(vp)
    planes = np.empty((3,) + hsv.shape[:2], np.uint8)
    h, s, v = cv2.split(hsv, [planes[0], planes[1], planes[2]])
    sv = cv2.bitwise_and(cv2.threshold(s, s_lo - 1, 255, cv2.THRESH_BINARY)[1],
                         cv2.threshold(v, v_lo - 1, 255, cv2.THRESH_BINARY)[1])
    return h, sv, _hue_bounds(vp.blue_hue_deg), _hue_bounds(vp.yellow_hue_deg)


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """A 0/255 mask with its holes filled: its external contours drawn filled, by a flood fill.

    The pixels 4-connected to the outside through zeros (the mask framed by one
    zero pixel) stay 0; every other pixel is 255, which is what filling the
    external contours (``cv2.findContours``, ``cv2.drawContours``) gives, at
    about 0.7 of its cost (a test compares the two).
    """
    framed = cv2.copyMakeBorder(mask, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    cv2.floodFill(framed, None, (0, 0), 128, 0, 0, 4)
    return cv2.compare(framed[1:-1, 1:-1], 128, cv2.CMP_NE)


def subsample(frame: np.ndarray, rows: tuple[int, int], cols: tuple[int, int], f: int
              ) -> np.ndarray:
    """``frame[r0:r1:f, c0:c1:f]`` as a contiguous image: every f-th pixel of every f-th row.

    The rows it samples are copied whole and their every f-th pixel picked by a
    nearest-neighbour resize (the same pixels; a numpy copy of the strided
    3-byte pixels takes twice as long); where the last column's block would
    run past the frame's edge, the numpy copy.
    """
    (r0, r1), (c0, c1) = rows, cols
    n_cols = -(-(c1 - c0) // f)
    picked = frame[r0:r1:f, c0:c0 + n_cols * f]
    if picked.shape[0] == 0 or n_cols == 0 or picked.shape[1] != n_cols * f:
        return np.ascontiguousarray(frame[r0:r1:f, c0:c1:f])
    return cv2.resize(np.ascontiguousarray(picked), (n_cols, picked.shape[0]),
                      interpolation=cv2.INTER_NEAREST)


_K3 = np.ones((3, 3), np.uint8)
_K5 = np.ones((5, 5), np.uint8)
_K9 = np.ones((9, 9), np.uint8)


def _coarse(frame: np.ndarray, region, vp: VisionParams, s_lo: int | None = None):
    """Coarse image of a region, its colour masks and the card mask (blue | yellow).

    ``s_lo``: the masks' saturation bound (the region's own if None).
    """
    x0, y0, x1, y1 = region
    f = vp.coarse_factor
    wc, hc = (x1 - x0) // f, (y1 - y0) // f
    # the rows it samples first, copied whole (a copy streams through memory; picking every
    # f-th pixel of every f-th row straight from a frame not in cache costs 1.4x as much)
    rows = np.ascontiguousarray(frame[y0:y0 + hc * f:f, x0:x1])
    small = cv2.resize(rows, (wc, hc), interpolation=cv2.INTER_NEAREST)
    hsv = convert_colour(small, cv2.COLOR_BGR2HSV)
    if s_lo is None:
        s_lo = _saturation_bound(hsv, vp)
    blue, yellow = colour_masks(hsv, vp, s_lo)
    return small, hsv, blue, yellow, cv2.bitwise_or(blue, yellow), s_lo


def _candidates(frame, region, params: RobotParams, vp: VisionParams, keep_rejected=False):
    """Blob analysis on the coarse image of ``region``: landmark-like blobs.

    The blobs are the external contours of blue | yellow, filled (so a glyph
    separated from its background by mixed, grey-looking edge pixels stays
    inside its card). A blob that fails as a whole for its size, its blue
    fraction or blue on its rim may be a card joined to clutter of a nearby
    colour (warm wood, an amber lamp, a cyan poster): it is analysed again
    with the card's own hues (:func:`_card_hues`).
    """
    small, hsv, blue, yellow, card, s_lo = _coarse(frame, region, vp)
    out, rejected = _blobs(small, hsv, blue, yellow, card, s_lo, region, params, vp)
    if keep_rejected:
        return out, rejected, (small, hsv, blue, yellow, card)
    return out


def merge_regions(regions) -> list[tuple[int, int, int, int]]:
    """Boxes ``(c0, r0, c1, r1)`` merged until no two overlap (a pair that does, into its
    bounding box).
    """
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


#: The lean search's margin around a blob it finds at half the coarse scale, in coarse pixels:
#: the coarse blob reaches at most one coarse pixel past the samples (more only by lines one
#: coarse pixel wide along rows or columns the sample skips, which the edge test below
#: catches), and blob analysis looks 3 pixels around it for the ring and one more for other
#: blobs (``gate_needed``); one to spare.
_LEAN_MARGIN = 6
#: Coloured coarse pixels this near an edge of a lean region that is not the frame's mean the
#: region may cut a blob or its ring: the whole frame is searched instead.
_LEAN_EDGE = 4
#: The lean search gives up (the whole frame is searched) past this many regions, or when they
#: cover more than this share of the frame: a busy frame costs no more than a whole search ...
_LEAN_MAX_REGIONS = 6
_LEAN_MAX_SHARE = 0.4
#: ... and past this many saturated blobs in its sample, before their regions are merged (a
#: speckled sample is given up before any region is masked).
_LEAN_MAX_BLOBS = 2 * _LEAN_MAX_REGIONS


def _lean_candidates(frame, params: RobotParams, vp: VisionParams):
    """The candidates of a whole-frame search, found by searching only around coloured blobs.

    The frame is sampled at twice the coarse factor (every second pixel of
    every second row of the coarse image: the same pixels), masked for the
    pixels as saturated as the colour masks ask (:func:`_saturation_bound` is
    taken from this sample, as it is for a whole search; every blue or yellow
    coarse pixel on it is among them) and each blob's
    neighbourhood (its box grown by :data:`_LEAN_MARGIN` coarse pixels) is
    searched by :func:`_candidates`. A blob of the coarse image lies in such
    a region with its ring, and the blobs near it with it, so the region's
    candidates are those of a whole-frame search; where a region might cut a
    blob or its ring (a coloured coarse pixel within :data:`_LEAN_EDGE` of an
    edge of it that is not the frame's) or the regions cover much of the frame,
    None: the caller searches the whole frame. A coloured blob on which no
    pixel of the sample falls goes unseen unless it comes near a region: every
    2 x 2 block of coarse pixels holds one pixel of the sample, so such a blob
    has no 2 x 2 block of coloured pixels (lines one coarse pixel wide along
    the rows or columns the sample skips, such as the last coarse row of a
    480-row frame), which a card seen at least two coarse pixels deep has.
    """
    f = vp.coarse_factor
    g = 2 * f
    h, w = frame.shape[:2]
    hf, wf = h - h % f, w - w % f  # the whole search's region
    sample = subsample(frame, (0, hf), (0, wf), g)
    hsv = convert_colour(sample, cv2.COLOR_BGR2HSV)
    s_lo = _saturation_bound(hsv, vp, sampled=True)
    # every pixel saturated enough for the colour masks (whatever its hue and value): a
    # superset of blue | yellow, in two calls instead of a dozen
    saturated = cv2.threshold(cv2.extractChannel(hsv, 1), s_lo - 1, 255, cv2.THRESH_BINARY)[1]
    contours, _ = cv2.findContours(saturated, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if len(contours) > _LEAN_MAX_BLOBS:
        return None  # speckled (texture or colour noise): the regions would cover the frame
    m = _LEAN_MARGIN * f
    regions = []
    for cnt in contours:
        x, y, bw, bh = cv2.boundingRect(cnt)
        regions.append((max(x * g - m, 0), max(y * g - m, 0), min((x + bw) * g + m, wf),
                        min((y + bh) * g + m, hf)))
    regions = merge_regions(regions)
    area = sum((c1 - c0) * (r1 - r0) for c0, r0, c1, r1 in regions)
    if len(regions) > _LEAN_MAX_REGIONS or area > _LEAN_MAX_SHARE * hf * wf:
        return None
    e = _LEAN_EDGE
    coarse = []
    for region in regions:  # every region's masks first: a region that fails wastes no analysis
        c0, r0, c1, r1 = region
        masks = _coarse(frame, region, vp, s_lo)
        card = masks[4]
        x, y, bw, bh = cv2.boundingRect(card)  # of every coloured pixel of the region
        if bw > 0 and ((c0 > 0 and x < e) or (r0 > 0 and y < e)
                       or (c1 < wf and x + bw > card.shape[1] - e)
                       or (r1 < hf and y + bh > card.shape[0] - e)):
            return None  # the region may cut a blob or the ring around one
        coarse.append((region, masks))
    out = []
    for region, (small, hsv_r, blue, yellow, card, _) in coarse:
        out.extend(_blobs(small, hsv_r, blue, yellow, card, s_lo, region, params, vp)[0])
    return out


def whole_frame_candidates(frame, params: RobotParams, vp: VisionParams) -> list[_Candidate]:
    """The candidates of the whole frame: by the lean search, else by every coarse pixel.

    :func:`_lean_candidates` where it answers (the same candidates), otherwise
    :func:`_candidates` over the frame's coarse image.
    """
    found = _lean_candidates(frame, params, vp)
    if found is not None:
        return found
    f = vp.coarse_factor
    h, w = frame.shape[:2]
    return _candidates(frame, (0, 0, w - w % f, h - h % f), params, vp)


#: A ring pixel darker than this share of the ring's mean grey level, or with a saturation of
#: this share of the colour masks' bound, calls for the colour gate. The unmixing reads a shade
#: s C of the ceiling C as fractions of about 1.6 (1 - s) blue and 1.4 (1 - s) yellow (blue and
#: yellow mix to grey; the default scene colours), so a shade of 0.85 C or brighter stays under
#: the card weight's 50 % outline, from which the region of the rim model is grown, while a
#: dark bar (0.2 C) reads as card; the rim model gives any shade of the ceiling no weight.
_SHADE_DARKEST = 0.85
_SHADE_SATURATION = 0.8

#: Reasons for which a blob is analysed again in its card's own hues.
_SPLIT_REASONS = ("area", "blue fraction", "blue on rim")


def _blobs(small, hsv, blue, yellow, card, s_lo, region, params: RobotParams, vp: VisionParams,
           hues=None, within=None):
    """The per-blob checks of :func:`_candidates`: (candidates, rejected (box, reason) pairs).

    ``hues`` ((blue low, high), (yellow low, high), OpenCV units) are the hue
    windows the masks were made with, None for ``vp``'s; ``within`` (x0, y0,
    x1, y1, coarse) keeps only the blobs inside it.
    """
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
        if within is not None and not (within[0] <= x and within[1] <= y
                                       and x + w <= within[2] and y + h <= within[3]):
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
            split = []
            if hues is None and reason in _SPLIT_REASONS and (reason != "area" or
                                                              area > max_full):
                split = _split_by_card_hues(small, hsv, blue, yellow, s_lo, lab, (xa, ya),
                                            region, params, vp)
            if split:
                out.extend(split)
            else:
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
        ssub = np.ascontiguousarray(small[ya:yb, xa:xb])  # OpenCV is faster on it
        # the ceiling ring: the box's 3-pixel frame around the blob, minus the blob's
        # immediate neighbours (mixed edge colours) and anything coloured
        ring = cv2.bitwise_not(cv2.bitwise_or(cv2.dilate(lab, _K3), card[ya:yb, xa:xb]))
        n_all = cv2.countNonZero(ring)
        grey = convert_colour(ssub, cv2.COLOR_BGR2GRAY)
        kept = _ceiling_ring(ssub, ring, grey, n_all)
        n_ring = n_all if kept is ring else cv2.countNonZero(kept)
        ring = kept
        ref_b = cv2.mean(ssub, bl)[:3]
        inner_y = cv2.erode(yl, _K3)
        n_inner = cv2.countNonZero(inner_y)
        # the yellow's noise from its inner pixels (its edge pixels mix with blue and ceiling)
        if n_inner >= 8:
            ref_y = list(cv2.mean(ssub, yl)[:3])
            sd_y = cv2.meanStdDev(ssub, mask=inner_y)[1]
        else:
            ref_y, sd_y = cv2.meanStdDev(ssub, mask=yl)
            ref_y = ref_y.ravel().tolist()
        card_noise = float(sd_y.max())
        spread = math.inf
        if n_ring >= 3:
            mean_c, sd_c = cv2.meanStdDev(ssub, mask=ring)
            ref_c = mean_c.ravel().tolist()
            spread = max(sd_c.ravel().tolist())
        else:
            ref_c = [max(ref_y)] * 3
        # the ring's spread (noise, texture, illumination) against the ramp's noise floor
        contrast = max(abs(ref_y[0] - ref_c[0]), abs(ref_y[1] - ref_c[1]),
                       abs(ref_y[2] - ref_c[2]))
        floor = 0.08 * vp.ramp * contrast
        # the ring varies more than the card's own yellow field (its sensor noise and light):
        # texture, a bar or a seam around the card, which the gate keeps out of its weights
        textured = spread > max(floor, 1.2 * card_noise)
        touched = textured or n_ring < n_all or n_ring < 3
        shade_only = False
        if textured and n_ring == n_all and n_ring >= 3 and hues is None and not gate_needed:
            # what varies around the card is only brighter than the ceiling and grey (a light
            # bar or panel beside it): nothing there reads as ink or as yellow, so its rim needs
            # the rim model but not the colour gate; anything darker or coloured takes the gate
            ring_grey = 0.114 * ref_c[0] + 0.587 * ref_c[1] + 0.299 * ref_c[2]
            sat = np.ascontiguousarray(hsv[ya:yb, xa:xb, 1])
            shade_only = (cv2.minMaxLoc(grey, ring)[0] >= ring_grey * _SHADE_DARKEST
                          and cv2.minMaxLoc(sat, ring)[1] < _SHADE_SATURATION * s_lo)
        refs = np.array([ref_b, ref_y, ref_c], dtype=float).T
        # illumination: a gain plane fitted to the ceiling ring (when the ring is not
        # flat); the references are brought to the ring's mean gain (blue and yellow
        # measured near the blob centre)
        ox, oy = region[0] + xa * f, region[1] + ya * f  # full-res pixel of ssub[0, 0]
        gain_plane = None
        if n_inner >= 12 and card_noise > 1.0:
            # the card's own yellow field is one colour: its brightness is the illumination,
            # whatever the ceiling around it (a vent, a lamp, a bar) looks like
            gain_plane = _fit_gain_plane(grey, inner_y, (ox, oy), f, card_noise)
        elif n_inner < 12 and n_ring >= 12 and spread > 1.0:
            # too little yellow field to fit (a flat one, sd <= 1, needs no plane): the ring
            gain_plane = _fit_gain_plane(grey, ring, (ox, oy), f, spread)
        if gain_plane is not None:
            cx, cy = region[0] + f * (x + 0.5 * w), region[1] + f * (y + 0.5 * h)
            g = gain_plane[0] + gain_plane[1] * cx + gain_plane[2] * cy
            refs[:, :2] /= min(max(g, 0.2), 5.0)
        unmix = unmix_matrix(refs, vp.ramp)
        # the noise measures only where the noise would move F or B by more than a set
        # fraction of a pixel (sensor noise or a steep illumination gradient shows on the
        # card's own yellow field; a textured ceiling around a clean card does not)
        shift = 0.0 if unmix is None else noise_shift_px(
            unmix, card_noise, vp.ramp, area * f * f, nb / (nb + ny),
            (w * f + 2 * vp.box_margin_px) * (h * f + 2 * vp.box_margin_px))
        noisy = shift > vp.max_noise_shift_px
        # past the box filter, noise still reaches the ramp (5 sigma) and leaks into the weights
        # far from the card's edges and speckles its outline: the edge band and the smoothed
        # outline are needed too
        leaky = noisy and unmix is not None and 5.0 * weight_noise(unmix, card_noise) * (
            1.0 - 2.0 * vp.ramp) / max(vp.smooth_px, vp.noisy_smooth_px) > vp.ramp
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
                leaky=leaky,
                plausible_shape=plausible,
                saturation_lo=s_lo,
                hues=hues,
                card_noise=card_noise,
                touched=touched,
                shade_only=shade_only and not leaky,
                unmix=unmix,
                noise_shift_px=shift,
            )
        )
    return out, rejected


def _median_hue(h_plane: np.ndarray, mask: np.ndarray) -> float | None:
    """The median hue (OpenCV units, 0-179) of the pixels of ``mask``, None if under 4."""
    cum = np.cumsum(cv2.calcHist([h_plane], [0], mask, [180], (0, 180)).ravel())
    n = int(cum[-1])
    if n < 4:
        return None
    return float(np.searchsorted(cum, (n - 1) // 2, side="right"))


def _card_hues(hsv, blue, yellow, lab, lo):
    """The hue windows of the card in a blob, from where its blue and its yellow meet.

    A card's glyph lies inside its yellow field, so the yellow next to blue is
    the card's yellow and the blue next to yellow its blue (clutter joined to a
    card meets it along one edge; the glyph's outline is longer). The windows
    are +-4 (yellow) and +-8 (blue) OpenCV hue units (8 and 16 deg) around
    their medians: an amber lamp's rim, 10 deg from the card's yellow, falls
    outside. None when either colour has too few such pixels.
    """
    xa, ya = lo
    hb, wb = lab.shape
    h = np.ascontiguousarray(hsv[ya:ya + hb, xa:xa + wb, 0])
    bl = cv2.bitwise_and(blue[ya:ya + hb, xa:xa + wb], lab)
    yl = cv2.bitwise_and(yellow[ya:ya + hb, xa:xa + wb], lab)
    y_med = _median_hue(h, cv2.bitwise_and(yl, cv2.dilate(bl, _K3)))
    b_med = _median_hue(h, cv2.bitwise_and(bl, cv2.dilate(yl, _K3)))
    if y_med is None or b_med is None:
        return None
    return ((b_med - 8.0, b_med + 8.0), (y_med - 4.0, y_med + 4.0))


def split_candidate(frame, cand: _Candidate, params: RobotParams, vp: VisionParams
                    ) -> list[_Candidate]:
    """A candidate that did not come out whole, analysed again in its card's own hues.

    Clutter of a nearby colour (an amber lamp next to the yellow) can join a
    card's blob without failing the coarse checks; when the card then is not
    whole, its box is masked again as :func:`_split_by_card_hues` does. [] if
    that finds nothing, or the candidate was made in its card's hues already.
    """
    if cand.hues is not None:
        return []
    f = vp.coarse_factor
    xa, ya, wa, ha = cand.box_coarse
    ox, oy = cand.region_origin
    region = (ox + xa * f, oy + ya * f, ox + (xa + wa) * f, oy + (ya + ha) * f)
    small, hsv, blue, yellow, _, s_lo = _coarse(frame, region, vp, cand.saturation_lo)
    return _split_by_card_hues(small, hsv, blue, yellow, s_lo, cand.label_mask, (0, 0), region,
                               params, vp)


def _split_by_card_hues(small, hsv, blue, yellow, s_lo, lab, lo, region, params, vp):
    """Candidates in a rejected blob's box, found again with the card's own hues.

    The blob's box is masked again with :func:`_card_hues`'s windows (inside
    the wide hue ranges; saturation and value bounds as before) and its blobs
    analysed as :func:`_blobs` does; [] when that finds no card-like blob.
    """
    hues = _card_hues(hsv, blue, yellow, lab, lo)
    if hues is None:
        return []
    xa, ya = lo
    hb, wb = lab.shape
    box = (slice(ya, ya + hb), slice(xa, xa + wb))
    hp, sv, _, _ = _hue_plane_and_bounds(np.ascontiguousarray(hsv[box]), vp, s_lo)
    blue2, yellow2 = np.zeros_like(blue), np.zeros_like(yellow)
    for mask, src, (lo_h, hi_h) in ((blue2, blue, hues[0]), (yellow2, yellow, hues[1])):
        tight = in_range(hp, max(lo_h, 0.0), min(hi_h, 180.0))
        mask[box] = cv2.bitwise_and(cv2.bitwise_and(tight, sv), src[box])
    # the card's blue lies inside its yellow field: blue outside every filled yellow blob (a
    # blue duct or poster along the card's edge) is no part of a card
    inside = fill_holes(np.ascontiguousarray(yellow2[box]))
    blue2[box] = cv2.bitwise_and(blue2[box], inside)
    card2 = cv2.bitwise_or(blue2, yellow2)
    found, _ = _blobs(small, hsv, blue2, yellow2, card2, s_lo, region, params, vp,
                      hues=hues, within=(xa, ya, xa + wb, ya + hb))
    return found


def _ceiling_ring(ssub: np.ndarray, ring: np.ndarray, grey: np.ndarray | None = None,
                  n: int | None = None) -> np.ndarray:
    """The ring pixels that show the ceiling itself, not a bar, seam, lamp or stain crossing it.

    Pixels whose grey level is more than 20 % (+ 8 levels) from the ring's
    median are dropped, so a T-bar, a seam or a light panel touching the card
    neither sets the ceiling's reference colour nor tilts the gain plane; an
    illumination gradient (a few per cent across a card) stays in.

    A quiet ring, whose grey levels all lie within that tolerance of any
    median they could have (:func:`quiet_ring`: one minimum and maximum), is
    returned as it is, without its histogram; so is a ring whose levels all
    lie within the tolerance of its median (a textured tile's), without the
    mask of the test. ``n``: the ring's pixel count, when the caller has it.
    """
    if grey is None:
        grey = convert_colour(ssub, cv2.COLOR_BGR2GRAY)
    if n is None:
        n = cv2.countNonZero(ring)
    if n < 8:
        return ring
    lo_grey, hi_grey = cv2.minMaxLoc(grey, ring)[:2]
    if quiet_ring(lo_grey, hi_grey):
        return ring  # every pixel is kept: the same pixels as the median's test
    # the median of the ring's grey levels, exactly, from their histogram (no pixel gather)
    cum = np.cumsum(cv2.calcHist([grey], [0], ring, [256], (0, 256)).ravel())
    lo, hi = np.searchsorted(cum, ((n - 1) // 2, n // 2), side="right").tolist()
    med = 0.5 * float(lo + hi)
    tol = 0.2 * med + 8.0
    lo_keep, hi_keep = max(med - tol, 0.0), min(med + tol, 255.0)
    if round(lo_keep) <= lo_grey and hi_grey <= round(hi_keep):
        return ring  # the median's test keeps every pixel (in_range's bounds, rounded)
    near = in_range(grey, lo_keep, hi_keep)
    kept = cv2.bitwise_and(ring, near)
    return kept if cv2.countNonZero(kept) >= max(8, n // 4) else ring


def quiet_ring(lo_grey: float, hi_grey: float) -> bool:
    """True if grey levels from ``lo_grey`` to ``hi_grey`` all pass :func:`_ceiling_ring`'s test.

    That test keeps a pixel within ``0.2 m + 8`` grey levels of the ring's
    median m (bounds rounded half to even); m lies between the lowest and the
    highest level, so every level passes, whatever m is, when the highest is at
    most ``round(1.2 lo + 8)`` and the lowest at least ``round(0.8 hi - 8)``
    (``+-0.5`` for the rounding: a sufficient test, never a wrong one).
    """
    return hi_grey <= 1.2 * lo_grey + 7.5 and lo_grey >= 0.8 * hi_grey - 7.5
