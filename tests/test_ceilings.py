"""Ceiling generators and the vision on them: cards named on every ceiling."""

import cv2
import numpy as np
import pytest

from ceilnav import ceilings, vision
from ceilnav.camera import CeilingCamera, SceneColours, Stripe
from ceilnav.experiments import CEILING_DEGRADATION, ceiling_rates
from ceilnav.landmarks import SYMBOLS, Landmark
from ceilnav.recognition import TemplateTable

#: notebook 03's degradations at their moderate levels (dim, uneven light, cast, blur, Bayer,
#: noise)
MODERATE = CEILING_DEGRADATION


@pytest.fixture(scope="module")
def table():
    return TemplateTable.default()


@pytest.mark.parametrize("name", sorted(ceilings.GENERATORS))
def test_generators_are_seeded_textures_at_the_camera_scale(name):
    gen = ceilings.GENERATORS[name]
    a, b = gen(np.random.default_rng(3)), gen(np.random.default_rng(3))
    c = gen(np.random.default_rng(4))
    assert a.image_bgr.dtype == np.uint8 and a.image_bgr.shape == (980, 980, 3)
    assert a.metres_per_pixel == pytest.approx(0.001225)
    assert np.array_equal(a.image_bgr, b.image_bgr)
    assert not np.array_equal(a.image_bgr, c.image_bgr)
    assert a.coloured.shape == a.image_bgr.shape[:2]
    assert bool(a.coloured.any()) == (name == "signs")


def test_generators_need_a_generator():
    with pytest.raises(ValueError, match="numpy.random.Generator"):
        ceilings.tile_grid(0)


def test_camera_tiles_the_ceiling_image_fixed_to_the_world(tmp_path):
    tex = ceilings.plaster(np.random.default_rng(1)).image_bgr
    path = tmp_path / "ceiling.png"
    cv2.imwrite(str(path), tex)
    s = 0.001225
    cam = CeilingCamera([], ceiling_image=path, ceiling_metres_per_pixel=s)
    # texture pixel (j, i) is at world (j s, -i s): this pose puts it at image pixel (j, i)
    frame = cam.capture((400 * s, -240 * s, 0.0))
    assert np.abs(frame.astype(int) - tex[:480, :800]).max() <= 1
    # one period further the same view (the texture repeats)
    again = cam.capture((400 * s + 980 * s, -240 * s - 2 * 980 * s, 0.0))
    assert np.abs(again.astype(int) - frame).max() <= 1


def test_ceiling_image_errors_say_what_was_wrong(tmp_path):
    bad = tmp_path / "not-an-image.png"
    bad.write_text("hello")
    with pytest.raises(ValueError, match="cannot be read"):
        CeilingCamera([], ceiling_image=bad, ceiling_metres_per_pixel=0.001)
    with pytest.raises(ValueError, match="needs ceiling_metres_per_pixel"):
        CeilingCamera([], ceiling_image=np.zeros((20, 20, 3), np.uint8))
    with pytest.raises(ValueError, match="needs a ceiling_image"):
        CeilingCamera([], ceiling_metres_per_pixel=0.001)
    with pytest.raises(ValueError, match="at least 8 x 8"):
        CeilingCamera([], ceiling_image=np.zeros((4, 4, 3), np.uint8),
                      ceiling_metres_per_pixel=0.001)


@pytest.mark.parametrize("ceiling_grey, seam_grey", [(95.0, 200.0), (200.0, 60.0)])
def test_cards_touching_seams_are_named(table, ceiling_grey, seam_grey):
    # the reported case: seams of 12 mm through every card gave 0/36
    g = (seam_grey,) * 3
    seams = [Stripe(0.03, -0.5, 0.03, 0.5, 0.012, g), Stripe(-0.6, -0.02, 0.6, -0.02, 0.012, g)]
    named = 0
    for s in SYMBOLS:
        cam = CeilingCamera([Landmark(s, 0, 0, 0.3)], distractors=seams,
                            colours=SceneColours(ceiling_bgr=(ceiling_grey,) * 3))
        obs = vision.observe(cam.capture(np.zeros(3)))
        m = table.classify(obs[0]) if obs else None
        named += m is not None and m.symbol == s
    assert named == 36


