import math

import numpy as np
import pytest

from ceilnav.camera import CeilingCamera, Degradation, Rectangle
from ceilnav.features import feature_points
from ceilnav.landmarks import DEFAULT_DESIGN, SYMBOLS, CardDesign, Landmark
from ceilnav.recognition import (
    Match,
    Template,
    TemplateTable,
    compute_default_table,
    default_table,
    pose_from_landmark,
)
from ceilnav.robot import RobotParams
from ceilnav.template_store import dump_templates, load_templates, table_digest
from ceilnav.vision import observe

BLUE = (188, 92, 38)
YELLOW = (62, 206, 232)


@pytest.fixture(scope="module")
def table():
    return default_table()


def test_default_table_is_cached_and_complete(table):
    assert default_table() is table
    assert TemplateTable.default() is table
    assert default_table(RobotParams()) is table
    assert table.symbols == tuple(SYMBOLS)
    assert len(table) == 36 and "Q" in table
    assert table["7"].points.shape == (4, 2)
    with pytest.raises(KeyError):
        table["?"]
    # templates recorded with the robot aligned with the world: phi_k = alpha = 0 here,
    # within the vision's 0.5 deg alpha accuracy
    for s in SYMBOLS:
        assert abs(math.remainder(table[s].phi_rad, 2 * math.pi)) < math.radians(0.5)
    # the default threshold: half of the smallest template separation
    assert table.threshold_m == pytest.approx(0.5 * table.min_separation_m)


def test_table_1_nearest_neighbours(table):
    nn = table.nearest_neighbours()
    assert set(nn) == set(SYMBOLS)
    for s, (t, d_mm) in nn.items():
        assert t != s and t in SYMBOLS
        assert d_mm > 0
        # consistency with distances() and the 1-norm over the 8 coordinates
        d = table.distances(table[s].points)
        others = {k: v for k, v in d.items() if k != s}
        assert min(others.values()) * 1e3 == pytest.approx(d_mm)
        assert d[t] == pytest.approx(np.abs(table[s].points - table[t].points).sum())
    assert min(d for _, d in nn.values()) == pytest.approx(table.min_separation_m * 1e3)


def test_paper_experiment_in_miniature(table):
    from ceilnav.experiments import paper_experiment

    result = paper_experiment(table, n_orientations=3, rng=np.random.default_rng(5))
    assert len(result.trials.truth) == 108
    assert result.accuracy == 1.0
    assert not np.any(result.trials.misnamed) and not np.any(result.trials.rejected)


def test_recognition_with_degradation(table):
    from ceilnav.experiments import paper_experiment

    deg = Degradation(noise_sigma=6.0, gain=0.7, gradient=0.5, defocus_sigma_px=1.0, bayer=True)
    result = paper_experiment(table, n_orientations=1, degradation=deg,
                              rng=np.random.default_rng(9))
    assert not np.any(result.trials.misnamed)
    assert result.accuracy >= 35 / 36


def test_match_fields(table):
    lm = Landmark("H", 0.0, 0.0, 0.9)
    obs = observe(CeilingCamera([lm]).capture((0.02, -0.01, 2.0)))
    m = table.classify(obs[0])
    assert isinstance(m, Match)
    assert m.symbol == "H" and m.distance == m.distance_m
    assert m.second_symbol not in (None, "H")
    assert m.second_distance_m >= m.distance_m and m.margin >= 1.0
    assert m.distance_m <= m.threshold_m
    assert m.phi_rad == pytest.approx(table["H"].phi_rad)
    # the same answer from the feature points and from the (4, 2) array
    assert table.classify(feature_points(obs[0])).symbol == "H"
    assert table.classify(np.asarray(feature_points(obs[0]))).symbol == "H"


def test_incomplete_card_is_never_named(table):
    lm = Landmark("5", 0.0, 0.0, 0.3)
    obs = observe(CeilingCamera([lm]).capture((-0.44, 0.0, 0.0)))
    assert len(obs) == 1 and not obs[0].complete
    assert table.classify(obs[0]) is None


