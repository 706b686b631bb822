import math
import types

import cv2
import numpy as np
import pytest

from ceilnav.camera import CeilingCamera, Degradation, Disc, Rectangle, SceneColours, Stripe
from ceilnav.features import feature_points
from ceilnav.frames import pixel_to_robot, robot_to_pixel, world_to_robot
from ceilnav.landmarks import SYMBOLS, Landmark
from ceilnav.recognition import default_table
from ceilnav.robot import RobotParams
from ceilnav.vision import Observation, Tracker, VisionParams, observe, stages

BLUE = (188, 92, 38)
YELLOW = (62, 206, 232)
CEILING = (196, 200, 203)


# -- frames drawn in the test with cv2 -------------------------------------------------
def drawn_frame(cards, ss=4, shape=(480, 800)):
    """Anti-aliased frame of yellow cards with a blue glyph, and the true centres (px).

    cards: list of (centre (c, r), width_px, height_px, angle_deg, glyph). The glyph is
    drawn with cv2.putText in the upper part of the card. Returns (frame, [(F, B), ...]).
    """
    h, w = shape
    labels = np.zeros((h * ss, w * ss), np.uint8)
    truths = []
    for (c, r), cw, ch, ang, glyph in cards:
        canvas = np.ones((ch * ss, cw * ss), np.uint8)
        scale = 3.0 * ss * cw / 120.0
        cv2.putText(canvas, glyph, (int(0.15 * cw * ss), int(0.55 * ch * ss)),
                    cv2.FONT_HERSHEY_SIMPLEX, scale, 2, int(3 * scale))
        m = cv2.getRotationMatrix2D((cw * ss / 2 - 0.5, ch * ss / 2 - 0.5), ang, 1.0)
        m[:, 2] += np.array([(c + 0.5) * ss - 0.5, (r + 0.5) * ss - 0.5]) - np.array(
            [cw * ss / 2 - 0.5, ch * ss / 2 - 0.5]
        )
        one = cv2.warpAffine(canvas, m, (w * ss, h * ss), flags=cv2.INTER_NEAREST)
        labels = np.maximum(labels, one)
        rows, cols = np.nonzero(one == 2)
        F = np.array([cols.mean(), rows.mean()])
        rows, cols = np.nonzero(one == 1)
        B = np.array([cols.mean(), rows.mean()])
        truths.append(((F + 0.5) / ss - 0.5, (B + 0.5) / ss - 0.5))
    lut = np.array([CEILING, YELLOW, BLUE] + [(0, 0, 0)] * 253, np.uint8)
    big = lut[labels]
    return cv2.resize(big, (w, h), interpolation=cv2.INTER_AREA), truths


def camera_truth(lm, pose, params=None):
    params = params if params is not None else RobotParams()
    F = robot_to_pixel(world_to_robot(lm.F_world, pose), params)
    B = robot_to_pixel(world_to_robot(lm.B_world, pose), params)
    return F, B


def angle_err_deg(a, b):
    return abs(math.degrees(math.remainder(a - b, 2 * math.pi)))


def alpha_px(F, B):
    # eq. (7) in the robot frame from pixel points (rows flip)
    return math.atan2(-(B[1] - F[1]), B[0] - F[0])


# -- input validation ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "frame, match",
    [
        (None, "None"),
        ([[1, 2, 3]], "numpy array"),
        (np.zeros((0, 800, 3), np.uint8), "empty"),
        (np.zeros((480, 800), np.uint8), "3 dimensions"),
        (np.zeros((480, 800, 4), np.uint8), "3 channels"),
        (np.zeros((480, 800, 3), np.float32), "uint8"),
        (np.zeros((240, 400, 3), np.uint8), r"\(480, 800, 3\)"),
    ],
)
def test_bad_frames_raise_value_error(frame, match):
    with pytest.raises(ValueError, match=match):
        observe(frame)
    with pytest.raises(ValueError, match=match):
        stages(frame)


def test_bad_params_and_prior_boxes():
    frame = np.full((480, 800, 3), CEILING, np.uint8)
    with pytest.raises(ValueError, match="prior box"):
        observe(frame, prior_boxes=[(10, 10, 5, 20)])
    with pytest.raises(ValueError, match="prior box"):
        observe(frame, prior_boxes=[("a", 1, 2, 3)])
    with pytest.raises(ValueError, match="coarse_factor"):
        VisionParams(coarse_factor=0)
    with pytest.raises(ValueError, match="noisy_smooth_px"):
        VisionParams(noisy_smooth_px=0)
    with pytest.raises(ValueError, match="outline_smooth_px"):
        VisionParams(outline_smooth_px=2.5)
    with pytest.raises(ValueError, match="redetect_every"):
        Tracker(redetect_every=0)


def test_no_landmark_gives_empty_list():
    rng = np.random.default_rng(0)
    plain = np.full((480, 800, 3), CEILING, np.uint8)
    assert observe(plain) == []
    noisy = np.clip(plain + rng.normal(0, 12, plain.shape), 0, 255).astype(np.uint8)
    assert observe(noisy) == []
    assert observe(np.zeros((480, 800, 3), np.uint8)) == []


# -- accuracy ---------------------------------------------------------------------------
def test_drawn_card_sub_pixel():
    frame, truths = drawn_frame([((420, 230), 140, 190, 33.0, "7")])
    obs = observe(frame)
    assert len(obs) == 1
    o = obs[0]
    F, B = truths[0]
    assert isinstance(o, Observation) and o.complete and not o.touches_border
    assert np.hypot(*(o.F_px - F)) < 0.3
    assert np.hypot(*(o.B_px - B)) < 0.3
    assert angle_err_deg(o.alpha_rad, alpha_px(F, B)) < 0.5
    np.testing.assert_allclose(o.F, pixel_to_robot(o.F_px))
    np.testing.assert_allclose(o.B, pixel_to_robot(o.B_px))
    c0, r0, c1, r1 = o.box_px
    assert c0 <= F[0] <= c1 and r0 <= F[1] <= r1