#: whole cards per ceiling in the seeded samples (moderate: 99 % of 18 rounds up to all 18)
SAMPLE = 18


@pytest.mark.parametrize("name", sorted(ceilings.GENERATORS))
def test_cards_are_named_on_every_ceiling_and_nothing_else(table, name):
    # on every ceiling, under the moderate degradations, >= 99 % of whole cards
    # named, none misnamed, no half-seen card and no bare ceiling named
    k = sorted(ceilings.GENERATORS).index(name)
    r = ceiling_rates(seed=3, n_views=SAMPLE, generators=[name], n_half=3, n_bare=3,
                      aruco=False, table=table)
    (s,) = r.ours
    assert (s.whole, s.half, s.bare) == (SAMPLE, 3, 3)
    assert s.named >= 0.99 * s.whole, (name, s)
    assert s.misnamed == 0 and s.half_named == 0 and s.bare_named == 0, (name, s)
    # the true template is the nearest by a wide margin (before the rim model: 0.75 mm on
    # dark T-bars; the table's acceptance radii are 5-10 mm)
    assert s.min_margin_m > 0.004, (name, s)
    # clean views of the same ceiling: all named
    c = ceilings.GENERATORS[name](np.random.default_rng([3, k]))
    clean = ceilings.survey(c, np.random.default_rng(7), 6, n_half=1, n_bare=1, table=table)
    assert clean.named == 6 and clean.misnamed == clean.half_named == clean.bare_named == 0


def test_rates_compare_cards_and_aruco_on_the_same_scenes(table):
    r = ceiling_rates(seed=1, n_views=2, generators=["plaster", "tile grid, dark bars"],
                      n_half=1, n_bare=1, table=table)
    assert r.generators == ("plaster", "tile grid, dark bars")
    assert len(r.ours) == len(r.aruco) == 2
    for o, a in zip(r.ours, r.aruco, strict=True):
        assert (o.whole, o.half, o.bare) == (a.whole, a.half, a.bare) == (2, 1, 1)
        assert np.isnan(a.min_margin_m) and o.min_margin_m > 0
    tot = r.total("aruco")
    assert tot.whole == 4 and tot.named == sum(a.named for a in r.aruco)
    text = r.format()
    assert text.splitlines()[-1].startswith("all") and "ArUco" in text.splitlines()[0]
    with pytest.raises(ValueError, match="unknown ceiling generators"):
        ceiling_rates(generators=["marble"])


def test_same_views_hold_for_every_design():
    from ceilnav.camera import card_whole_in_view
    from ceilnav.experiments import aruco_design
    from ceilnav.landmarks import DEFAULT_DESIGN
    from ceilnav.robot import RobotParams

    c = ceilings.tile_grid(np.random.default_rng(0))
    vs = ceilings.views(c, np.random.default_rng(2), 4, n_half=2, n_bare=1,
                        designs=(DEFAULT_DESIGN, aruco_design()))
    assert [v.kind for v in vs] == ["whole"] * 4 + ["half"] * 2 + ["bare"]
    for v in vs[:6]:
        card, marker = v.landmarks
        assert card.design is DEFAULT_DESIGN and (card.x_m, card.phi_rad) == \
            (marker.x_m, marker.phi_rad)
        for lm in v.landmarks:
            assert card_whole_in_view(lm, v.robot_pose_world, RobotParams(), 4.0) == \
                (v.kind == "whole")
    assert vs[-1].landmarks == ()