@pytest.mark.parametrize("symbol", ["8", "A", "M", "R"])
def test_damaged_card_is_rejected(table, symbol):
    lm = Landmark(symbol, 0.0, 0.0, 0.4)
    gx, gy = DEFAULT_DESIGN.glyph_centre_m
    bw, bh = DEFAULT_DESIGN.glyph_box_m
    # paint the upper half of the glyph over with yellow
    centre = lm.card_to_world([gx, gy + bh / 4])
    paint = Rectangle(centre[0], centre[1], bw, bh / 2, lm.card_pose_world[2], YELLOW)
    obs = observe(CeilingCamera([lm], occluders=[paint]).capture((0.0, 0.0, 0.0)))
    assert len(obs) == 1
    assert table.classify(obs[0]) is None


def test_non_landmark_is_rejected(table):
    # a yellow board with a blue square inside: landmark-like, but no template
    things = [
        Rectangle(0.0, 0.0, 0.16, 0.2, 0.3, YELLOW),
        Rectangle(0.0, 0.02, 0.06, 0.06, 0.3, BLUE),
    ]
    obs = observe(CeilingCamera([], distractors=things).capture((0.0, 0.0, 0.0)))
    assert len(obs) == 1 and obs[0].complete  # the vision cannot tell: recognition must
    assert table.classify(obs[0]) is None


def test_custom_design_table_recognises_its_cards():
    design = CardDesign(
        width_m=0.2, height_m=0.26, glyph_box_m=(0.17, 0.15), glyph_centre_m=(0.0, 0.045),
        font="sans_wide", stroke_m=0.018, symbols="ABC123",
    )
    frames = {
        s: CeilingCamera([Landmark(s, 0.0, 0.0, 0.0, design=design)]).capture(np.zeros(3))
        for s in design.symbols
    }
    user_table = TemplateTable.from_frames(frames)
    assert user_table.symbols == tuple(design.symbols)
    rng = np.random.default_rng(4)
    for s in design.symbols:
        for _ in range(3):
            lm = Landmark(s, 0.0, 0.0, rng.uniform(-np.pi, np.pi), design=design)
            pose = (rng.uniform(-0.05, 0.05), rng.uniform(-0.03, 0.03), rng.uniform(-np.pi, np.pi))
            obs = observe(CeilingCamera([lm]).capture(pose))
            m = user_table.classify(obs[0])
            assert m is not None and m.symbol == s
    # a template table computed from the design raster agrees on the same cards
    design_table = TemplateTable.from_design(design)
    assert design_table.classify(observe(frames["B"])[0]).symbol == "B"


def test_l2_norm_option(table):
    l2 = TemplateTable(table.templates, norm="l2")
    lm = Landmark("K", 0.0, 0.0, -1.0)
    obs = observe(CeilingCamera([lm]).capture((0.03, 0.0, 0.5)))
    assert l2.classify(obs[0]).symbol == "K"
    p, q = table["K"].points, table["X"].points
    assert l2.distances(p)["X"] == pytest.approx(np.hypot(*(p - q).T).sum())


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pose_from_landmark_round_trip(seed):
    rng = np.random.default_rng(seed)
    lm = Landmark("2", rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi))
    cam = CeilingCamera([lm])
    while True:
        pose = np.array(
            [lm.x_m + rng.uniform(-0.15, 0.15), lm.y_m + rng.uniform(-0.08, 0.08),
             rng.uniform(-np.pi, np.pi)]
        )
        if cam.landmarks_in_view(pose, margin_px=3):
            break
    obs = observe(cam.capture(pose))
    est = pose_from_landmark(obs[0], lm)
    assert np.hypot(*(est[:2] - pose[:2])) < 2e-3
    assert abs(math.remainder(est[2] - pose[2], 2 * math.pi)) < math.radians(0.5)
    # theta = phi - alpha (section 4.1)
    assert est[2] == pytest.approx(math.remainder(lm.phi_rad - obs[0].alpha_rad, 2 * math.pi))


def test_errors(table):
    with pytest.raises(ValueError, match="None"):
        table.classify(None)
    with pytest.raises(ValueError, match=r"\(4, 2\)"):
        table.classify(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="at least one"):
        TemplateTable([])
    with pytest.raises(ValueError, match="distinct"):
        TemplateTable([Template("A", np.zeros((4, 2))), Template("A", np.ones((4, 2)))])
    with pytest.raises(ValueError, match="norm"):
        TemplateTable(table.templates, norm="max")
    with pytest.raises(ValueError, match="no complete landmark"):
        TemplateTable.from_frames({"A": np.full((480, 800, 3), 200, np.uint8)})
    with pytest.raises(ValueError, match="None"):
        pose_from_landmark(None, Landmark("A", 0, 0, 0))
    with pytest.raises(ValueError, match="RobotParams"):
        default_table("paper")