@pytest.mark.parametrize(
    "symbol, phi, pose",
    [
        ("7", 0.0, (0.0, 0.0, 0.0)),
        ("A", 1.0, (0.05, -0.03, 0.7)),
        ("Q", -2.2, (-0.12, 0.06, 2.9)),
        ("0", 2.5, (0.1, 0.0, -1.3)),
        ("W", -0.4, (-0.2, -0.08, -2.4)),
    ],
)
def test_camera_frames_accuracy(symbol, phi, pose):
    lm = Landmark(symbol, 0.01, -0.02, phi)
    cam = CeilingCamera([lm])
    assert cam.landmarks_in_view(pose, margin_px=3) == [lm]
    frame = cam.capture(pose)
    obs = observe(frame)
    assert len(obs) == 1 and obs[0].complete
    o = obs[0]
    F, B = camera_truth(lm, pose)
    assert np.hypot(*(o.F_px - F)) < 1.0
    assert np.hypot(*(o.B_px - B)) < 1.0
    # against the card as rendered (the image's own truth): the 0.5 deg requirement
    Fr, Br = rendered_truth(lm, pose)
    assert angle_err_deg(o.alpha_rad, alpha_px(Fr, Br)) < 0.5
    # against the design's analytic F, B (eq. 7: alpha = phi - theta): the camera
    # resamples the design's own fine raster, so the same 0.5 deg holds
    assert angle_err_deg(o.alpha_rad, alpha_px(F, B)) < 0.5
    assert angle_err_deg(o.alpha_rad, phi - pose[2]) < 0.5
    np.testing.assert_allclose(feature_points(o).origin, o.origin_robot)


def rendered_truth(lm, pose, params=None):
    """F and B (pixels) of the card exactly as the camera renders it (its texture raster)."""
    params = params if params is not None else RobotParams()
    k = 1.0 / params.metres_per_pixel
    card, blue = lm.design.render_coverage(lm.symbol, k, 4, pad_px=2)
    yellow = card - blue
    rows, cols = np.indices(card.shape)
    h, w = card.shape
    x = (cols + 0.5 - w / 2) / k
    y = (h / 2 - rows - 0.5) / k

    def centre(m):
        return np.array([(x * m).sum(), (y * m).sum()]) / m.sum()

    out = []
    for m in (blue, yellow):
        p_world = lm.card_to_world(centre(m))
        out.append(robot_to_pixel(world_to_robot(p_world, pose), params))
    return out


def test_all_symbols_against_the_rendered_truth():
    rng = np.random.default_rng(21)
    f_err, a_err = [], []
    for s in SYMBOLS:
        lm = Landmark(s, 0.0, 0.0, rng.uniform(-np.pi, np.pi))
        cam = CeilingCamera([lm])
        pose = (rng.uniform(-0.1, 0.1), rng.uniform(-0.05, 0.05), rng.uniform(-np.pi, np.pi))
        assert cam.landmarks_in_view(pose, margin_px=3)
        o = observe(cam.capture(pose))[0]
        F, B = rendered_truth(lm, pose)
        f_err += [np.hypot(*(o.F_px - F)), np.hypot(*(o.B_px - B))]
        a_err.append(angle_err_deg(o.alpha_rad, alpha_px(F, B)))
    assert max(f_err) < 0.15
    assert max(a_err) < 0.3


def test_two_landmarks_give_two_observations():
    lms = [Landmark("3", -0.2, 0.0, 0.4), Landmark("K", 0.22, 0.03, -1.9)]
    pose = (0.0, 0.0, 0.2)
    obs = observe(CeilingCamera(lms).capture(pose))
    assert len(obs) == 2
    assert all(o.complete for o in obs)
    for lm in lms:
        F, _ = camera_truth(lm, pose)
        assert min(np.hypot(*(o.F_px - F)) for o in obs) < 1.0


def test_drawn_cards_two_and_touching_border():
    frame, truths = drawn_frame(
        [((200, 240), 120, 170, -20.0, "K"), ((560, 250), 120, 170, 75.0, "2")]
    )
    obs = observe(frame)
    assert len(obs) == 2
    for F, _ in truths:
        assert min(np.hypot(*(o.F_px - F)) for o in obs) < 0.3


def test_card_cut_by_the_border_is_incomplete():
    lm = Landmark("5", 0.0, 0.0, 0.3)
    pose = (-0.44, 0.0, 0.0)  # card at the right edge, partly outside the image
    frame = CeilingCamera([lm]).capture(pose)
    obs = observe(frame)
    assert len(obs) == 1
    assert obs[0].touches_border and not obs[0].complete


def test_distractors_are_not_reported():
    distractors = [
        Rectangle(-0.3, 0.15, 0.12, 0.08, 0.3, BLUE),  # blue poster
        Disc(0.3, -0.15, 0.07, YELLOW),  # yellow lamp
        Stripe(-0.45, -0.25, 0.45, -0.2, 0.02, BLUE),  # blue cable
        Rectangle(0.3, 0.15, 0.1, 0.1, 0.0, YELLOW),  # yellow next to blue, not inside
        Rectangle(0.3, 0.15 + 0.09, 0.1, 0.08, 0.0, BLUE),
    ]
    frame = CeilingCamera([], distractors=distractors).capture((0.0, 0.0, 0.0))
    assert [o for o in observe(frame) if o.complete] == []
    lm = Landmark("8", -0.02, -0.01, 1.1)
    frame = CeilingCamera([lm], distractors=distractors).capture((0.0, 0.0, 0.0))
    complete = [o for o in observe(frame) if o.complete]
    assert len(complete) == 1
    F, _ = camera_truth(lm, (0.0, 0.0, 0.0))
    assert np.hypot(*(complete[0].F_px - F)) < 1.0


def test_partly_hidden_card_is_incomplete():
    lm = Landmark("E", 0.0, 0.0, 0.0)
    corners = lm.corners_world()
    c = corners[2]
    hide = Rectangle(c[0], c[1], 0.12, 0.12, 0.4, CEILING)
    frame = CeilingCamera([lm], occluders=[hide]).capture((0.0, 0.0, 0.0))
    obs = observe(frame)
    assert len(obs) == 1 and not obs[0].complete and not obs[0].touches_border


DEGRADATIONS = {
    "dark_gradient": Degradation(gain=0.5, gradient=0.8, gradient_angle_rad=0.7),
    "bright_gradient": Degradation(gain=1.5, gradient=0.6, gradient_angle_rad=2.0),
    "noise": Degradation(noise_sigma=10.0),
    "defocus": Degradation(defocus_sigma_px=1.5),
    "motion": Degradation(motion_blur_px=5.0, motion_blur_angle_rad=0.4),
    "cast": Degradation(colour_cast=(0.8, 1.0, 1.2)),
    "bayer": Degradation(bayer=True),
    "combined": Degradation(noise_sigma=6.0, gain=0.6, gradient=0.5, defocus_sigma_px=1.0,
                            colour_cast=(0.9, 1.0, 1.1), bayer=True),
}


