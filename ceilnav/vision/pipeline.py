"""The pipeline: observe a frame, track boxes between frames, show the stages."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import cv2
import numpy as np

from ..features import feature_points, landmark_to_robot
from ..frames import robot_to_pixel
from ..robot import RobotParams
from .coarse import (
    _K3,
    _Candidate,
    _candidates,
    colour_masks,
    convert_colour,
    merge_regions,
    split_candidate,
    subsample,
    vivid_mask,
    whole_frame_candidates,
)
from .fine import _gate_rows, _measure
from .params import _DEFAULT_ROBOT, _DEFAULT_VISION, Observation, VisionParams, validate_frame

__all__ = ["observe", "Tracker", "stages", "BlobVerdict", "blob_verdicts"]


def _track_regions(prior_boxes, shape, vp: VisionParams):
    h, w = shape
    f = vp.coarse_factor
    m = vp.track_margin_px
    regions = []
    for box in prior_boxes:
        try:
            c0, r0, c1, r1 = (int(round(float(v))) for v in box)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"prior box must be (col0, row0, col1, row1), got {box!r}") from exc
        if not (c0 < c1 and r0 < r1):
            raise ValueError(f"prior box must have col0 < col1 and row0 < row1, got {box!r}")
        c0, r0 = max(c0 - m, 0), max(r0 - m, 0)
        c1, r1 = min(c1 + m, w), min(r1 + m, h)
        # align to the coarse grid so that coarse pixels sample the same columns and rows
        c0, r0 = c0 - c0 % f, r0 - r0 % f
        c1, r1 = min(c1 + (-c1) % f, w), min(r1 + (-r1) % f, h)
        if c1 - c0 >= 2 * f and r1 - r0 >= 2 * f:
            regions.append((c0, r0, c1, r1))
    return merge_regions(regions)


def observe(
    frame,
    params: RobotParams = _DEFAULT_ROBOT,
    *,
    vision: VisionParams | None = None,
    prior_boxes=None,
) -> list[Observation]:
    """Detect and measure the landmark cards in one camera frame.

    Parameters
    ----------
    frame : numpy.ndarray
        uint8 BGR image of shape ``(params.image_height_px, params.image_width_px, 3)``.
    params : RobotParams, optional
        Camera geometry (eq. 2): image size, robot origin pixel, metres per pixel.
    vision : VisionParams, optional
        Pipeline thresholds; ``VisionParams()`` by default.
    prior_boxes : sequence of (col0, row0, col1, row1), optional
        Boxes of the cards in the previous frame (``Observation.box_px``). Only
        these neighbourhoods (plus ``vision.track_margin_px``) are searched; if a
        card reaches the edge of its search region the whole frame is searched.
        An empty sequence searches the whole frame: only around the saturated
        blobs of a sample at twice ``vision.coarse_factor``, unless that sample
        is busy or a blob may run out of its neighbourhood, with the candidates
        of a search of every coarse pixel either way.

    Returns
    -------
    list of Observation
        One per landmark-like blob, sorted by distance of the landmark origin
        from the robot origin; ``[]`` when there is none.

    Raises
    ------
    ValueError
        If the frame is not a uint8 BGR image of the camera's size, or a prior box
        is malformed.

    References
    ----------
    Shih & Ku (2016), Figure 8, eqs. (2), (6)-(8).
    """
    validate_frame(frame, params)
    vp = vision if vision is not None else _DEFAULT_VISION
    return [o for o, _ in _observe(frame, params, vp, prior_boxes)]


def _observe(frame, params: RobotParams, vp: VisionParams, prior_boxes):
    """:func:`observe` on a validated frame: (observation, candidate) pairs, sorted."""
    h, w = frame.shape[:2]
    cands = None
    if prior_boxes is not None and len(prior_boxes) > 0:
        cands = []
        for region in _track_regions(prior_boxes, (h, w), vp):
            found = _candidates(frame, region, params, vp)
            at_edge = [
                c
                for c in found
                if c.touches_region
                and _touches_inner_edge(c, region, (h, w), vp)
            ]
            if at_edge or not found:
                cands = None
                break
            cands.extend(found)
    if cands is None:  # no prior boxes, or a card ran out of its region
        cands = whole_frame_candidates(frame, params, vp)
    obs = [(o, c) for o, c in (_measure_card(frame, c, params, vp) for c in cands)
           if o is not None]
    if len(obs) > 1:
        obs.sort(key=lambda oc: float(np.hypot(*oc[0].origin_robot)))
    return obs


def _measure_card(frame, cand: _Candidate, params: RobotParams, vp: VisionParams,
                  weights_out=None):
    """Measure a candidate, gating its weights when something turns out to touch it.

    A card whose ceiling ring looked quiet is measured without the colour gate
    and the rim model; if it then does not come out whole (and is not cut by
    the image border), something its ring did not show touches it (a stain's
    edge or a crack under sensor noise), so it is measured again with them.
    If it is still not whole, clutter of a nearby colour may have joined its
    blob: the blob is analysed again in the card's own hues
    (:func:`~ceilnav.vision.coarse.split_candidate`) and a whole card found
    there is kept.
    Returns (observation or None, the candidate as measured).
    """
    weights = [] if weights_out is not None else None
    o = _measure(frame, cand, params, vp, weights)
    if (o is not None and not o.complete and not cand.gated
            and cand.plausible_shape and not o.touches_border):
        cand = dataclasses.replace(cand, touched=True, shade_only=False)
        weights = [] if weights_out is not None else None
        o = _measure(frame, cand, params, vp, weights)
    if o is not None and not o.complete:
        # clutter of a nearby colour may have joined the card's blob (and may run on to the
        # image border): its own hues split it; a part is kept only if it is whole
        for part in split_candidate(frame, cand, params, vp):
            w_part = [] if weights_out is not None else None
            o_part = _measure(frame, part, params, vp, w_part)
            if o_part is not None and o_part.complete:
                o, cand, weights = o_part, part, w_part
                break
    if weights_out is not None:
        weights_out.extend(weights)
    return o, cand


def _touches_inner_edge(c: _Candidate, region, shape, vp: VisionParams) -> bool:
    """True if a candidate touches an edge of its search region that is not the frame edge."""
    f = vp.coarse_factor
    x0, y0, x1, y1 = region
    h, w = shape
    xa, ya, wa, ha = c.box_coarse
    wc, hc = (x1 - x0) // f, (y1 - y0) // f
    return bool(
        (xa == 0 and x0 > 0)
        or (ya == 0 and y0 > 0)
        or (xa + wa >= wc and x1 < w - f)
        or (ya + ha >= hc and y1 < h - f)
    )


class Tracker:
    """Carry the cards' boxes from frame to frame (the paper's tracking stage).

    With ``carry=True``, a card seen whole (no more sensor noise than the box
    filter tames, no other blob near) is carried with what the coarse stage
    measured: the next frame measures it at
    full resolution straight away, in its box moved as it moved last frame,
    with the same reference colours and illumination plane.
    That measurement is kept only if the card comes out whole, inside the box
    and with its blue and yellow masses within 3 % of the last frame's, and
    nothing new around it (on a quiet ceiling only the ceiling's colour; on a
    textured one, which the colour gate reads, no other blue or yellow);
    otherwise, and for every other card, the frame is searched around the
    previous boxes as :func:`observe` does with ``prior_boxes`` (F and B agree
    with a whole-frame search to a few thousandths of a pixel either way).

    Parameters
    ----------
    params : RobotParams, optional
        Camera geometry.
    vision : VisionParams, optional
        Pipeline thresholds.
    redetect_every : int, optional
        Search the whole frame every this many frames (7: once a second at the
        paper's 7 frames/s) so that cards entering the view are picked up.
    carry : bool, optional
        Carry quiet cards as described above (the default, and what the
        guidance's tracker does); False runs the region search on every tracked
        frame.

    Examples
    --------
    >>> tracker = Tracker()
    >>> # for frame in frames: observations = tracker.update(frame)
    """

    def __init__(
        self,
        params: RobotParams = _DEFAULT_ROBOT,
        vision: VisionParams | None = None,
        redetect_every: int = 7,
        carry: bool = True,
    ) -> None:
        if not (isinstance(redetect_every, int) and redetect_every >= 1):
            raise ValueError(f"redetect_every must be an int >= 1, got {redetect_every!r}")
        if not isinstance(carry, bool):
            raise ValueError(f"carry must be True or False, got {carry!r}")
        self.carry = carry
        self.params = params
        self.vision = vision if vision is not None else _DEFAULT_VISION
        self.redetect_every = redetect_every
        self.reset()

    def reset(self) -> None:
        """Forget the tracked boxes."""
        self.boxes: list[tuple[int, int, int, int]] = []
        self.frame_index = 0
        # per card seen whole on a quiet ceiling: (candidate, observation, card extent, motion,
        # unmixing matrix, colour gate's transforms or None)
        self._carried: list = []

    def update(self, frame) -> list[Observation]:
        """Observe one frame, searching near the previous boxes when there are any.

        Parameters
        ----------
        frame : numpy.ndarray
            uint8 BGR camera frame.

        Returns
        -------
        list of Observation
            As :func:`observe`.
        """
        validate_frame(frame, self.params)
        full = not self.boxes or self.frame_index % self.redetect_every == 0
        pairs = None if full or not self._carried else self._carry(frame)
        if pairs is None:
            pairs = [(o, c, None) for o, c in _observe(
                frame, self.params, self.vision, None if full else self.boxes)]
        if self.carry:
            self._remember(pairs)
        obs = [o for o, _, _ in pairs]
        self.boxes = [o.box_px for o in obs]
        self.frame_index += 1
        return obs

    def _remember(self, pairs) -> None:
        """Keep what the next frame may reuse: only cards seen whole, alone, under mild noise."""
        previous = [o.F_px for _, o, _, _, _, _ in self._carried]
        # a card carried on: its own unmixing and gate, worked out once
        unmixes = {id(c): (u, g) for c, _, _, _, u, g in self._carried}
        carried = []
        for o, c, ext in pairs:
            if c.leaky or c.gate_needed or not o.complete or o.touches_border:
                self._carried = []
                return
            if ext is None:  # measured by the whole coarse stage: the card's extent is its box
                ext = _card_extent(o, self.vision.box_margin_px)
            # the card's motion since the last frame: from the nearest card it showed
            steps = [o.F_px - p for p in previous]
            step = min(steps, key=lambda d: float(d @ d), default=None)
            motion = (0.0, 0.0) if step is None or float(step @ step) > 80.0 ** 2 else (
                float(step[0]), float(step[1]))
            unmix, gate = unmixes.get(id(c), (c.unmix, None))
            if gate is None and c.touched:
                gate = _gate_rows(c, self.vision)
            carried.append((c, o, ext, motion, unmix, gate))
        self._carried = carried

    def _carry(self, frame):
        """Measure the carried cards in their predicted boxes, or None to search again.

        The coarse stage (colour masks, blobs, the card's reference colours) is
        skipped: the previous frame's candidate is measured at full resolution in
        the box the card's motion predicts. None unless every card comes out
        whole, inside its box (no weight on the box's rim) and with the same
        blue and yellow masses within 3 %.
        """
        vp, params = self.vision, self.params
        f, m, pad = vp.coarse_factor, vp.box_margin_px, _CARRY_PAD_PX
        h, w = frame.shape[:2]
        out = []
        for c, prev, (e0, f0, e1, f1), (dc, dr), unmix, gate in self._carried:
            # the card's extent moved as it moved last frame, plus a margin for turning
            c0 = max(int(math.floor(e0 + dc)) - pad, 0)
            r0 = max(int(math.floor(f0 + dr)) - pad, 0)
            c1 = min(int(math.ceil(e1 + dc)) + pad, w)
            r1 = min(int(math.ceil(f1 + dr)) + pad, h)
            if c1 - c0 < 2 * m + f or r1 - r0 < 2 * m + f:
                return None
            # the box as _measure would take it from a blob of whole coarse pixels (region
            # origin + blob box +- the box margin): its far edges rounded up to coarse pixels
            c1 = min(c0 + 2 * m + f * -(-(c1 - c0 - 2 * m) // f), w)
            r1 = min(r0 + 2 * m + f * -(-(r1 - r0 - 2 * m) // f), h)
            weights = []
            o = _measure(frame, c, params, vp, weights, (c0, r0, c1, r1), unmix, gate)
            if o is None or not o.complete or o.touches_border:
                return None
            if (abs(o.n_blue - prev.n_blue) > 0.03 * prev.n_blue
                    or abs(o.n_yellow - prev.n_yellow) > 0.03 * prev.n_yellow):
                return None
            (br0, _, bc0, _), wb, wy = weights[0]
            card = cv2.bitwise_or(wb, wy)
            # the card's weight spans its bounding rectangle: within 2 px of the box's edges it
            # reaches the box's rim and may be cut
            x, y, bwx, bhx = cv2.boundingRect(card)
            hb, wbx = card.shape
            if bwx > 0 and (x < 2 or y < 2 or x + bwx > wbx - 2 or y + bhx > hb - 2):
                return None
            if c.touched:  # the gate keeps bars and seams out; no other colour may come near
                if not _no_other_colour(frame, (bc0, br0), card, c, vp):
                    return None
            elif not _quiet_around(frame, (bc0, br0), card, c.ref_bgr[:, 2], f):
                return None  # something other than the ceiling came near the card
            out.append((o, c, (bc0 + x, br0 + y, bc0 + x + bwx, br0 + y + bhx)))
        if len(out) > 1:
            out.sort(key=lambda oc: float(np.hypot(*oc[0].origin_robot)))
        return out


def _quiet_around(frame, lo, card, ceiling_bgr, f: int) -> bool:
    """True if the box around a carried card shows only its ceiling colour outside the card.

    Sampled every ``f`` pixels like the coarse stage (a seam, bar or speck big
    enough to matter covers several samples); the card's weight, grown by one
    sample, is excluded, and the tolerance is the coarse stage's ceiling ring's
    (20 % + 8 grey levels).
    """
    h, w = card.shape
    c0, r0 = lo
    sub = subsample(frame, (r0, r0 + h), (c0, c0 + w), f)
    ref = ceiling_bgr.tolist()
    ceiling = cv2.inRange(sub, tuple(max(0.8 * v - 8.0, 0.0) for v in ref),
                          tuple(min(1.2 * v + 8.0, 255.0) for v in ref))
    near_card = cv2.dilate(np.ascontiguousarray(card[::f, ::f]), _K3)
    return cv2.countNonZero(cv2.bitwise_or(ceiling, near_card)) == ceiling.size


def _no_other_colour(frame, lo, card, cand: _Candidate, vp: VisionParams) -> bool:
    """True if the box around a carried, gated card holds no blue or yellow but the card's.

    For a card on a textured ceiling, which the colour gate reads whatever bar,
    seam or speckle touches it: sampled every ``coarse_factor`` pixels like the
    coarse stage, with its colour masks and saturation bound, outside the
    card's weight grown by one sample. The pixels as saturated and bright as
    the masks ask, of any hue, are counted first: where there are none outside
    the card (a grey ceiling's texture, bars and seams), there is no blue or
    yellow either, and the masks are not made.
    """
    h, w = card.shape
    c0, r0 = lo
    f = vp.coarse_factor
    sub = subsample(frame, (r0, r0 + h), (c0, c0 + w), f)
    hsv = convert_colour(sub, cv2.COLOR_BGR2HSV)
    near_card = cv2.dilate(np.ascontiguousarray(card[::f, ::f]), _K3)
    vivid = vivid_mask(hsv, vp, cand.saturation_lo)
    if cv2.countNonZero(cv2.subtract(vivid, near_card, dst=vivid)) == 0:
        return True
    blue, yellow = colour_masks(hsv, vp, cand.saturation_lo)
    colour = cv2.bitwise_or(blue, yellow, dst=blue)
    return cv2.countNonZero(cv2.subtract(colour, near_card, dst=colour)) == 0


#: Margin (px) around a carried card's predicted extent: what a turn of the robot moves its
#: corners between frames beyond the motion of its centre.
_CARRY_PAD_PX = 12


def _card_extent(o: Observation, m: int) -> tuple[int, int, int, int]:
    """(c0, r0, c1, r1) around a card measured by the whole pipeline: its box minus the margin."""
    c0, r0, c1, r1 = o.box_px
    return (c0 + m, r0 + m, c1 - m, r1 - m)


def _analyse_whole_frame(frame, params: RobotParams, vision: VisionParams | None):
    """Validate the frame and run blob analysis on all of it, keeping the rejected blobs."""
    validate_frame(frame, params)
    vp = vision if vision is not None else _DEFAULT_VISION
    h, w = frame.shape[:2]
    f = vp.coarse_factor
    cands, rejected, coarse = _candidates(frame, (0, 0, w - w % f, h - h % f), params, vp,
                                          keep_rejected=True)
    return vp, cands, rejected, coarse


@dataclass(frozen=True)
class BlobVerdict:
    """What blob analysis decided about one coloured blob of a frame.

    Attributes
    ----------
    box_px : tuple of int
        ``(c0, r0, c1, r1)``: the blob's box in full-resolution pixels.
    verdict : str
        ``"card"`` (a whole card), ``"incomplete"`` (a card candidate that is
        not seen whole) or the reason the blob was rejected: ``"area"``,
        ``"one colour"``, ``"blue fraction"`` or ``"blue on rim"``.
    """

    box_px: tuple[int, int, int, int]
    verdict: str

    @property
    def rejected(self) -> bool:
        """True when the blob is not a card candidate at all."""
        return self.verdict not in ("card", "incomplete")


def blob_verdicts(
    frame, params: RobotParams = _DEFAULT_ROBOT, vision: VisionParams | None = None
) -> tuple[BlobVerdict, ...]:
    """Every blob of the frame with blob analysis's verdict (step 4 of Figure 8).

    The same decisions as :func:`observe` on the whole frame, for display and
    diagnosis: :func:`ceilnav.figures.landmarks.plot_stages` writes the reasons
    beside the boxes.

    Parameters
    ----------
    frame : numpy.ndarray
        uint8 BGR camera frame.
    params : RobotParams, optional
    vision : VisionParams, optional

    Returns
    -------
    tuple of BlobVerdict
        Rejected blobs first (in contour order), then the card candidates.

    Raises
    ------
    ValueError
        As :func:`validate_frame`.
    """
    vp, cands, rejected, _ = _analyse_whole_frame(frame, params, vision)
    f = vp.coarse_factor
    out = [BlobVerdict((x * f, y * f, (x + bw) * f, (y + bh) * f), reason)
           for (x, y, bw, bh), reason in rejected]
    for c in cands:
        o, _ = _measure_card(frame, c, params, vp)
        if o is not None:
            out.append(BlobVerdict(tuple(int(v) for v in o.box_px),
                                   "card" if o.complete else "incomplete"))
    return tuple(out)


def stages(
    frame, params: RobotParams = _DEFAULT_ROBOT, vision: VisionParams | None = None,
    captions: bool = True,
) -> dict[str, np.ndarray]:
    """The intermediate images of the pipeline, for display (Figure 8).

    Parameters
    ----------
    frame : numpy.ndarray
        uint8 BGR camera frame.
    params : RobotParams, optional
        Camera geometry.
    vision : VisionParams, optional
        Pipeline thresholds.
    captions : bool
        Write each rejected blob's reason above its box in ``"blobs"`` (small
        OpenCV text; a figure may instead draw :func:`blob_verdicts` itself).

    Returns
    -------
    dict of str to numpy.ndarray
        In pipeline order: ``"input"`` (BGR), ``"hsv"`` (the coarse HSV image
        shown as BGR of its channels H, S, V), ``"equalised"`` (BGR with V
        equalised inside each card box), ``"blue"`` and ``"yellow"`` (coarse
        colour masks), ``"filtered"`` (coarse blobs: filled external contours),
        ``"blobs"`` (BGR with accepted boxes in green and rejected blobs in red),
        ``"weights_blue"`` and ``"weights_yellow"`` (full-resolution soft weights,
        0-255) and ``"tracking"`` (BGR with F, B, the u-axis and the feature
        points drawn).

    Raises
    ------
    ValueError
        As :func:`validate_frame`.
    """
    vp, cands, rejected, (_, hsv, blue, yellow, card) = _analyse_whole_frame(
        frame, params, vision)
    h, w = frame.shape[:2]
    f = vp.coarse_factor
    contours, _ = cv2.findContours(card, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    filled = np.zeros_like(card)
    cv2.drawContours(filled, contours, -1, 255, -1)
    weights = []
    obs = [o for o, _ in (_measure_card(frame, c, params, vp, weights) for c in cands)
           if o is not None]
    equalised = frame.copy()
    wb_full = np.zeros((h, w), np.uint8)
    wy_full = np.zeros((h, w), np.uint8)
    for (r0, r1, c0, c1), wb, wy in weights:
        box_hsv = cv2.cvtColor(frame[r0:r1, c0:c1], cv2.COLOR_BGR2HSV)
        box_hsv[:, :, 2] = cv2.equalizeHist(np.ascontiguousarray(box_hsv[:, :, 2]))
        equalised[r0:r1, c0:c1] = cv2.cvtColor(box_hsv, cv2.COLOR_HSV2BGR)
        wb_full[r0:r1, c0:c1] = np.maximum(wb_full[r0:r1, c0:c1], wb)
        wy_full[r0:r1, c0:c1] = np.maximum(wy_full[r0:r1, c0:c1], wy)
    blobs = frame.copy()
    for (x, y, bw, bh), reason in rejected:
        p0, p1 = (x * f, y * f), ((x + bw) * f, (y + bh) * f)
        cv2.rectangle(blobs, p0, p1, (0, 0, 255), 2)
        if captions:
            cv2.putText(blobs, reason, (p0[0], max(p0[1] - 4, 12)), 0, 0.45, (0, 0, 255), 1)
    tracking = frame.copy()
    for o in obs:
        c0, r0, c1, r1 = o.box_px
        colour = (0, 200, 0) if o.complete else (0, 140, 255)
        cv2.rectangle(blobs, (c0, r0), (c1, r1), colour, 2)
        cv2.rectangle(tracking, (c0, r0), (c1, r1), colour, 1)
        fpx, bpx = o.F_px, o.B_px
        cv2.arrowedLine(tracking, _ipt(fpx), _ipt(bpx), (0, 0, 255), 2, cv2.LINE_AA, 0, 0.3)
        cv2.circle(tracking, _ipt(fpx), 4, (255, 0, 0), -1, cv2.LINE_AA)
        cv2.circle(tracking, _ipt(bpx), 4, (0, 255, 255), -1, cv2.LINE_AA)
        fp = feature_points(o)
        pts_px = robot_to_pixel(landmark_to_robot(fp.points, fp.origin, fp.alpha_rad), params)
        for i, p in enumerate(pts_px):
            col = (255, 0, 0) if i % 2 == 0 else (0, 160, 255)
            cv2.circle(tracking, _ipt(p), 6 if i == 0 else 3, col, 2 if i == 0 else -1, cv2.LINE_AA)
    hsv_show = hsv.copy()
    hsv_show[:, :, 0] = (hsv[:, :, 0].astype(np.uint16) * 255 // 180).astype(np.uint8)
    return {
        "input": frame.copy(),
        "hsv": hsv_show,
        "equalised": equalised,
        "blue": blue,
        "yellow": yellow,
        "filtered": filled,
        "blobs": blobs,
        "weights_blue": wb_full,
        "weights_yellow": wy_full,
        "tracking": tracking,
    }


def _ipt(p) -> tuple[int, int]:
    return int(round(float(p[0]))), int(round(float(p[1])))