@pytest.mark.parametrize("bar_grey", [40.0, 250.0])
def test_a_bar_along_the_card_edge_does_not_move_its_feature_points(table, bar_grey):
    # the earlier misses: a dark T-bar lying along the card's edge, under the Bayer mosaic,
    # took the mixed rim pixels' weight (up to 12 mm from the true template, unnamed); the
    # rim is now unmixed as yellow plus any shade of the ceiling
    worst = 0.0
    for s in SYMBOLS[::3]:
        lm = Landmark(s, 0.0, 0.0, 0.3)
        (x0, y0), (x1, y1) = lm.corners_world()[:2]  # one edge, the bar centred on it
        bar = [Stripe(2 * x0 - x1, 2 * y0 - y1, 2 * x1 - x0, 2 * y1 - y0, 0.024,
                      (bar_grey,) * 3)]
        cam = CeilingCamera([lm], distractors=bar, colours=SceneColours(ceiling_bgr=(205.0,) * 3))
        obs = vision.observe(cam.capture(np.zeros(3), MODERATE, np.random.default_rng(1)))
        m = table.classify(obs[0]) if obs else None
        assert m is not None and m.symbol == s, (s, obs and obs[0])
        worst = max(worst, m.distance_m)
    assert worst < 0.003

def _photo(tmp_path, ceiling, name="ceiling.png", half=True):
    img = ceiling.image_bgr
    if half:  # a photo at half the camera's resolution: 2.45 mm/px
        img = cv2.resize(img, (img.shape[1] // 2, img.shape[0] // 2), interpolation=cv2.INTER_AREA)
    path = tmp_path / name
    cv2.imwrite(str(path), img)
    return path


def test_check_ceiling_reads_cards_on_a_photo(tmp_path, capsys):
    from ceilnav.cli import main

    path = _photo(tmp_path, ceilings.tile_grid(np.random.default_rng(0), dark_bars=True))
    plot = tmp_path / "check.png"
    rc = main(["check-ceiling", str(path), "--metres-per-pixel", "0.00245", "--views", "8",
               "--symbols", "A5X", "--plot", str(plot)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "whole cards named 8/8 (100.0 %), misnamed 0" in out
    assert "bare views with a detection 0/2" in out
    assert "card-coloured share of the photo 0.00 %" in out
    shown = cv2.imread(str(plot))
    assert shown is not None and shown.shape[:2] == (490, 490)


def test_check_ceiling_outlines_card_coloured_signs(tmp_path, capsys):
    from ceilnav.cli import main

    path = _photo(tmp_path, ceilings.signs(np.random.default_rng(1)))
    plot = tmp_path / "signs.png"
    rc = main(["check-ceiling", str(path), "--ceiling-height-m", "0.9", "--views", "4",
               "--plot", str(plot)])
    out = capsys.readouterr().out
    share = float(out.split("card-coloured share of the photo ")[1].split(" %")[0])
    assert share > 1.0 and rc in (0, 1)
    shown = cv2.imread(str(plot)).astype(int)
    # the outlines are drawn in red on the photo
    assert np.count_nonzero((shown[..., 2] > 200) & (shown[..., 1] < 60) & (shown[..., 0] < 60))


@pytest.mark.parametrize("content", [None, b"not an image"])
def test_check_ceiling_bad_photo_is_one_line_and_status_2(tmp_path, capsys, content):
    from ceilnav.cli import main

    path = tmp_path / "photo.png"
    if content is not None:
        path.write_bytes(content)
    rc = main(["check-ceiling", str(path)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith("ceilnav check-ceiling: error: photo ")


def test_check_ceiling_shows_its_views_on_a_progress_bar(tmp_path, capsys, monkeypatch):
    # the bar counts every view diagnose runs (whole, half-seen and bare): 4 + 1 + 1
    import ceilnav.cli._common as common
    from ceilnav.cli import main

    monkeypatch.setattr(common, "PROGRESS_DELAY_S", 0.0)
    path = _photo(tmp_path, ceilings.tile_grid(np.random.default_rng(0)))
    assert main(["check-ceiling", str(path), "--metres-per-pixel", "0.00245", "--views", "4",
                 "--symbols", "A5"]) == 0
    err = capsys.readouterr().err
    assert "check-ceiling ceiling.png: " in err and "/6.0 views" in err