@pytest.mark.parametrize("name", sorted(DEGRADATIONS))
def test_robust_to_degradations(name):
    rng = np.random.default_rng(11)
    lm = Landmark("R", 0.0, 0.0, 0.6)
    pose = (0.08, -0.04, -0.9)
    frame = CeilingCamera([lm]).capture(pose, DEGRADATIONS[name], rng=rng)
    obs = observe(frame)
    assert len(obs) == 1 and obs[0].complete
    F, B = camera_truth(lm, pose)
    assert np.hypot(*(obs[0].F_px - F)) < 1.0
    assert np.hypot(*(obs[0].B_px - B)) < 1.0


def test_stages_show_every_step():
    lm = Landmark("4", 0.0, 0.0, 0.5)
    frame = CeilingCamera([lm], distractors=[Disc(0.3, 0.15, 0.05, YELLOW)]).capture(
        (0.02, 0.0, 0.3)
    )
    st = stages(frame)
    assert list(st) == [
        "input", "hsv", "equalised", "blue", "yellow", "filtered", "blobs",
        "weights_blue", "weights_yellow", "tracking",
    ]
    for key in ("input", "equalised", "blobs", "tracking"):
        assert st[key].shape == frame.shape and st[key].dtype == np.uint8
    for key in ("blue", "yellow", "filtered"):
        assert st[key].shape == (120, 200)
    assert st["weights_blue"].shape == (480, 800)
    # the soft blue weights are centred on F
    o = observe(frame)[0]
    w = st["weights_blue"].astype(float)
    rows, cols = np.indices(w.shape)
    centre = np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum()
    assert np.hypot(*(centre - o.F_px)) < 0.05
    assert st["yellow"].any() and st["blue"].any()


@pytest.mark.parametrize("carry", [True, False])
def test_tracker_follows_a_moving_card_like_full_search(carry):
    lm = Landmark("7", 0.0, 0.0, 0.3)
    cam = CeilingCamera([lm])
    tracker = Tracker(redetect_every=100, carry=carry)
    for k in range(8):
        pose = (-0.1 + 0.012 * k, 0.01 * k, 0.05 * k)
        frame = cam.capture(pose)
        tracked = tracker.update(frame)
        full = observe(frame)
        assert len(tracked) == len(full) == 1
        # the same up to the scene-adaptive saturation bound (region vs whole frame)
        np.testing.assert_allclose(tracked[0].F_px, full[0].F_px, atol=0.02)
        np.testing.assert_allclose(tracked[0].B_px, full[0].B_px, atol=0.02)
    assert len(tracker.boxes) == 1
    # a jump out of the tracked box falls back to the full frame
    frame = cam.capture((0.3, -0.1, 0.0))
    assert len(tracker.update(frame)) == 1
    tracker.reset()
    assert tracker.boxes == []


def test_tracker_carries_a_quiet_card_and_falls_back_when_it_changes():
    # a card seen whole on the plain ceiling skips the coarse stage on the next frames (its
    # reference colours carried), with F and B as a whole-frame search finds them
    grey = SceneColours(ceiling_bgr=(95.0, 95.0, 95.0))
    cam = CeilingCamera([Landmark("K", 0.0, 0.0, -0.4)], colours=grey)
    tracker = Tracker(redetect_every=100, carry=True)
    carried = 0
    for k in range(6):
        frame = cam.capture((-0.08 + 0.01 * k, 0.02 - 0.005 * k, 0.03 * k))
        tracked, full = tracker.update(frame), observe(frame)
        carried += bool(tracker._carried)
        assert len(tracked) == len(full) == 1 and tracked[0].complete
        np.testing.assert_allclose(tracked[0].F_px, full[0].F_px, atol=0.02)
        np.testing.assert_allclose(tracked[0].B_px, full[0].B_px, atol=0.02)
    assert carried == 6
    # a light or dark seam laid across the card: no longer quiet, so searched again; the card
    # is then carried on with the colour gate that reads it beside the seam, and measured
    # like a whole-frame search on the next frames, with the seam or without it
    for shade in (200.0, 30.0):
        seam = [Stripe(-0.6, 0.0, 0.6, 0.0, 0.012, (shade, shade, shade))]
        seamed = CeilingCamera([Landmark("K", 0.0, 0.0, -0.4)], colours=grey, distractors=seam)
        for frame in (seamed.capture((-0.03, -0.005, 0.15)), seamed.capture((-0.025, 0.0, 0.16)),
                      cam.capture((-0.03, -0.005, 0.15))):
            tracked, full = tracker.update(frame), observe(frame)
            assert len(tracked) == len(full) == 1 and tracked[0].complete
            np.testing.assert_allclose(tracked[0].F_px, full[0].F_px, atol=0.02)
            np.testing.assert_allclose(tracked[0].B_px, full[0].B_px, atol=0.02)
            assert tracker._carried and tracker._carried[0][0].touched
        tracker.reset()
        for k in range(2):  # quiet again: carried without the gate
            tracker.update(cam.capture((-0.03 + 0.005 * k, -0.005, 0.15)))
        assert tracker._carried and not tracker._carried[0][0].touched
    # a card half out of view is never carried
    frame = cam.capture((0.0, 0.2, 0.0))
    assert all(not o.complete for o in tracker.update(frame))
    assert not tracker._carried
    # on by default; carry=False runs the region search on every tracked frame
    assert Tracker().carry
    off = Tracker(redetect_every=100, carry=False)
    for k in range(2):
        off.update(cam.capture((-0.08 + 0.01 * k, 0.02, 0.0)))
    assert not off._carried
    with pytest.raises(ValueError, match="carry"):
        Tracker(carry=1)


