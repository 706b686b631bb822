"""Fine stage: soft weights, sub-pixel centroids and half-plane moments at full resolution."""

from __future__ import annotations

import math

import cv2
import numpy as np

from ..features import HalfPlaneSums
from ..robot import RobotParams
from .coarse import _K3, _K5, _K9, _Candidate, fill_holes, near_128
from .params import Observation, VisionParams, _straight_edge_share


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
    # 128 / g rounded half to even and saturated to 0-255, as numpy's rint and clip would
    inv = cv2.convertScaleAbs(128.0 / np.maximum(g, 0.2))
    # up-sample one plane, copy it to three (the same numbers as up-sampling three), then crop
    # (merging the contiguous planes, not cropped views of them, is ten times faster); the box
    # is copied out of the frame first (the product reads a contiguous copy 2x faster)
    one = cv2.resize(inv, (ws * f, hs * f), interpolation=cv2.INTER_LINEAR)
    return cv2.multiply(roi.copy(), cv2.merge([one, one, one])[:h, :w], scale=1.0 / 128.0)


def half_plane_mask(shape, origin_px, direction, lo=(0, 0), copies: int = 1) -> np.ndarray:
    """Anti-aliased 0-255 mask of the half-plane ``(p - origin) . direction > 0``.

    ``shape`` is (h, w) or (h, w, channels); the mask has that shape, or ``copies`` of it
    stacked along the rows (one drawn into each, to be multiplied by stacked planes).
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
    mask = np.zeros((copies * h,) + tuple(shape[1:]), np.uint8)
    cv2.fillConvexPoly(mask[:h], poly, (255, 255, 255), cv2.LINE_AA, 4)
    for k in range(1, copies):  # the same polygon in the same box: a copy of the first
        mask[k * h:(k + 1) * h] = mask[:h]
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


def plane_moments(stacked: np.ndarray, n_planes: int, c0: int, r0: int) -> list:
    """``(sum(w), sum(w c), sum(w r))`` of each 0-255 weight plane of a stack, in pixels.

    ``stacked`` is ``n_planes`` planes of one box, one above the other (shape
    ``(n_planes h, w)``), whose top-left pixel is the frame's ``(c0, r0)``. One
    column reduction per plane and one row reduction of the whole stack (a
    reduction of a three-channel image instead is about 20x slower); the
    weights are divided by 255.
    """
    hh, ww = stacked.shape[0] // n_planes, stacked.shape[1]
    cols, rows = _index_rows(c0, c0 + ww), _index(r0, r0 + hh)
    row = (cv2.reduce(stacked, 1, cv2.REDUCE_SUM, dtype=cv2.CV_32S).reshape(n_planes, hh)
           @ rows).tolist()
    out = []
    for i in range(n_planes):
        mass, col = (cols @ cv2.reduce(stacked[i * hh:(i + 1) * hh], 0, cv2.REDUCE_SUM,
                                       dtype=cv2.CV_32S)[0]).tolist()
        out.append((mass / 255.0, col / 255.0, row[i] / 255.0))
    return out


#: The gate's saturation bound as a share of the coarse stage's: the linear test reads the
#: ceiling as grey, so it finds a pixel mixing the card's yellow with a dark bar, a vent or a
#: shade of the ceiling less saturated than HSV does; with the whole bound the gate cuts
#: into the rim where dark bars, vents and cable trays touch it under moderate degradation
#: (F/B errors past those of the HSV gate), with 0.7-0.8 of it every ceiling's are within them.
_SATURATION_MARGIN = 0.8


def _dot(p, q) -> float:
    """``p . q`` of two 3-vectors in plain floats (the gate's rows are worked out per card)."""
    return p[0] * q[0] + p[1] * q[1] + p[2] * q[2]


def _saturation_row(colour, c_hat, s: float, k: float) -> list[float]:
    """The row of the coarse masks' saturation test on pixels ``x X + g C_hat`` (X: ``colour``).

    With the ceiling read as grey (``c_hat``, unit), max(p) = x max(X) + g
    max(C_hat) and max(p) - min(p) = x chroma(X), so saturation >= s is
    ``x (chroma(X) - s max(X)) - g s max(C_hat) >= 0``, linear in (x, g), hence
    in BGR (x = X_perp . p / |X_perp|^2, g = C_hat . p - x X . C_hat); in grey
    levels times ``k``.
    """
    x_c = _dot(colour, c_hat)
    perp = [a - x_c * b for a, b in zip(colour, c_hat, strict=True)]
    pp = max(_dot(perp, perp), 1e-9)
    c_max = max(c_hat)
    along = max(colour) - min(colour) - s * max(colour) + s * c_max * x_c
    return [k * (along * a / pp - s * c_max * b) for a, b in zip(perp, c_hat, strict=True)]


def _hue_bgr(deg: float) -> tuple[float, float, float]:
    """The fully saturated colour (BGR, 0-1) of an HSV hue in degrees (0-360)."""
    h = (deg % 360.0) / 60.0
    x = 1.0 - abs(h % 2.0 - 1.0)
    r, g, b = ((1.0, x, 0.0), (x, 1.0, 0.0), (0.0, 1.0, x), (0.0, x, 1.0), (x, 0.0, 1.0),
               (1.0, 0.0, x))[int(h) % 6]
    return b, g, r


def _hue_window_rows(lo_deg: float, hi_deg: float, k: float) -> np.ndarray:
    """A transform whose first two channels are >= 128 where a pixel's hue is in a window.

    A hue bound is a half-plane through the grey axis, so each test is linear in
    BGR (the window narrower than 180 deg): the distance to the bound's plane, in
    grey levels times ``k``, positive inside.
    """
    grey = (1.0, 1.0, 1.0)
    rows = []
    for bound, inside in ((lo_deg, 0.5 * (lo_deg + hi_deg)), (hi_deg, 0.5 * (lo_deg + hi_deg))):
        d = _hue_bgr(bound)
        n = (grey[1] * d[2] - grey[2] * d[1], grey[2] * d[0] - grey[0] * d[2],
             grey[0] * d[1] - grey[1] * d[0])
        norm = max(math.sqrt(_dot(n, n)), 1e-9)
        sign = 1.0 if _dot(n, _hue_bgr(inside)) > 0 else -1.0
        rows.append([k * sign * x / norm for x in n] + [128.0])
    return np.array(rows + [[0.0, 0.0, 0.0, 0.0]], np.float32)


def _rim_rows(ref_bgr: np.ndarray, ramp: float):
    """The rim model's two rows: the plane of yellow and the ceiling, and the yellow weight.

    The rim is modelled as ``p = b Y + g C`` (yellow Y plus any brightness of
    the ceiling C, no ink; see :func:`_gated`). First row: the distance from
    the plane through the origin, Y and C (4 units per grey level, 128 on it);
    second: the yellow fraction b of the least-squares solution, mapped from
    ``[ramp, 1 - ramp]`` to 0-255. Returns (plane row, yellow row, C / |C|, Y - (Y . C_hat)
    C_hat) as lists, or None if C is black or Y is (almost) a shade of C.
    """
    (_, y0, c0), (_, y1, c1), (_, y2, c2) = ref_bgr.tolist()
    yc, cc = (y0, y1, y2), (c0, c1, c2)
    c_norm = math.sqrt(_dot(cc, cc))
    if c_norm < 1e-9:
        return None
    c_hat = [x / c_norm for x in cc]
    y_c = _dot(yc, c_hat)
    y_perp = [a - y_c * b for a, b in zip(yc, c_hat, strict=True)]
    yy = _dot(y_perp, y_perp)
    if yy < 100.0:
        return None
    k = 4.0  # residual grey levels -> mask units
    # the plane of Y and C through the origin: its unit normal Y x C
    nyc = (y1 * c_hat[2] - y2 * c_hat[1], y2 * c_hat[0] - y0 * c_hat[2],
           y0 * c_hat[1] - y1 * c_hat[0])
    nyc_norm = max(math.sqrt(_dot(nyc, nyc)), 1e-9)
    gain = 255.0 / (1.0 - 2.0 * ramp)
    return ([k * x / nyc_norm for x in nyc] + [128.0],
            [gain * x / yy for x in y_perp] + [-gain * ramp], c_hat, y_perp)


def _gate_rows(cand: _Candidate, vp: VisionParams):
    """The two fixed-point transforms of the colour gate and the rim model, or None.

    First (3 x 4): the distance from the plane through the origin, yellow Y
    and the ceiling C (4 units per grey level; the rim model's plane,
    :func:`_rim_rows`), and the coarse masks' saturation test for yellow and for
    blue (:func:`_saturation_row`, the bound lowered by :data:`_SATURATION_MARGIN`),
    each 128 at its bound. Second: the distance from the plane through blue B,
    Y and C (4 units per grey level), the blue fraction a of the least-squares
    mixture of the three (100 units per 1), both 128 at C, and the rim model's
    yellow weight (0-255 after the ramp, :func:`_rim_rows`). Returns (first,
    second, |Y - C|), or None if the colours are degenerate.
    """
    (b0, y0, c0), (b1, y1, c1), (b2, y2, c2) = cand.ref_bgr.tolist()
    u = (b0 - c0, b1 - c1, b2 - c2)  # blue - ceiling
    v = (y0 - c0, y1 - c1, y2 - c2)  # yellow - ceiling
    yc, cc = (y0, y1, y2), (c0, c1, c2)
    normal = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    n_norm = math.sqrt(_dot(normal, normal))
    uu, vv = _dot(u, u), _dot(v, v)
    uv = _dot(u, v)
    det = uu * vv - uv * uv
    rim = _rim_rows(cand.ref_bgr, vp.ramp)
    if rim is None or n_norm < 1e-9 or det < 1e-9:
        return None
    plane_row, yellow_row, c_hat, _ = rim
    k = 4.0  # residual grey levels -> mask units
    s = _SATURATION_MARGIN * cand.saturation_lo / 255.0
    first = np.array([plane_row,
                      _saturation_row(yc, c_hat, s, k) + [128.0],
                      _saturation_row((b0, b1, b2), c_hat, s, k) + [128.0]], np.float32)
    pa = [100.0 * (vv * a - uv * b) / det for a, b in zip(u, v, strict=True)]
    nb = [k * x / n_norm for x in normal]
    second = np.array([nb + [128.0 - _dot(nb, cc)],
                       pa + [128.0 - _dot(pa, cc)],
                       yellow_row], np.float32)
    return first, second, math.sqrt(vv)


def _gated(roi: np.ndarray, cand: _Candidate, vp: VisionParams, smooth: int = 1, rows=None):
    """The colour gate and the rim model: (keep, rim, rim's yellow weight), uint8 planes.

    The gate: the card's region is its colours grown by 2 px, holes (the
    glyph) filled. Its colours, by linear tests (no HSV): yellow is on the
    plane of Y and C through the origin (a mixture of yellow and any shade
    of the ceiling, which keeps Y's hue) and saturated by the coarse masks'
    bound (:func:`_saturation_row`); blue is on the plane of the three colours,
    saturated and more than half blue (a card split from clutter: its yellow
    field only). The plane's tolerance is the one below. Within 4 px of the region's
    outline a pixel must also be a mixture of the card's blue, yellow and the
    ceiling: its distance from the plane through those three colours under
    ``10 + 3 x`` the noise of the card's own yellow (grey levels, divided by
    the side ``smooth`` of the box filter the box went through; the
    ceiling's texture does not count), and its blue fraction a within +-0.15,
    widened by 3 sigma of the noise (a card's rim is yellow: the designs keep
    7 mm of yellow around the ink; a dark pit or bar looks like ink, a bright
    bar or lamp like "negative ink"). A bar, seam, lamp or dark fixture
    touching the card fails one or the other, so it adds no weight to the card
    and does not bend its outline. The interior (more than 4 px inside) is
    kept as it is: uneven light moves its colours off the plane, but only its
    rim can meet something else.

    The rim (the gate's pixels within 4 px of its outline, where the designs
    carry no ink) is modelled as yellow plus *any* brightness of the ceiling's
    colour: ``p = b Y + g C`` (under the scene's light and cast, a grey T-bar,
    a seam, a lamp or a shade of the ceiling is the ceiling's colour scaled),
    solved for the yellow fraction b by least squares, with no blue; a rim
    mixed with the ceiling itself (g = 1 - b) gets the fraction of the affine
    unmixing. The affine model reads a mixture of yellow and a dark bar partly
    as ink, since blue and yellow mix to grey: blue weight where the card has
    none, which put dark T-bars and vent slots along a card's edge, under the
    Bayer mosaic, 6-12 mm from their templates; with this model they are
    0.4-1.6 mm from them. Rim pixels off that plane (a red cable, a coloured
    sign) get no weight.

    Every test is linear in BGR: two ``cv2.transform`` calls (3 rows each on
    3 channels, coefficients small: OpenCV's fixed-point path) and ranges on
    their planes. ``keep``: the gate's pixels off the rim, which keep their
    weights; the rim's pixels get weights (0, yellow, yellow). ``rows``: the
    candidate's :func:`_gate_rows` when the caller has them (a carried card's).
    """
    if rows is None:
        rows = _gate_rows(cand, vp)
    if rows is None:
        zero = np.zeros(roi.shape[:2], np.uint8)
        return zero, zero, zero
    first, second, v_norm = rows
    h, w = roi.shape[:2]
    # the planes stacked so that each test common to two of them is one pass over both: the
    # two plane residuals (rows 0-1), the two saturation tests (2-3), the blue fraction (4) and
    # the rim's yellow weight (5); the masks of a stacked pair are stacked alike
    p = np.empty((6, h, w), np.uint8)
    cv2.split(cv2.transform(roi, first), [p[0], p[2], p[3]])
    cv2.split(cv2.transform(roi, second), [p[1], p[4], p[5]])
    frac_a, yellow = p[4], p[5]
    noise = cand.card_noise / smooth  # the box filter divides the noise
    # on the rim model's plane (of Y and C) and on the plane of the three colours
    on = near_128(p[0:2].reshape(2 * h, w), 4.0 * (10.0 + 3.0 * noise))
    on_yc, on_byc = on[:h], on[h:]
    # yellow: on the plane of Y and C, saturated; blue: on the plane of the three colours,
    # saturated, more blue than not (a card split from clutter: its yellow field only, holes
    # and glyph filled; blue outside it, a blue duct or poster at its edge, is not its ink)
    saturated = cv2.threshold(p[2:4].reshape(2 * h, w), 127, 255, cv2.THRESH_BINARY)[1]
    cv2.bitwise_and(saturated, on, dst=saturated)
    colour = saturated[:h]
    if cand.hues is None:
        blue = cv2.bitwise_and(saturated[h:], cv2.threshold(frac_a, 177, 255,
                                                            cv2.THRESH_BINARY)[1])
        cv2.bitwise_or(colour, blue, dst=colour)
    else:  # and within the card's own yellow hues (an amber lamp's rim is 10 deg off them)
        (lo_h, hi_h) = cand.hues[1]  # OpenCV hue units: 2 deg
        hue = cv2.inRange(cv2.transform(roi, _hue_window_rows(2.0 * lo_h, 2.0 * hi_h, 4.0)),
                          (128.0, 128.0, 0.0), (255.0, 255.0, 255.0))
        cv2.bitwise_and(colour, hue, dst=colour)
    region = fill_holes(cv2.dilate(colour, _K5))
    # the fraction's bound widens with the noise (3 sigma of a fraction: 3 noise / |Y - C|)
    frac = 100.0 * (0.15 + 3.0 * noise / max(v_norm, 1.0))
    ok = cv2.bitwise_and(on_byc, near_128(frac_a, frac))
    gate = cv2.bitwise_and(region, cv2.bitwise_or(ok, cv2.erode(region, _K9)))
    inner = cv2.erode(gate, _K9)
    rim = cv2.bitwise_and(cv2.subtract(gate, inner), on_yc)
    return cv2.subtract(gate, rim), rim, cv2.bitwise_and(yellow, rim)


#: A transform row that gives 0 (the third output channel, unused).
_NO_ROW = np.zeros(4, np.float32)
_NO_ROW.setflags(write=False)


def _shaded_rim(roi: np.ndarray, wc: np.ndarray, cand: _Candidate, vp: VisionParams,
                smooth: int = 1, rows=None):
    """The rim model without the colour gate, for a card touched only by brighter shades.

    The card's region is its unmixed card weight's 50 % mask grown by 2 px; its
    pixels within 4 px of the outline that lie on the plane of yellow and the
    ceiling (:func:`_gated`'s tolerance) get the rim model's yellow weight
    (:func:`_rim_rows`) and no blue, the band's other pixels none (only shades
    of the ceiling and the card's yellow belong there); the interior keeps its
    weights. ``rows``: a carried card's :func:`_gate_rows`, which hold the rim
    model's rows. Returns (keep, rim's yellow weight).
    """
    if rows is not None:  # a carried card's gate: its rim model's rows are in it
        m = np.array([rows[0][0], rows[1][2], _NO_ROW])  # (np.stack: 3x the time)
    else:
        rim = _rim_rows(cand.ref_bgr, vp.ramp)
        if rim is None:
            zero = np.zeros(roi.shape[:2], np.uint8)
            return zero, zero
        m = np.array([rim[0], rim[1], _NO_ROW], np.float32)
    h, w = roi.shape[:2]
    # three rows (the plane's residual, the rim's yellow weight, nothing): with fewer output
    # channels cv2.transform leaves its fixed-point path and runs 20x slower
    p = np.empty((3, h, w), np.uint8)
    cv2.split(cv2.transform(roi, m), [p[0], p[1], p[2]])
    noise = cand.card_noise / smooth
    # each result written over a plane it no longer needs (fresh box-sized buffers cost more
    # in cache than the passes): the plane's test in p[0], the card's 50 % mask in p[2]
    on_yc = near_128(p[0], 4.0 * (10.0 + 3.0 * noise), out=p[0])
    region = cv2.dilate(cv2.threshold(wc, 127, 255, cv2.THRESH_BINARY, dst=p[2])[1], _K5)
    inner = cv2.erode(region, _K9)
    rim = cv2.bitwise_and(cv2.subtract(region, inner, dst=region), on_yc, dst=region)
    return inner, cv2.bitwise_and(p[1], rim, dst=p[1])


def outline_shape(card: np.ndarray, area: float):
    """The outline of a card's 0/255 mask: (contour, minAreaRect, solidity, rect_fill), or None.

    The largest external contour (the simple chain: the same hull, area and
    rectangle as every point's, from a third of the points), its convex hull
    and the hull's minimum-area rectangle. ``area`` (the card's area in pixels)
    is measured against the hull's area plus half the outline's length (solidity) and
    against the rectangle grown by a pixel each way (rect_fill), both at most 1:
    the outline checks behind ``complete`` (see :class:`VisionParams`).
    """
    contours, _ = cv2.findContours(card, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return None
    cnt = contours[0] if len(contours) == 1 else max(contours, key=cv2.contourArea)
    half_perimeter = 0.5 * cv2.arcLength(cnt, True)
    hull_pts = cv2.convexHull(cnt)
    hull = cv2.contourArea(hull_pts) + half_perimeter
    rect = cv2.minAreaRect(hull_pts)  # the rectangle of the hull is the same
    (_, (rw, rh), _) = rect
    return (cnt, rect, min(area / max(hull, 1.0), 1.0),
            min(area / max((rw + 1.0) * (rh + 1.0), 1.0), 1.0))


def _measure(frame, cand: _Candidate, params: RobotParams, vp: VisionParams, weights_out=None,
             box=None, unmix=None, gate_rows=None):
    """Sub-pixel F, B and the half-plane moments of one candidate, at full resolution.

    The pixel moments are mapped to robot-frame metres with eq. (2) and split
    by the bisector of F and B for the feature points of eqs. (6)-(8).
    None if the card's colours cannot be unmixed, a colour has (almost) no weight,
    or F and B coincide. ``box`` (c0, r0, c1, r1) replaces the box of the
    candidate's blob (a carried card's predicted box), ``unmix`` the
    :func:`~ceilnav.vision.unmix.unmix_matrix` of its reference colours and ``gate_rows``
    its :func:`_gate_rows`, when the caller has them.

    References
    ----------
    Shih & Ku (2016), eq. (2) (pixels to the robot frame) and eqs. (6)-(8) (the
    half-planes of the feature points).
    """
    f = vp.coarse_factor
    hf, wf = frame.shape[:2]
    xa, ya, wa, ha = cand.box_coarse
    ox, oy = cand.region_origin
    if box is None:
        # full-resolution box of the blob's coarse pixels plus a margin
        m = vp.box_margin_px
        bx, by, bw, bh = cand.blob_box
        c0 = max(ox + bx * f - m, 0)
        r0 = max(oy + by * f - m, 0)
        c1 = min(ox + (bx + bw) * f + m, wf)
        r1 = min(oy + (by + bh) * f + m, hf)
    else:
        c0, r0, c1, r1 = box
    if unmix is None:
        unmix = cand.unmix
        if unmix is None:
            return None
    roi = frame[r0:r1, c0:c1]
    smooth = max(vp.smooth_px, vp.noisy_smooth_px) if cand.noisy else vp.smooth_px
    if cand.gain_plane is not None:
        roi = _flatten_gain(roi, cand, c0, r0, f)
    elif smooth == 1:
        roi = roi.copy()  # contiguous: cv2.transform runs faster on it than on the frame's view
    if smooth > 1:
        # a linear, symmetric filter moves no centroid but divides the noise (it reads the
        # frame's view as it would a copy: its border is the box's own; its output is contiguous)
        roi = cv2.blur(roi, (smooth, smooth))
    weights = cv2.transform(roi, unmix)
    # the card's own evidence: only pixels within 2 px of blue or yellow ones (holes filled)
    # carry weight, so a seam, bar or dark fixture touching the card adds nothing to it
    keep = rim_yellow = blob = None
    if cand.gated:  # something darker or coloured touches the card (not: a quiet ring, shades)
        # the gate, and the rim by its own model (yellow + any shade of the ceiling, no ink): a
        # dark bar or vent along the card's edge does not read as blue ink at the card's rim
        keep, rim, rim_yellow = _gated(roi, cand, vp, smooth, gate_rows)
    if cand.gate_needed:
        # gate: the blob (dilated by one coarse pixel), at full resolution
        gate_full = cv2.resize(
            cv2.dilate(cand.label_mask, _K3), (wa * f, ha * f), interpolation=cv2.INTER_NEAREST
        )
        blob = np.zeros((r1 - r0, c1 - c0), np.uint8)
        gx, gy = ox + xa * f - c0, oy + ya * f - r0
        sx0, sy0 = max(-gx, 0), max(-gy, 0)
        sx1 = min(wa * f, blob.shape[1] - gx)
        sy1 = min(ha * f, blob.shape[0] - gy)
        blob[gy + sy0 : gy + sy1, gx + sx0 : gx + sx1] = gate_full[sy0:sy1, sx0:sx1]
    # blue, yellow, card (blue + yellow); splitting into given planes is faster than into new ones
    planes = np.empty((3,) + weights.shape[:2], np.uint8)
    if cand.leaky:
        # on the three channels at once: the band dilates each alike
        if keep is not None:
            weights = cv2.bitwise_and(weights, weights, mask=keep)
            weights = cv2.bitwise_or(weights, cv2.merge([np.zeros_like(rim), rim_yellow,
                                                         rim_yellow]))
        if blob is not None:
            weights = cv2.bitwise_and(weights, weights, mask=blob)
        # soft weights only within 2 px of each colour's 50 % contour: no noise far from edges
        band = cv2.dilate(cv2.threshold(weights, 127, 255, cv2.THRESH_BINARY)[1], _K5)
        weights = cv2.bitwise_and(weights, band)
        wb, wy, wc = cv2.split(weights, [planes[0], planes[1], planes[2]])
    else:
        # on the planes (the same bits as on the three channels, with fewer passes)
        wb, wy, wc = cv2.split(weights, [planes[0], planes[1], planes[2]])
        if cand.shade_only:
            keep, rim_yellow = _shaded_rim(roi, wc, cand, vp, smooth, gate_rows)
        if keep is not None:
            cv2.bitwise_and(wb, keep, dst=wb)
            cv2.bitwise_or(cv2.bitwise_and(wy, keep), rim_yellow, dst=wy)
            cv2.bitwise_or(cv2.bitwise_and(wc, keep), rim_yellow, dst=wc)
        if blob is not None:
            for plane in (wb, wy, wc):
                cv2.bitwise_and(plane, blob, dst=plane)
    # zeroth and first moments of blue and yellow (pixels)
    hh, ww = wb.shape
    (bm, bc, br), (ym, yc, yr) = plane_moments(planes[:2].reshape(2 * hh, ww), 2, c0, r0)
    if bm < 4.0 or ym < 4.0:
        return None
    fc, fr, bc_px, br_px = bc / bm, br / bm, yc / ym, yr / ym
    dc, dr = bc_px - fc, br_px - fr
    norm = math.hypot(dc, dr)
    if norm < 1e-6:
        return None
    # blue and yellow times the half-plane, stacked: one product, one reduction gives both
    # row moments
    halves = half_plane_mask(wb.shape, (0.5 * (fc + bc_px), 0.5 * (fr + br_px)),
                             (dc / norm, dr / norm), lo=(c0, r0), copies=2)
    (bpm, bpc, bpr), (ypm, ypc, ypr) = plane_moments(
        cv2.multiply(planes[:2].reshape(2 * hh, ww), halves, scale=1.0 / 255.0), 2, c0, r0)
    if weights_out is not None:
        weights_out.append(((r0, r1, c0, c1), wb, wy))

    # first moments in the robot frame (eq. 2): blue, yellow, blue u > 0, yellow u > 0
    sums = HalfPlaneSums.from_pixel_moments(
        ((bm, bc, br), (ym, yc, yr), (bpm, bpc, bpr), (ypm, ypc, ypr)), params)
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
    clean_outline = cand.leaky and k > 1
    card = cv2.threshold(cv2.blur(wc, (k, k)) if clean_outline else wc, 127, 255,
                         cv2.THRESH_BINARY)[1]
    if clean_outline:
        # a rim nibbled by what touches the card (specks, a bar's edge) is closed again; a
        # notch wider than 4 px, as an occluder leaves, still shows
        card = cv2.morphologyEx(card, cv2.MORPH_CLOSE, _K5)
    solidity = rect_fill = 0.0
    edge = 0.0
    shape = outline_shape(card, float(cv2.countNonZero(card)) if clean_outline else bm + ym)
    if shape is not None:
        cnt, rect, solidity, rect_fill = shape
        edge = (cnt, rect, vp.edge_tolerance_px)
    # whole: a convex, rectangular outline, or one whose points lie on four straight edges
    # (what touches the card may nibble its rim by a pixel or two; a notch cannot hide); the
    # share of points on the edges is worked out here only if the first test fails
    whole = solidity >= vp.min_solidity and rect_fill >= vp.min_rect_fill
    if not whole and solidity >= vp.min_solidity - 0.03 and isinstance(edge, tuple):
        edge = _straight_edge_share(*edge)
        whole = edge >= vp.min_edge_share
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
        _edge=edge,
    )