def test_scale_invariant_option_handles_a_higher_ceiling(table):
    scaled = TemplateTable(table.templates, scale_invariant=True)
    rng = np.random.default_rng(8)
    for s in "2MZ":
        lm = Landmark(s, 0.0, 0.0, rng.uniform(-np.pi, np.pi))
        cam = CeilingCamera([lm], true_metres_per_pixel=1.1 * RobotParams().metres_per_pixel)
        o = observe(cam.capture((0.01, 0.0, rng.uniform(-np.pi, np.pi))))[0]
        assert table.classify(o) is None or table.classify(o).symbol == s  # never misnamed
        assert scaled.classify(o).symbol == s
    with pytest.raises(ValueError, match="scale-invariant"):
        scaled.classify(np.zeros((4, 2)))


@pytest.mark.parametrize("seed, shares", [(2, "per_colour"), (1, "total")])
def test_mass_shares_reject_damaged_cards_that_land_near_another_template(table, seed, shares):
    """Beyond the paper: a cover over part of a glyph can move its feature points next
    to another template's; the half-plane pixel shares catch what the distance cannot."""
    from ceilnav.experiments import rejection_experiment

    plain = TemplateTable(table.templates, mass_tolerance=None)
    checked = TemplateTable(table.templates, mass_shares=shares)

    def misnamed(tab):
        # seed 2: a P whose bowl is painted over lands within F's radius (plain misnames it,
        # each colour's split, the default, rejects it); seed 1: a damaged 8 lands within
        # 6's radius (the shares of the whole mass reject it)
        d = rejection_experiment(np.random.default_rng(seed), table=tab, n_per_kind=1).damaged
        return int(np.sum((d.predicted != "") & (d.predicted != d.truth))), d

    n_plain, _ = misnamed(plain)
    n_checked, d = misnamed(checked)
    assert n_plain >= 1
    assert n_checked == 0
    assert np.sum(d.predicted == d.truth) > 0  # lightly damaged cards are still named


def test_mass_tolerance_is_validated():
    t = default_table()
    with pytest.raises(ValueError, match="mass_tolerance"):
        TemplateTable(t.templates, mass_tolerance=-1.0)


def test_the_shipped_default_table_equals_the_recomputed_one():
    # ceilnav/data/default_table.json, made for the paper's camera; stale after a change to
    # the cards, camera, colours or vision: `python -m ceilnav.cli.template_table` rewrites it
    from ceilnav.cli.template_table import stale_reason

    assert stale_reason() is None
    shipped = load_templates(RobotParams())
    assert shipped is not None and [t["symbol"] for t in shipped] == list(SYMBOLS)
    fresh = compute_default_table()
    t = default_table()  # the shipped numbers, not a recomputation
    for a, b, c in zip(shipped, t.templates, fresh.templates, strict=True):
        assert np.array_equal(a["points"], b.points) and a["fb_m"] == b.fb_m
        assert np.array_equal(a["mass_fractions"], b.mass_fractions)
        assert np.allclose(b.points, c.points, rtol=0, atol=1e-8)
    assert t.threshold_m == pytest.approx(fresh.threshold_m, abs=1e-8)
    assert t.nearest_neighbours().keys() == fresh.nearest_neighbours().keys()


def test_a_table_is_loaded_only_for_the_inputs_it_was_made_for(tmp_path):
    other = RobotParams(metres_per_pixel=0.0013)
    assert table_digest(other) != table_digest(RobotParams())
    assert load_templates(other) is None  # computed afresh by default_table(other)
    path = dump_templates(default_table().templates, RobotParams(), tmp_path / "t.json")
    back = load_templates(RobotParams(), path)
    assert [t["symbol"] for t in back] == list(SYMBOLS)
    for a, b in zip(back, default_table().templates, strict=True):
        assert np.array_equal(a["points"], b.points)  # floats round-trip exactly
    assert load_templates(other, path) is None
    assert load_templates(RobotParams(), tmp_path / "missing.json") is None