@pytest.mark.parametrize(
    "degradation", [None, Degradation(noise_sigma=5.0, gain=0.7, gradient=0.6, bayer=True)]
)
def test_moments_are_exact_sums_of_the_soft_weights(degradation):
    # the masses and centres of an observation are the plain sums over its soft weights
    # (shown by stages), and the half-plane masses lie between the hard splits 1.5 px
    # either side of the bisector of F and B (the anti-aliased edge is narrower)
    rng = np.random.default_rng(5)
    lm = Landmark("K", 0.0, 0.0, 0.9)
    frame = CeilingCamera([lm]).capture((0.03, -0.02, 0.4), degradation, rng=rng)
    st = stages(frame)
    (o,) = observe(frame)
    rows, cols = np.indices(frame.shape[:2])
    mid = 0.5 * (o.F_px + o.B_px)
    d = (o.B_px - o.F_px) / np.hypot(*(o.B_px - o.F_px))
    u = (cols - mid[0]) * d[0] + (rows - mid[1]) * d[1]
    for key, mass, pos_mass, centre in (
        ("weights_blue", o.sums.blue_mass, o.sums.blue_pos_mass, o.F_px),
        ("weights_yellow", o.sums.yellow_mass, o.sums.yellow_pos_mass, o.B_px),
    ):
        w = st[key].astype(float) / 255.0
        assert mass == pytest.approx(w.sum(), rel=1e-12)
        expected = np.array([(w * cols).sum(), (w * rows).sum()]) / w.sum()
        np.testing.assert_allclose(centre, expected, rtol=0, atol=1e-9)
        assert w[u > 1.5].sum() - 1e-9 <= pos_mass <= w[u > -1.5].sum() + 1e-9
        assert 0.0 < pos_mass < mass
    np.testing.assert_allclose(o.F, pixel_to_robot(o.F_px), rtol=0, atol=1e-12)
    np.testing.assert_allclose(o.B, pixel_to_robot(o.B_px), rtol=0, atol=1e-12)


# -- heavy sensor noise ------------------------------------------------------------------
#: The pipeline without its noise measures (no box filter, outline of the raw weights).
WITHOUT_NOISE_MEASURES = VisionParams(noisy_smooth_px=1, outline_smooth_px=1)


@pytest.mark.parametrize("sigma, min_named", [(24.0, 11), (36.0, 10)])
def test_cards_are_complete_and_named_under_heavy_noise(sigma, min_named):
    # at sigma = 24-36 grey levels the ragged rim of the raw card weight used to fail the
    # outline test (solidity / rect_fill), so no card was named; the outline of the
    # smoothed card weight stays convex and rectangular, the cards are measured to a
    # fraction of a pixel and named, and none is misnamed
    table = default_table()
    rng = np.random.default_rng(24)
    symbols = "07AKQW4HZ8B3"
    named = 0
    for symbol in symbols:
        lm = Landmark(symbol, 0.0, 0.0, float(rng.uniform(-np.pi, np.pi)))
        pose = (*rng.uniform(-0.05, 0.05, 2), float(rng.uniform(-np.pi, np.pi)))
        frame = CeilingCamera([lm]).capture(pose, Degradation(noise_sigma=sigma), rng=rng)
        obs = observe(frame)
        assert len(obs) == 1
        F, B = camera_truth(lm, pose)
        assert np.hypot(*(obs[0].F_px - F)) < 0.6
        assert np.hypot(*(obs[0].B_px - B)) < 0.6
        match = table.classify(obs[0])
        assert match is None or match.symbol == symbol
        named += match is not None
    assert named >= min_named


def test_heavy_noise_failed_the_outline_test_without_the_noise_measures():
    # the cause: on the same noisy frame the raw outline is too ragged to count as whole
    rng = np.random.default_rng(3)
    lm = Landmark("A", 0.0, 0.0, 0.7)
    frame = CeilingCamera([lm]).capture((0.02, -0.01, 0.3), Degradation(noise_sigma=36.0),
                                        rng=rng)
    (raw,) = observe(frame, vision=WITHOUT_NOISE_MEASURES)
    (o,) = observe(frame)
    assert not raw.complete and min(raw.solidity, raw.rect_fill) < 0.93
    assert o.complete and min(o.solidity, o.rect_fill) > 0.96


@pytest.mark.parametrize("sigma", [24.0, 36.0])
def test_cut_and_hidden_cards_stay_incomplete_under_noise(sigma):
    rng = np.random.default_rng(int(sigma))
    noise = Degradation(noise_sigma=sigma)
    lm = Landmark("5", 0.0, 0.0, 0.3)
    obs = observe(CeilingCamera([lm]).capture((-0.44, 0.0, 0.0), noise, rng=rng))
    assert len(obs) >= 1 and not any(o.complete for o in obs)
    assert any(o.touches_border for o in obs)
    # a corner hidden by an 8 cm square (the smallest corner occluder a clean frame
    # rejects), at each corner of the card
    lm = Landmark("E", 0.0, 0.0, 0.0)
    for c in lm.corners_world():
        hide = Rectangle(c[0], c[1], 0.08, 0.08, 0.4, CEILING)
        for deg in (None, noise):
            frame = CeilingCamera([lm], occluders=[hide]).capture((0.0, 0.0, 0.0), deg, rng=rng)
            obs = observe(frame)
            assert len(obs) >= 1 and not any(o.complete for o in obs)


def test_noise_measures_leave_clean_frames_unchanged():
    # the box filter and the smoothed outline apply only where the ceiling ring shows
    # noise: on a clean frame every measurement is the same to the last bit
    lm = Landmark("K", 0.0, 0.0, 0.9)
    frame = CeilingCamera([lm]).capture((0.03, -0.02, 0.4))
    (a,) = observe(frame)
    (b,) = observe(frame, vision=WITHOUT_NOISE_MEASURES)
    assert a.complete and b.complete
    np.testing.assert_array_equal(a.F_px, b.F_px)
    np.testing.assert_array_equal(a.B_px, b.B_px)
    assert (a.solidity, a.rect_fill, a.area_px) == (b.solidity, b.rect_fill, b.area_px)
    assert a.sums.blue_pos_mass == b.sums.blue_pos_mass


