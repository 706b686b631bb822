"""The lean whole-frame search: the whole search's candidates, found around the coloured blobs.

:func:`ceilnav.vision.coarse._lean_candidates` searches only the neighbourhoods
of what a half-scale sample shows saturated. Its claim is exactness: where it
answers, it gives the candidates of the whole coarse search (same blobs, same
reference colours, same decisions), and where a region could cut a blob it
gives up (None) and the whole frame is searched.
"""

import cv2
import numpy as np
import pytest

from ceilnav.camera import REALISTIC_CAMERA
from ceilnav.ceilings import CLUTTER_GENERATORS, GENERATORS, tile_grid, touching_views, views
from ceilnav.ceilings.survey import _render
from ceilnav.experiments.bench import _frames
from ceilnav.robot import RobotParams
from ceilnav.vision import VisionParams, observe
from ceilnav.vision.coarse import _candidates, _lean_candidates, _saturation_bound
from ceilnav.vision.pipeline import _measure_card

P = RobotParams()
VP = VisionParams()
FULL = (0, 0, 800, 480)


def _key(c, f: int = VP.coarse_factor):
    """A candidate's blob in frame pixels, for pairing the two searches' candidates."""
    x, y, w, h = c.blob_box
    ox, oy = c.region_origin
    return (ox + x * f, oy + y * f, w * f, h * f)


def _same(a, b) -> bool:
    """Two candidates of the same blob agree in everything the measurement reads."""
    return (
        _key(a) == _key(b)
        and np.array_equal(a.label_mask, b.label_mask)
        and np.array_equal(a.ref_bgr, b.ref_bgr)
        and (a.gain_plane is None) == (b.gain_plane is None)
        and (a.gain_plane is None or np.array_equal(a.gain_plane, b.gain_plane))
        and (a.unmix is None) == (b.unmix is None)
        and (a.unmix is None or np.array_equal(a.unmix, b.unmix))
        and all(getattr(a, k) == getattr(b, k) for k in (
            "gate_needed", "noisy", "leaky", "plausible_shape", "saturation_lo", "card_noise",
            "touched", "hues", "noise_shift_px", "shade_only"))
    )


def _scenes():
    """Frames of every ceiling generator and clutter ceiling (whole, half-seen and bare
    views), clean and as a real camera gives them, and the bench's frames."""
    frames = []
    for name, gen in list(GENERATORS.items()) + list(CLUTTER_GENERATORS.items()):
        ceiling = gen(np.random.default_rng(3))
        vs = (views(ceiling, np.random.default_rng(3), 2, n_half=1, n_bare=1)
              if name in GENERATORS else touching_views(ceiling, np.random.default_rng(3), 2,
                                                        n_bare=1))
        for degradation in (None, REALISTIC_CAMERA):
            frames += [(name, _render(ceiling, v, P, degradation)) for v in vs]
    for ceiling in (None, tile_grid(np.random.default_rng(0))):
        for degradation in (None, REALISTIC_CAMERA):
            ours = _frames(4, np.random.default_rng(2), P, degradation, ceiling)[0]
            frames += [("bench", f) for f in ours]
    return frames


SCENES = _scenes()


def test_the_lean_search_gives_the_whole_searchs_candidates_or_gives_up():
    lean_frames = 0
    for name, frame in SCENES:
        lean = _lean_candidates(frame, P, VP)
        if lean is None:
            continue
        lean_frames += 1
        whole = _candidates(frame, FULL, P, VP)
        assert sorted(map(_key, lean)) == sorted(map(_key, whole)), name
        for a in lean:
            (b,) = [b for b in whole if _key(b) == _key(a)]
            assert _same(a, b), name
    # not a vacuous pass: the lean search answers on every frame of the bench's ceilings and
    # on 68 of the 120 (docs/performance.md; a speckled, textured or cluttered frame is
    # searched whole)
    assert (lean_frames, len(SCENES)) == (68, 120)
    assert all(_lean_candidates(f, P, VP) is not None for n, f in SCENES
               if n in ("bench", "tile grid, light bars"))


@pytest.mark.parametrize("coarse_factor", [3, 8])
def test_the_lean_search_is_exact_at_other_coarse_factors(coarse_factor):
    # the frame's width is not a multiple of 3 or of the sample's 6: the sample is still every
    # second coarse pixel
    vp = VisionParams(coarse_factor=coarse_factor)
    f = coarse_factor
    answered = 0
    for name, frame in SCENES[::6]:
        lean = _lean_candidates(frame, P, vp)
        if lean is None:
            continue
        answered += 1
        h, w = frame.shape[:2]
        whole = _candidates(frame, (0, 0, w - w % f, h - h % f), P, vp)
        assert sorted(_key(c, f) for c in lean) == sorted(_key(c, f) for c in whole), name
        for a in lean:
            (b,) = [b for b in whole if _key(b, f) == _key(a, f)]
            assert np.array_equal(a.ref_bgr, b.ref_bgr) and np.array_equal(a.label_mask,
                                                                           b.label_mask), name
            assert (a.noisy, a.touched, a.gate_needed) == (b.noisy, b.touched, b.gate_needed)
    assert answered >= 0.4 * len(SCENES[::6])