@pytest.mark.parametrize("shape", [(61, 83), (97, 89)], ids=["small image", "large image"])
def test_colour_masks_are_the_colours_hsv_boxes(shape):
    # both ways of making the masks (three-channel ranges up to _SMALL_IMAGE_PX, the planes
    # above) give the hue, saturation and value boxes of the two colours, for any bound; the
    # carried card's check counts the pixels as saturated and bright first, any hue: a superset
    from ceilnav.vision.coarse import _SMALL_IMAGE_PX, colour_masks, vivid_mask

    assert (shape[0] * shape[1] <= _SMALL_IMAGE_PX) == (shape == (61, 83))
    vp = VisionParams()
    rng = np.random.default_rng(8)
    v_lo = round(vp.min_value * 255)
    for s_lo in (0, 1, 77, 153, 255):
        hsv = cv2.cvtColor(rng.integers(0, 256, shape + (3,), dtype=np.uint8),
                           cv2.COLOR_BGR2HSV)
        blue, yellow = colour_masks(hsv, vp, s_lo)
        for mask, (h0, h1) in ((blue, vp.blue_hue_deg), (yellow, vp.yellow_hue_deg)):
            box = cv2.inRange(hsv, (math.floor(h0 / 2), s_lo, v_lo),
                              (min(math.ceil(h1 / 2), 180), 255, 255))
            np.testing.assert_array_equal(mask, box)
        union = cv2.bitwise_or(blue, yellow)
        assert union.any() or s_lo == 255
        vivid = vivid_mask(hsv, vp, s_lo)
        np.testing.assert_array_equal(vivid, cv2.inRange(hsv, (0, s_lo, v_lo), (255, 255, 255)))
        assert not np.any(union > vivid)


def test_a_carried_cards_colour_check_is_the_colour_masks_verdict():
    # _no_other_colour: no blue or yellow coarse sample outside the card grown by one sample,
    # whether the saturated pixels around it are none, some of another hue, or card-coloured
    from ceilnav.vision.coarse import _K3, colour_masks, convert_colour, subsample
    from ceilnav.vision.pipeline import _no_other_colour

    vp = VisionParams()
    f = vp.coarse_factor
    rng = np.random.default_rng(4)
    card = np.zeros((120, 104), np.uint8)
    card[30:90, 28:76] = 255
    cand = types.SimpleNamespace(saturation_lo=90)
    verdicts = []
    for patch in (None, (0, 0, 200), (40, 200, 90), (200, 90, 30), (30, 200, 220)):
        frame = np.full((200, 240, 3), 170, np.uint8)
        frame += rng.integers(0, 12, frame.shape, dtype=np.uint8)  # a grey texture
        if patch is not None:
            frame[40:52, 30:46] = patch  # beside the card's box corner (at 20, 24)
        lo = (24, 20)
        got = _no_other_colour(frame, lo, card, cand, vp)
        sub = subsample(frame, (20, 20 + 120), (24, 24 + 104), f)
        blue, yellow = colour_masks(convert_colour(sub, cv2.COLOR_BGR2HSV), vp, 90)
        near = cv2.dilate(np.ascontiguousarray(card[::f, ::f]), _K3)
        assert got == (cv2.countNonZero(cv2.subtract(cv2.bitwise_or(blue, yellow), near)) == 0)
        verdicts.append(got)
    # grey and a red or a green patch pass; the card's blue and yellow do not
    assert verdicts == [True, True, True, False, False]


def test_the_gates_linear_hue_window_is_hsvs():
    # the gate tests a hue window as two half-planes through the grey axis, in one fixed-point
    # transform: the same pixels as HSV's hue in the window, but for those within 1.5 deg of
    # a bound or nearly grey (where the fixed point's rounding decides)
    from ceilnav.vision.fine import _hue_window_rows

    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (97, 89, 3), dtype=np.uint8)
    hue = cv2.cvtColor(img.astype(np.float32) / 255.0, cv2.COLOR_BGR2HSV)[:, :, 0]  # deg
    chroma = img.max(axis=2).astype(int) - img.min(axis=2)
    for lo, hi in ((40.0, 56.0), (20.0, 100.0), (190.0, 260.0)):
        inside = cv2.inRange(cv2.transform(img, _hue_window_rows(lo, hi, 4.0)),
                             (128, 128, 0), (255, 255, 255)) > 0
        want = (hue >= lo) & (hue <= hi)
        clear = (chroma >= 20) & (np.abs(hue - lo) > 1.5) & (np.abs(hue - hi) > 1.5)
        assert want[clear].sum() > 100
        np.testing.assert_array_equal(inside[clear], want[clear])


def test_the_gates_linear_saturation_test_is_hsvs_on_shades_of_a_grey_ceiling():
    # a mixture of a card colour X and any shade of a grey ceiling keeps X's hue, and HSV's
    # saturation bound on it is a linear test: the same verdicts as (max - min) / max >= s
    from ceilnav.vision.fine import _saturation_row

    rng = np.random.default_rng(4)
    c_hat = [1.0 / math.sqrt(3.0)] * 3
    x, g = rng.uniform(0.0, 1.0, 4000), rng.uniform(0.0, 300.0, 4000)
    for colour in ((40.0, 231.0, 203.0), (187.0, 93.0, 40.0)):  # yellow, blue (BGR)
        p = x[:, None] * np.array(colour) + g[:, None] * np.array(c_hat)
        sat = (p.max(axis=1) - p.min(axis=1)) / p.max(axis=1)
        for s_lo in (0.3, 0.45, 0.6):
            test = p @ np.array(_saturation_row(colour, c_hat, s_lo, 4.0)) >= 0.0
            clear = np.abs(sat - s_lo) > 1e-6
            assert (sat[clear] >= s_lo).any() and (sat[clear] < s_lo).any()
            np.testing.assert_array_equal(test[clear], sat[clear] >= s_lo)


def test_a_clean_card_on_a_textured_ceiling_is_gated_but_not_smoothed():
    # the ceiling's texture (speckle, bars) around a clean card calls for the gate, not for
    # the noise measures: those follow the card's own yellow, which sensor noise roughens
    from ceilnav.ceilings import tile_grid
    from ceilnav.vision.coarse import _candidates

    ceiling = tile_grid(np.random.default_rng(0))
    lm = Landmark("7", 0.0, 0.0, 0.3)
    cam = CeilingCamera([lm], ceiling_image=ceiling.image_bgr,
                        ceiling_metres_per_pixel=ceiling.metres_per_pixel)
    pose = (0.02, -0.01, 0.4)
    params, full = RobotParams(), (0, 0, 800, 480)
    clean = cam.capture(pose)
    (c,) = _candidates(clean, full, params, VisionParams())
    assert c.touched and not c.noisy
    (o,) = observe(clean)
    F, B = camera_truth(lm, pose)
    assert o.complete and max(np.hypot(*(o.F_px - F)), np.hypot(*(o.B_px - B))) < 0.1
    noisy = cam.capture(pose, Degradation(noise_sigma=6.0), rng=np.random.default_rng(2))
    (c,) = _candidates(noisy, full, params, VisionParams())
    assert c.touched and c.noisy


def test_edge_share_is_reported_also_when_complete_did_not_need_it():
    # a convex, rectangular outline is whole without the edge share, which is then worked
    # out when read: near 1 on a whole card, lower once a corner is hidden
    lm = Landmark("E", 0.0, 0.0, 0.0)
    (whole,) = observe(CeilingCamera([lm]).capture((0.0, 0.0, 0.0)))
    assert whole.complete and whole.edge_share >= VisionParams().min_edge_share
    c = lm.corners_world()[0]
    hide = Rectangle(c[0], c[1], 0.08, 0.08, 0.4, CEILING)
    cut = observe(CeilingCamera([lm], occluders=[hide]).capture((0.0, 0.0, 0.0)))
    assert cut and not any(o.complete for o in cut)
    assert max(o.edge_share for o in cut) < whole.edge_share - 0.05


def test_a_carried_card_on_a_textured_ceiling_is_searched_again_when_colour_comes_near():
    # on a tile grid the card is carried with the colour gate; a yellow patch (a sign's
    # corner) appearing beside it is no part of the card: the tracker searches again, reads
    # the card as a whole-frame search does, and does not carry a card with a neighbour
    from ceilnav.ceilings import tile_grid

    ceiling = tile_grid(np.random.default_rng(0))
    scene = {"ceiling_image": ceiling.image_bgr,
             "ceiling_metres_per_pixel": ceiling.metres_per_pixel}
    lm = Landmark("P", 0.0, 0.0, 0.2)
    tracker = Tracker(redetect_every=100)
    for k in range(3):
        tracker.update(CeilingCamera([lm], **scene).capture((-0.02 + 0.005 * k, 0.0, 0.1)))
    assert tracker._carried and tracker._carried[0][0].touched
    patch = Rectangle(0.133, 0.0, 0.04, 0.04, 0.0, YELLOW)  # 5 mm right of the card
    frame = CeilingCamera([lm], distractors=[patch], **scene).capture((-0.005, 0.0, 0.1))
    tracked, full = tracker.update(frame), observe(frame)
    assert len(tracked) == len(full) and not tracker._carried
    for a, b in zip(tracked, full, strict=True):
        np.testing.assert_allclose(a.F_px, b.F_px, atol=0.02)


def test_the_noise_measures_follow_how_far_the_noise_would_move_f_and_b():
    # the box filter runs when the predicted shift of F or B exceeds max_noise_shift_px (a
    # good camera's noise does), the edge band and the smoothed outline only when the noise
    # still reaches the ramp after the filter (heavy noise); a clean frame needs neither
    from ceilnav.camera import REALISTIC_CAMERA
    from ceilnav.vision.coarse import _candidates
    from ceilnav.vision.unmix import noise_shift_px

    lm = Landmark("Q", 0.0, 0.0, 0.5)
    cam, pose, full = CeilingCamera([lm]), (0.01, 0.0, 0.2), (0, 0, 800, 480)
    flags = {}
    for name, deg in (("clean", None), ("realistic", REALISTIC_CAMERA),
                      ("heavy", Degradation(noise_sigma=24.0))):
        frame = cam.capture(pose, deg, rng=np.random.default_rng(1))
        (c,) = _candidates(frame, full, RobotParams(), VisionParams())
        flags[name] = (c.noisy, c.leaky, c.noise_shift_px)
    assert flags["clean"] == (False, False, 0.0)
    assert flags["realistic"][:2] == (True, False)
    assert flags["heavy"][:2] == (True, True)
    assert 0.02 < flags["realistic"][2] < flags["heavy"][2]
    # the model grows with the noise and shrinks with the card's size
    unmix = c.unmix
    a = [noise_shift_px(unmix, s, 0.12, 20000.0, 0.25, 40000.0) for s in (1.0, 3.0, 12.0)]
    assert a[0] < a[1] < a[2]
    assert noise_shift_px(unmix, 3.0, 0.12, 40000.0, 0.25, 80000.0) < a[1]
    assert noise_shift_px(unmix, 0.0, 0.12, 20000.0, 0.25, 40000.0) == 0.0
    with pytest.raises(ValueError, match="max_noise_shift_px"):
        VisionParams(max_noise_shift_px=-1.0)


def test_in_range_gives_the_pixels_of_cv2_in_range():
    # the vision's in_range stands in for cv2.inRange on uint8 planes: the same pixels for
    # every grey level and bounds below, inside and above 0-255, whole and fractional
    from ceilnav.vision.coarse import in_range

    plane = np.arange(256, dtype=np.uint8).reshape(16, 16)
    bounds = np.arange(-3.0, 260.0, 0.25)
    for lo in bounds[::2]:
        for hi in bounds[::5]:
            expected = cv2.inRange(plane, float(lo), float(hi))
            np.testing.assert_array_equal(in_range(plane, float(lo), float(hi)), expected,
                                          err_msg=f"bounds {lo}, {hi}")


def test_near_128_gives_the_pixels_of_the_range_around_128():
    # the gate's symmetric ranges about 128 from one absolute difference: the pixels of
    # in_range (hence of cv2.inRange) for whole, half and fractional widths, clipped or not
    from ceilnav.vision.coarse import in_range, near_128

    plane = np.arange(256, dtype=np.uint8).reshape(16, 16)
    for tol in np.arange(0.0, 140.0, 0.25):
        expected = in_range(plane, max(128.0 - tol, 0.0), min(128.0 + tol, 255.0))
        np.testing.assert_array_equal(near_128(plane, float(tol)), expected,
                                      err_msg=f"tolerance {tol}")
        assert np.count_nonzero(expected) > 0


def test_plane_moments_are_the_weighted_sums_of_each_plane():
    # the measurement's and the bench reader's moments: mass, column and row moments of each
    # plane of a stack of 0-255 weights, over the frame's pixel coordinates of the box
    from ceilnav.vision.fine import plane_moments

    rng = np.random.default_rng(3)
    planes = rng.integers(0, 256, size=(3, 40, 70), dtype=np.uint8)
    c0, r0 = 120, 35
    got = plane_moments(planes.reshape(120, 70), 3, c0, r0)
    cc, rr = np.meshgrid(np.arange(c0, c0 + 70), np.arange(r0, r0 + 40))
    for (mass, col, row), p in zip(got, planes.astype(float) / 255.0, strict=True):
        np.testing.assert_allclose((mass, col, row), (p.sum(), (p * cc).sum(), (p * rr).sum()),
                                   rtol=1e-12)