def test_observe_gives_what_the_whole_search_gives():
    for name, frame in SCENES:
        whole = [o for o, _ in (_measure_card(frame, c, P, VP)
                                for c in _candidates(frame, FULL, P, VP)) if o is not None]
        whole.sort(key=lambda o: float(np.hypot(*o.origin_robot)))
        got = observe(frame, P)
        assert len(got) == len(whole), name
        for a, b in zip(got, whole, strict=True):
            assert np.array_equal(a.F_px, b.F_px) and np.array_equal(a.B_px, b.B_px), name
            assert (a.complete, a.box_px, a.n_blue, a.n_yellow) == (
                b.complete, b.box_px, b.n_blue, b.n_yellow), name


def _bench_frame():
    return _frames(1, np.random.default_rng(2), P, None, None)[0][0].copy()


def test_a_line_the_half_scale_sample_misses_makes_the_lean_search_give_up():
    frame = _bench_frame()
    (o,) = observe(frame, P)
    # a yellow line two pixels high on coarse rows the half-scale sample skips (rows 4-5 mod 8),
    # from the card to the frame's edge: at coarse scale it joins the card's blob and runs out
    # of every region the sample suggests
    r = int(o.B_px[1]) // 8 * 8 + 4
    c = int(o.B_px[0])
    frame[r:r + 2, c:] = (62, 206, 232)
    assert _lean_candidates(frame, P, VP) is None
    whole = [m for m, _ in (_measure_card(frame, k, P, VP)
                            for k in _candidates(frame, FULL, P, VP)) if m is not None]
    got = observe(frame, P)
    assert [g.box_px for g in got] == [w.box_px for w in whole]


@pytest.mark.parametrize("what", ["many blobs", "much of the frame"])
def test_a_busy_frame_is_searched_whole(what):
    frame = _bench_frame()
    if what == "many blobs":  # eight saturated squares of two half-scale samples and more
        for k in range(8):
            c0 = 40 + 90 * k
            cv2.rectangle(frame, (c0, 420), (c0 + 20, 440), (40, 120, 220), -1)
    else:  # a saturated poster across half the frame
        cv2.rectangle(frame, (0, 0), (799, 200), (40, 40, 220), -1)
    assert _lean_candidates(frame, P, VP) is None


def test_the_saturation_bound_is_the_half_scale_samples():
    for _, frame in SCENES[::7]:
        small = cv2.resize(frame, (200, 120), interpolation=cv2.INTER_NEAREST)
        hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
        half = cv2.cvtColor(np.ascontiguousarray(small[::2, ::2]), cv2.COLOR_BGR2HSV)
        assert _saturation_bound(hsv, VP) == _saturation_bound(half, VP, sampled=True)


@pytest.mark.parametrize("code", [cv2.COLOR_BGR2HSV, cv2.COLOR_BGR2GRAY])
def test_colours_converted_as_one_row_are_cvtcolors(code):
    from ceilnav.vision.coarse import convert_colour

    rng = np.random.default_rng(4)
    for h, w in ((62, 58), (1, 1), (7, 63), (31, 64), (60, 100), (120, 200)):
        image = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
        assert np.array_equal(convert_colour(image, code), cv2.cvtColor(image, code))
    grey = rng.integers(0, 256, (62, 58), dtype=np.uint8)  # a one-channel image too
    assert np.array_equal(convert_colour(grey, cv2.COLOR_GRAY2BGR),
                          cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR))
    big = rng.integers(0, 256, (90, 150, 3), dtype=np.uint8)
    view = big[5:67:2, 3:61]  # a strided crop, as a frame's box is
    expected = cv2.cvtColor(np.ascontiguousarray(view), code)
    assert np.array_equal(convert_colour(view, code), expected)


def test_what_the_lean_search_cannot_see_is_no_card():
    # a yellow line with a little blue on the frame's last coarse row (rows 476-479), which
    # the half-scale sample skips: the whole search may take it for a candidate, never for a
    # card that can be whole, and the card is found either way
    frame = _bench_frame()
    frame[476:480, 100:400] = (62, 206, 232)
    frame[476:480, 200:212] = (188, 92, 38)
    lean = _lean_candidates(frame, P, VP)
    whole = _candidates(frame, FULL, P, VP)
    assert lean is not None
    missed = [c for c in whole if _key(c) not in set(map(_key, lean))]
    assert len(missed) == 1 and not missed[0].plausible_shape
    assert [c for c in lean if c.plausible_shape] == lean and len(lean) == 1