def test_the_stacked_half_plane_mask_is_the_mask_repeated():
    # the measurement multiplies the stacked blue and yellow planes by copies of one mask
    from ceilnav.vision.fine import half_plane_mask

    for origin, direction in (((50.3, 40.7), (0.6, 0.8)), ((10.0, 70.2), (-1.0, 0.0))):
        one = half_plane_mask((90, 120), origin, direction, lo=(3, 5))
        assert 0 < np.count_nonzero(one) < one.size and np.any((one > 0) & (one < 255))
        np.testing.assert_array_equal(
            half_plane_mask((90, 120), origin, direction, lo=(3, 5), copies=2),
            np.concatenate((one, one)))


def test_a_carried_card_keeps_its_gate_and_reads_as_the_search_does():
    # a card carried on a textured ceiling keeps its colour gate's transforms from frame to
    # frame; the carried frames' F and B are those of the region search on the same frames
    from ceilnav.ceilings import tile_grid
    from ceilnav.vision.fine import _gate_rows

    grid = tile_grid(np.random.default_rng(0))
    cam = CeilingCamera([Landmark("7", 0.0, 0.0, 0.3)], ceiling_image=grid.image_bgr,
                        ceiling_metres_per_pixel=grid.metres_per_pixel)
    carried, searched = Tracker(), Tracker(carry=False)
    n_carried = 0
    for k in range(6):
        frame = cam.capture(np.array([-0.05 + 0.007 * k, 0.02, 0.01 * k]))
        a, b = carried.update(frame), searched.update(frame)
        assert len(a) == len(b) == 1
        assert np.abs(a[0].F_px - b[0].F_px).max() < 0.01
        assert np.abs(a[0].B_px - b[0].B_px).max() < 0.01
        for c, *_, gate in carried._carried:
            if c.touched:
                n_carried += 1
                expected = _gate_rows(c, carried.vision)
                for got, want in zip(gate[:2], expected[:2], strict=True):
                    np.testing.assert_array_equal(got, want)
    assert n_carried >= 3


def test_subsample_picks_the_pixels_of_the_strided_slice():
    # every f-th pixel of every f-th row of a box, at the frame's edges and inside it
    from ceilnav.vision.coarse import subsample

    frame = np.random.default_rng(3).integers(0, 256, (480, 800, 3), dtype=np.uint8)
    for (r0, r1), (c0, c1), f in (((0, 480), (0, 800), 4), ((141, 363), (300, 518), 4),
                                  ((470, 480), (790, 800), 4), ((5, 100), (797, 800), 3),
                                  ((0, 7), (13, 799), 8), ((40, 41), (40, 41), 4)):
        np.testing.assert_array_equal(subsample(frame, (r0, r1), (c0, c1), f),
                                      frame[r0:r1:f, c0:c1:f])


def test_a_quiet_ceiling_ring_keeps_every_pixel_whatever_its_median():
    # the ring's shortcut: when quiet_ring says so, the median's test (within 20 % + 8 grey
    # levels of the median, bounds rounded as in_range rounds them) keeps every pixel, for
    # every median the ring's levels could have; a ring crossed by a dark bar is not quiet
    from ceilnav.vision.coarse import in_range, quiet_ring

    n_quiet = 0
    for lo in range(0, 256, 7):
        for hi in range(lo, 256, 5):
            if not quiet_ring(float(lo), float(hi)):
                continue
            n_quiet += 1
            levels = np.arange(lo, hi + 1, dtype=np.uint8).reshape(1, -1)
            for med in np.arange(lo, hi + 0.5, 0.5):
                tol = 0.2 * med + 8.0
                kept = in_range(levels, max(med - tol, 0.0), min(med + tol, 255.0))
                assert np.count_nonzero(kept) == levels.size, (lo, hi, med)
    assert n_quiet > 100
    assert not quiet_ring(40.0, 205.0)  # a dark T-bar in a ceiling's ring
    assert not quiet_ring(150.0, 250.0)  # a lamp beside a shaded ceiling


def test_the_ceiling_ring_is_the_median_test_whatever_shortcut_it_takes():
    # _ceiling_ring against the test written out (the median of the ring's grey levels, every
    # pixel within 20 % + 8 levels of it, the whole ring if fewer than max(8, n / 4) remain),
    # on rings quiet, spread within the median's tolerance (a textured tile's: no mask made),
    # and crossed by a bar or lamp (pixels dropped)
    from ceilnav.vision.coarse import _ceiling_ring, in_range, quiet_ring

    rng = np.random.default_rng(11)
    kinds = {"quiet": 0, "within": 0, "dropped": 0}
    # and at the bounds: a ring of 150s (median 150, kept 112-188) with one pixel at a level
    for spread, bar in ([(s, b) for s in (4, 30, 45, 60) for b in (None, 30, 250)] * 8
                        + [(0, -level) for level in (111, 112, 188, 189)]):
        grey = np.clip(150 + rng.normal(0, spread / 3, (24, 30)), 0, 255).astype(np.uint8)
        if bar is not None and bar < 0:
            grey[0, 5] = -bar
        elif bar is not None:
            grey[:, rng.integers(0, 26):][:, :3] = bar
        ssub = cv2.merge([grey, grey, grey])
        ring = np.zeros_like(grey)
        ring[:3], ring[-3:], ring[:, :3], ring[:, -3:] = 255, 255, 255, 255
        vals = np.sort(grey[ring > 0].astype(float))
        n = vals.size
        med = 0.5 * (vals[(n - 1) // 2] + vals[n // 2])
        tol = 0.2 * med + 8.0
        want = cv2.bitwise_and(ring, in_range(grey, max(med - tol, 0.0), min(med + tol, 255.0)))
        if cv2.countNonZero(want) < max(8, n // 4):
            want = ring
        got = _ceiling_ring(ssub, ring)
        np.testing.assert_array_equal(got, want)
        if quiet_ring(vals[0], vals[-1]):
            kinds["quiet"] += 1
        elif np.array_equal(want, ring):
            kinds["within"] += 1
        else:
            kinds["dropped"] += 1
    assert min(kinds.values()) >= 5, kinds


def test_a_bar_in_the_ring_takes_the_careful_path_and_a_quiet_ring_the_short_one():
    # the ring's histogram and median run only when its grey levels spread beyond the
    # tolerance: a card on a crossing of dark T-bars has a ring that is not quiet (and is
    # gated); a plain ceiling's ring, sensor noise and all, is quiet and kept whole
    from ceilnav.camera import REALISTIC_CAMERA
    from ceilnav.ceilings import tile_grid
    from ceilnav.vision.coarse import _candidates, quiet_ring

    params, full, vp = RobotParams(), (0, 0, 800, 480), VisionParams()
    f = vp.coarse_factor
    pose = (0.02, -0.01, 0.4)
    lm = Landmark("7", 0.0, 0.0, 0.3)

    def ring_levels(frame, c):
        xa, ya, wa, ha = c.box_coarse
        grey = cv2.cvtColor(np.ascontiguousarray(frame[::f, ::f][ya:ya + ha, xa:xa + wa]),
                            cv2.COLOR_BGR2GRAY)
        ring = cv2.bitwise_not(cv2.dilate(c.label_mask, np.ones((3, 3), np.uint8)))
        return cv2.minMaxLoc(grey, ring)[:2]

    dark = tile_grid(np.random.default_rng(0), dark_bars=True)
    frame = CeilingCamera([lm], ceiling_image=dark.image_bgr,
                          ceiling_metres_per_pixel=dark.metres_per_pixel).capture(pose)
    (c,) = _candidates(frame, full, params, vp)
    assert c.touched and not quiet_ring(*ring_levels(frame, c))
    (o,) = observe(frame)
    F, B = camera_truth(lm, pose)
    assert o.complete and max(np.hypot(*(o.F_px - F)), np.hypot(*(o.B_px - B))) < 0.25
    plain = CeilingCamera([lm]).capture(pose, REALISTIC_CAMERA, rng=np.random.default_rng(1))
    (c,) = _candidates(plain, full, params, vp)
    assert not c.touched and quiet_ring(*ring_levels(plain, c))


def test_fill_holes_fills_what_the_external_contours_enclose():
    # the gate's region and a split card's yellow field: filled by one flood fill from
    # outside, the same pixels as drawing the external contours filled, on masks with
    # holes, slits, specks and blobs running into the border
    from ceilnav.vision.coarse import fill_holes

    rng = np.random.default_rng(8)
    n_holes = 0
    for k in range(150):
        shape = (int(rng.integers(3, 80)), int(rng.integers(3, 90)))
        mask = (rng.random(shape) < rng.uniform(0.2, 0.85)).astype(np.uint8) * 255
        if k % 3 == 0:  # a smooth blob with a hole, as a card's colours dilated are
            mask = cv2.dilate(mask, np.ones((3, 3), np.uint8))
            mask[shape[0] // 3:shape[0] // 2, shape[1] // 3:shape[1] // 2] = 0
        expected = mask.copy()
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(expected, contours, -1, 255, -1)
        filled = fill_holes(mask)
        np.testing.assert_array_equal(filled, expected, err_msg=f"mask {k}")
        n_holes += not np.array_equal(filled, mask)
    assert n_holes > 50


def _card_with_strip(colour_bgr, degradation=None, seed=3):
    """A frame of a card with a 3 cm strip of ``colour_bgr`` along one edge, touching it."""
    lm = Landmark("7", 0.0, 0.0, 0.0)
    corners = lm.corners_world()
    a, b = corners[1], corners[2]
    along = (b - a) / np.hypot(*(b - a))
    normal = np.array([along[1], -along[0]])
    if normal @ (a - corners.mean(axis=0)) < 0:
        normal = -normal
    centre = 0.5 * (a + b) + normal * 0.0145  # its inner edge 0.5 mm inside the card's
    strip = Rectangle(centre[0], centre[1], 0.03, 0.3, math.atan2(along[1], along[0]) - math.pi / 2,
                      colour_bgr)
    pose = (0.01, 0.02, 0.3)
    frame = CeilingCamera([lm], distractors=[strip]).capture(
        pose, degradation, rng=np.random.default_rng(seed))
    return frame, camera_truth(lm, pose)


@pytest.mark.parametrize("degradation", [None, "realistic"])
def test_a_card_touched_by_a_lighter_shade_takes_the_rim_model_without_the_gate(degradation):
    # a light bar or panel beside the card: the ring shows only a brighter grey, so the rim
    # is measured by the rim model without the colour gate; F and B are those of the careful
    # path to a few thousandths of a pixel, and of the rendered card
    import dataclasses

    from ceilnav.camera import REALISTIC_CAMERA
    from ceilnav.vision.coarse import _candidates
    from ceilnav.vision.fine import _measure

    deg = REALISTIC_CAMERA if degradation else None
    frame, (F, B) = _card_with_strip(tuple(1.15 * v for v in CEILING), deg)
    params, vp = RobotParams(), VisionParams()
    (c,) = _candidates(frame, (0, 0, 800, 480), params, vp)
    assert c.touched and c.shade_only
    fast = _measure(frame, c, params, vp)
    careful = _measure(frame, dataclasses.replace(c, shade_only=False), params, vp)
    assert fast.complete and careful.complete
    assert np.abs(fast.F_px - careful.F_px).max() < 0.01
    assert np.abs(fast.B_px - careful.B_px).max() < 0.01
    (o,) = observe(frame)
    assert max(np.hypot(*(o.F_px - F)), np.hypot(*(o.B_px - B))) < (0.06 if deg else 0.03)


@pytest.mark.parametrize("colour", [(60.0, 61.0, 62.0), (40.0, 40.0, 200.0), (200.0, 120.0, 30.0)],
                         ids=["dark grey", "red", "blue"])
def test_a_card_touched_by_something_darker_or_coloured_takes_the_colour_gate(colour):
    # a dark bar reads as ink and a coloured strip may read as the card's colours: their
    # cards keep the colour gate (the careful path), and read as the rendered card (a red
    # strip along an edge, a warm colour beside the yellow, costs B about a third of a pixel)
    from ceilnav.vision.coarse import _candidates

    frame, (F, B) = _card_with_strip(colour)
    (c,) = [c for c in _candidates(frame, (0, 0, 800, 480), RobotParams(), VisionParams())
            if c.plausible_shape]
    assert c.touched and not c.shade_only
    (o,) = [o for o in observe(frame) if o.complete]
    assert max(np.hypot(*(o.F_px - F)), np.hypot(*(o.B_px - B))) < 0.5
