import math
import re

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from ceilnav.features import feature_points_from_masks
from ceilnav.landmarks import (
    A4_M,
    DEFAULT_DESIGN,
    LABEL_BLUE,
    LABEL_NONE,
    LABEL_YELLOW,
    SYMBOLS,
    CardDesign,
    Landmark,
    cards_page_layout,
    design_separation,
    fb_arrow_card,
    iter_card_pages,
    write_cards_pdf,
)

#: Stated design guarantees (see the module docstring of ceilnav.landmarks).
MIN_FB_M = 0.020
MIN_NN_M = 0.010


@pytest.fixture(scope="module")
def separation():
    return design_separation(DEFAULT_DESIGN)


def test_symbols():
    assert SYMBOLS == "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ"
    assert len(set(SYMBOLS)) == 36


def test_f_b_margin_for_every_symbol(separation):
    assert set(separation["fb_m"]) == set(SYMBOLS)
    for sym, fb in separation["fb_m"].items():
        assert fb >= MIN_FB_M, sym
    assert separation["min_fb_m"] == pytest.approx(min(separation["fb_m"].values()))


def test_template_separation(separation):
    assert separation["min_nn_m"] >= MIN_NN_M
    # nearest neighbours are other symbols and the distance is symmetric
    for sym, (nn, dist) in separation["nn"].items():
        assert nn != sym
        assert separation["nn"][nn][1] <= dist + 1e-12


def test_default_design_numbers_as_documented(separation):
    # the DEFAULT row of the module docstring's table and the README's card paragraph
    fb, nn = separation["fb_m"], separation["nn"]
    assert min(fb, key=fb.get) == "7"
    assert separation["min_fb_m"] * 1000 == pytest.approx(22.5, abs=0.05)
    pair = min(nn, key=lambda s: nn[s][1])
    assert {pair, nn[pair][0]} == {"8", "A"}
    assert separation["min_nn_m"] * 1000 == pytest.approx(10.7, abs=0.05)
    assert DEFAULT_DESIGN.font == "sans" and DEFAULT_DESIGN.stroke_m == 0.016
    assert DEFAULT_DESIGN.glyph_box_m == (0.097, 0.138)
    assert DEFAULT_DESIGN.glyph_centre_m == (-0.024, -0.024)
    assert DEFAULT_DESIGN.stroke_m >= 8 * 1.225e-3  # the stroke survives blur: >= 8 camera px


def test_centred_glyph_breaks_f_ne_b_and_confuses_6_with_9():
    # the README's reason for the off-centre glyph: centred on a square card of the same
    # area, symmetric glyphs get F = B and 6, 9 (180-degree turns of each other) coincide
    side = math.sqrt(DEFAULT_DESIGN.width_m * DEFAULT_DESIGN.height_m)
    centred = CardDesign(width_m=side, height_m=side, glyph_box_m=DEFAULT_DESIGN.glyph_box_m,
                         glyph_centre_m=(0.0, 0.0))
    sep = design_separation(centred, symbols="069INOX")
    assert sep["nn"]["6"] == ("9", pytest.approx(0.0, abs=1e-4))
    for sym in "0INOX":
        assert sep["fb_m"][sym] < 1.225e-3, sym  # below one camera pixel


def test_feature_points_match_features_module_on_a_raster():
    # the design's analytic features agree with H2's feature points of a rendered card
    px_per_m = 2000.0
    for sym in "A0I":
        lab = DEFAULT_DESIGN.render_labels(sym, px_per_m)
        fp = feature_points_from_masks(lab == LABEL_BLUE, lab == LABEL_YELLOW, 1.0 / px_per_m)
        np.testing.assert_allclose(
            np.asarray(fp), DEFAULT_DESIGN.feature_points(sym), atol=1.5e-3
        )


def test_default_design_has_no_empty_half_plane():
    # the bisector of F and B crosses every glyph, so no point needs the empty convention
    for sym in SYMBOLS:
        lab = DEFAULT_DESIGN.render_labels(sym, 500.0)
        fp = feature_points_from_masks(lab == LABEL_BLUE, lab == LABEL_YELLOW, 1.0 / 500.0)
        assert fp.masses.min() > 100, sym


def test_feature_points_and_centres_consistent():
    for sym in "7QW":
        f, b = DEFAULT_DESIGN.centres(sym)
        feats = DEFAULT_DESIGN.feature_points(sym)
        assert feats.shape == (4, 2)
        # F1/F2 and B1/B2 lie on the B side (u > 0) and on the F side (u < 0)
        assert feats[0, 0] > 0 and feats[1, 0] > 0
        assert feats[2, 0] < 0 and feats[3, 0] < 0
        origin, beta = DEFAULT_DESIGN.landmark_frame(sym)
        np.testing.assert_allclose(origin, (f + b) / 2)
        assert beta == pytest.approx(math.atan2(b[1] - f[1], b[0] - f[0]))


def test_the_shipped_card_centres_equal_the_rasters():
    # ceilnav/data/card_centres.json spares a process rasterising all 36 cards for F and B;
    # `python -m ceilnav.cli.template_table` rewrites it after a change to the cards or font
    from ceilnav.landmarks import _raster

    stored = _raster.shipped_centres(_raster.design_digest(DEFAULT_DESIGN))
    assert stored is not None and list(stored) == list(SYMBOLS)
    for sym in SYMBOLS:
        f, b = DEFAULT_DESIGN.centres(sym)
        assert f is stored[sym][0] and b is stored[sym][1]  # the shipped numbers are used
        rf, rb = _raster.raster_centres(DEFAULT_DESIGN, sym)
        np.testing.assert_allclose(f, rf, rtol=0, atol=1e-12)
        np.testing.assert_allclose(b, rb, rtol=0, atol=1e-12)
    # another design is not covered by the file: its centres come from its raster
    other = CardDesign(width_m=0.15)
    assert _raster.shipped_centres(_raster.design_digest(other)) is None
    np.testing.assert_array_equal(other.centres("7")[0], _raster.raster_centres(other, "7")[0])


def test_card_fits_in_field_of_view_with_room():
    assert DEFAULT_DESIGN.diagonal_m < 0.588 * 0.6
    assert 0.15 <= max(DEFAULT_DESIGN.size_m) <= 0.30


def test_landmark_frame_in_world():
    for sym, phi in (("A", 0.3), ("S", -2.5), ("1", 3.0)):
        lm = Landmark(sym, 1.5, -0.7, phi)
        np.testing.assert_allclose(lm.origin, [1.5, -0.7])
        np.testing.assert_allclose((lm.F_world + lm.B_world) / 2, lm.origin, atol=1e-12)
        d = lm.B_world - lm.F_world
        assert math.atan2(d[1], d[0]) == pytest.approx(phi)
        corners = lm.corners_world()
        sides = np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1)
        w, h = lm.design.size_m
        np.testing.assert_allclose(sides, [w, h, w, h], atol=1e-12)


def test_landmark_validation():
    with pytest.raises(ValueError, match=re.escape(SYMBOLS)):
        Landmark("a", 0, 0, 0)
    with pytest.raises(ValueError, match=re.escape(SYMBOLS)):
        Landmark("AB", 0, 0, 0)
    with pytest.raises(ValueError, match=re.escape(SYMBOLS)):
        Landmark(7, 0, 0, 0)
    for bad in (math.nan, math.inf, -math.inf, "x", None):
        with pytest.raises(ValueError, match="finite"):
            Landmark("A", bad, 0, 0)
        with pytest.raises(ValueError, match="finite"):
            Landmark("A", 0, bad, 0)
        with pytest.raises(ValueError, match="finite"):
            Landmark("A", 0, 0, bad)
    with pytest.raises(ValueError, match="CardDesign"):
        Landmark("A", 0, 0, 0, design="big")
    with pytest.raises(ValueError, match="design's"):
        Landmark("Z", 0, 0, 0, design=CardDesign(symbols="ABC"))


def test_design_validation():
    with pytest.raises(ValueError, match="inside the card"):
        CardDesign(width_m=0.15, height_m=0.15, glyph_box_m=(0.1, 0.1), glyph_centre_m=(0.05, 0))
    with pytest.raises(ValueError, match="font"):
        CardDesign(font="comic")
    with pytest.raises(ValueError, match="width_m"):
        CardDesign(width_m=-0.1)
    with pytest.raises(ValueError, match="px_per_m"):
        DEFAULT_DESIGN.render_labels("A", 0)
    with pytest.raises(ValueError, match=re.escape(SYMBOLS)):
        DEFAULT_DESIGN.render_labels("?", 1000)


def test_render_labels_scale_and_values():
    for px_per_m in (500.0, 1000.0 / 1.225, 2000.0):
        lab = DEFAULT_DESIGN.render_labels("B", px_per_m)
        w, h = DEFAULT_DESIGN.size_m
        assert lab.shape == (math.ceil(h * px_per_m - 1e-9), math.ceil(w * px_per_m - 1e-9))
        assert set(np.unique(lab)) == {LABEL_YELLOW, LABEL_BLUE}
    padded = DEFAULT_DESIGN.render_labels("B", 500.0, pad_px=3)
    assert (padded[:3] == LABEL_NONE).all() and (padded[:, -3:] == LABEL_NONE).all()


def test_render_labels_rotation_rotates_the_blue_centroid():
    k = 1000.0
    lab0 = DEFAULT_DESIGN.render_labels("F", k)
    for rot in (0.4, math.pi / 2, -2.0):
        lab = DEFAULT_DESIGN.render_labels("F", k, rotation_rad=rot)

        def centroid(lab):
            r, c = np.nonzero(lab == LABEL_BLUE)
            rows, cols = lab.shape
            return np.array([c.mean() + 0.5 - cols / 2, rows / 2 - r.mean() - 0.5]) / k

        c0, c1 = centroid(lab0), centroid(lab)
        rot_m = np.array([[math.cos(rot), -math.sin(rot)], [math.sin(rot), math.cos(rot)]])
        np.testing.assert_allclose(c1, rot_m @ c0, atol=1.5 / k)
        assert abs((lab == LABEL_BLUE).sum() / (lab0 == LABEL_BLUE).sum() - 1) < 0.03


def test_render_coverage_area():
    k = 800.0
    card, blue = DEFAULT_DESIGN.render_coverage("M", k, supersample=4)
    w, h = DEFAULT_DESIGN.size_m
    assert card.sum() == pytest.approx(w * h * k * k, rel=0.01)
    blue_fine = (DEFAULT_DESIGN.render_labels("M", 4 * k) == LABEL_BLUE).sum() / 16
    assert blue.sum() == pytest.approx(blue_fine, rel=0.02)
    assert 0 <= blue.min() and blue.max() <= 1 and (blue <= card + 1e-6).all()


@pytest.mark.parametrize(
    "design",
    [
        CardDesign(width_m=0.15, height_m=0.15, glyph_box_m=(0.08, 0.09),
                   glyph_centre_m=(-0.025, 0.02), font="sans_condensed", stroke_m=0.008),
        CardDesign(width_m=0.30, height_m=0.22, glyph_box_m=(0.16, 0.18),
                   glyph_centre_m=(-0.05, 0.0), font="sans_wide", stroke_m=0.012, italic=True),
    ],
)
def test_other_card_sizes_and_fonts(design):
    lm = Landmark("K", 0.0, 0.0, 1.0, design=design)
    f, b = design.centres("K")
    assert np.hypot(*(f - b)) > 0.01
    assert lm.design.render_labels("K", 500.0).shape[1] == math.ceil(design.width_m * 500 - 1e-9)


def _block_glyph(symbol, height_px, width_px):
    # a user glyph: one bar per symbol index, deterministic
    mask = np.zeros((height_px, width_px), bool)
    i = SYMBOLS.index(symbol)
    mask[: height_px // 2, : max(1, (i + 1) * width_px // 37)] = True
    return mask


def _bad_glyph(symbol, height_px, width_px):
    return np.ones((3, 3), bool)


def test_user_glyph_callable():
    design = CardDesign(glyph_mask=_block_glyph)
    f, b = design.centres("Z")
    assert np.hypot(*(f - b)) > 0.005
    with pytest.raises(ValueError, match="shape"):
        CardDesign(glyph_mask=_bad_glyph).render_labels("A", 500.0)


def test_page_layout():
    lay = cards_page_layout(DEFAULT_DESIGN)
    assert lay["per_page"] >= 1
    big = CardDesign(width_m=0.27, height_m=0.18, glyph_box_m=(0.1, 0.1))
    assert cards_page_layout(big)["page_m"] == A4_M[::-1]
    largest = CardDesign(width_m=0.30, height_m=0.25, glyph_box_m=(0.1, 0.1))
    with pytest.raises(ValueError, match="A3"):
        cards_page_layout(largest)
    assert cards_page_layout(largest, paper="A3")["per_page"] == 1
    with pytest.raises(ValueError, match="paper"):
        cards_page_layout(big, paper="letter")


def test_card_pages_true_scale_and_mirrored():
    symbols = "A7"
    figs = list(iter_card_pages(DEFAULT_DESIGN, symbols, dpi=100))
    per_page = cards_page_layout(DEFAULT_DESIGN)["per_page"]
    assert len(figs) == math.ceil(len(symbols) / per_page)
    inch = 0.0254
    w, h = DEFAULT_DESIGN.size_m
    stroke_pt = DEFAULT_DESIGN.stroke_m / inch * 72
    seen = []
    for fig in figs:
        fw, fh = fig.get_size_inches() * inch
        assert sorted((fw, fh)) == pytest.approx(sorted(A4_M))
        for ax in fig.axes:
            pos = ax.get_position()
            assert pos.width * fw == pytest.approx(w, abs=1e-6)
            assert pos.height * fh == pytest.approx(h, abs=1e-6)
            assert ax.get_xlim() == pytest.approx((-w / 2, w / 2))
            sym = ax.get_label().split()[-1]
            seen.append(sym)
            # the glyph is vector: the design's polylines, mirrored, stroked at stroke_m
            # with round caps and joins
            lines = DEFAULT_DESIGN.glyph_polylines(sym)
            assert len(ax.lines) == len(lines)
            for drawn, line in zip(ax.lines, lines, strict=True):
                np.testing.assert_array_equal(drawn.get_xdata(), -line[:, 0])
                np.testing.assert_array_equal(drawn.get_ydata(), line[:, 1])
                assert drawn.get_linewidth() == pytest.approx(stroke_pt)
                assert drawn.get_solid_capstyle() == "round"
                assert drawn.get_solid_joinstyle() == "round"
            # and what is printed is what the rasteriser draws (mirrored): render the page
            dpi = 150.0
            canvas = FigureCanvasAgg(fig)
            fig.set_dpi(dpi)
            canvas.draw()
            rgb = np.asarray(canvas.buffer_rgba())[..., :3].astype(int)
            x0, y0 = pos.x0 * fw / inch * dpi, (1 - pos.y1) * fh / inch * dpi
            k = dpi / inch
            lab = DEFAULT_DESIGN.render_labels(sym, k)
            r0, c0 = round(y0), round(x0)
            crop = rgb[r0 : r0 + lab.shape[0], c0 : c0 + lab.shape[1]]
            blue = (crop[..., 2] > 150) & (crop[..., 0] < 100)  # the print blue
            want = (lab == LABEL_BLUE)[:, ::-1]
            assert (blue != want).sum() < 0.03 * want.sum(), sym
    assert seen == list(symbols)


def test_glyph_mask_cards_are_embedded_as_rasters():
    design = CardDesign(glyph_mask=_block_glyph)
    (fig,) = list(iter_card_pages(design, "K", dpi=100))
    (ax,) = fig.axes
    img = ax.images[0].get_array()
    lab = design.render_labels("K", 100 / 0.0254)
    blue = (img[..., 2] > 150) & (img[..., 0] < 100)
    np.testing.assert_array_equal(blue, (lab == LABEL_BLUE)[:, ::-1])


def test_write_cards_pdf(tmp_path):
    out = write_cards_pdf(tmp_path / "cards.pdf", symbols="AB0", dpi=100)
    data = out.read_bytes()
    assert data.startswith(b"%PDF")
    n_pages = len(re.findall(rb"/Type\s*/Page[^s]", data))
    per_page = cards_page_layout(DEFAULT_DESIGN)["per_page"]
    assert n_pages == math.ceil(3 / per_page)
    boxes = re.findall(rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]", data)
    assert len(boxes) == n_pages
    for bw, bh in boxes:
        pts = sorted((float(bw), float(bh)))
        assert pts == pytest.approx(sorted(v / 0.0254 * 72 for v in A4_M), abs=0.05)
    with pytest.raises(ValueError, match=re.escape(SYMBOLS)):
        write_cards_pdf(tmp_path / "bad.pdf", symbols="a")
    assert not (tmp_path / "bad.pdf").exists()


def _pdf_streams(data: bytes) -> list[bytes]:
    import zlib

    out = []
    for m in re.finditer(rb"stream\r?\n(.*?)endstream", data, re.S):
        try:
            out.append(zlib.decompress(m.group(1)))
        except zlib.error:
            pass
    return out


_NUM = rb"(-?[\d.]+)"


def _pdf_arrows_and_cards(data: bytes):
    """(arrow polygon in points, card rectangle x, y, w, h in points) per card of a PDF."""
    found = []
    for s in _pdf_streams(data):
        # each card's artists are clipped to its rectangle; the arrow is the 7-point
        # polygon filled in the mark grey
        pat = (rb"q " + _NUM + rb" " + _NUM + rb" " + _NUM + rb" " + _NUM
               + rb" re W n\s+0\.15\s+g 0\.15 G 0\.15 g\s+((?:-?[\d.]+ -?[\d.]+ [ml]\s+){7})h\s+f")
        for m in re.finditer(pat, s):
            rect = [float(v) for v in m.groups()[:4]]
            pts = np.array([float(v) for v in re.findall(rb"-?[\d.]+", m.group(5))]).reshape(7, 2)
            found.append((pts, rect))
    return found


def _tip_and_tail(pts: np.ndarray):
    """Arrow tip and tail mid-point of a polygon arrow (the tip stands alone at its end)."""
    c = pts - pts.mean(axis=0)
    axis = np.linalg.svd(c)[2][0]
    p = c @ axis
    order = np.argsort(p)
    if p[order[1]] - p[order[0]] > p[order[-1]] - p[order[-2]]:
        order = order[::-1]  # the lone vertex is the tip
    tip = pts[order[-1]]
    tail = pts[order[:2]].mean(axis=0)
    return tip, tail


@pytest.mark.parametrize("mirror", [True, False])
def test_printed_arrow_gives_the_cards_phi(tmp_path, mirror):
    symbols = "7AQ"
    data = write_cards_pdf(tmp_path / "c.pdf", symbols=symbols, mirror=mirror).read_bytes()
    cards = _pdf_arrows_and_cards(data)
    assert len(cards) == len(symbols)  # one vector arrow per card
    pt_per_m = 72 / 0.0254
    sx = -1.0 if mirror else 1.0
    for sym, (pts, (x, y, w, h)) in zip(symbols, cards, strict=True):
        assert (w, h) == pytest.approx((DEFAULT_DESIGN.width_m * pt_per_m,
                                        DEFAULT_DESIGN.height_m * pt_per_m), abs=0.01)
        tip, tail = _tip_and_tail(pts)
        centre = np.array([x + w / 2, y + h / 2])
        f, b = (centre + np.array([sx * p[0], p[1]]) * pt_per_m
                for p in DEFAULT_DESIGN.centres(sym))
        u = (tip - tail) / np.hypot(*(tip - tail))
        for p in (f, b):  # the arrow runs through the printed F and B ...
            r = p - tail
            assert abs(u[0] * r[1] - u[1] * r[0]) < 0.05  # points (1/72 inch)
        assert (b - f) @ u > 0  # ... and points from F to B
        # stuck printed side down, the page seen from above is mirrored in x: the map view
        alpha_page = math.atan2(u[1], u[0])
        seen_from_above = math.atan2(u[1], -u[0])
        beta = DEFAULT_DESIGN.landmark_frame(sym)[1]
        if mirror:  # the camera sees the design: the arrow's map direction is its F->B angle
            assert math.remainder(seen_from_above - beta, math.tau) == pytest.approx(0, abs=1e-4)
        else:  # the page shows the design unmirrored
            assert math.remainder(alpha_page - beta, math.tau) == pytest.approx(0, abs=1e-4)


def test_printed_arrow_is_a_phi_a_landmark_would_have():
    # a card stuck with its card x axis along the map's x axis has phi = the F->B angle;
    # the arrow's edge points lie along phi in the world
    sym = "G"
    tail, head, f, b = fb_arrow_card(DEFAULT_DESIGN, sym)
    lm = Landmark(sym, 1.0, 2.0, DEFAULT_DESIGN.landmark_frame(sym)[1])
    assert lm.card_pose_world[2] == pytest.approx(0.0, abs=1e-12)
    t_w, h_w = lm.card_to_world(np.stack([tail, head]))
    assert math.atan2(*(h_w - t_w)[::-1]) == pytest.approx(lm.phi_rad, abs=1e-9)
    half = np.array(DEFAULT_DESIGN.size_m) / 2
    u = (head - tail) / np.hypot(*(head - tail))
    for p, out in ((tail, -u), (head, u)):  # edge to edge, 5 mm (along it) inside the card
        assert np.max(np.abs(p + 0.005 * out) - half) == pytest.approx(0.0, abs=1e-9)
        assert np.max(np.abs(p) - half) < 0


def test_no_marks_prints_no_arrow(tmp_path):
    data = write_cards_pdf(tmp_path / "c.pdf", symbols="7", marks=False).read_bytes()
    assert _pdf_arrows_and_cards(data) == []


def test_write_cards_pdf_ignores_global_rc(tmp_path):
    import matplotlib as mpl

    from ceilnav.plotting import set_style

    clean = write_cards_pdf(tmp_path / "clean.pdf", symbols="7A").read_bytes()
    with mpl.rc_context():
        set_style()  # savefig.bbox = "tight" among others
        mpl.rcParams.update({"lines.linewidth": 9.0, "font.size": 30, "patch.linewidth": 4})
        styled = write_cards_pdf(tmp_path / "styled.pdf", symbols="7A").read_bytes()
        assert mpl.rcParams["savefig.bbox"] == "tight"  # left as it was
    box = rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]"
    assert re.findall(box, styled) == re.findall(box, clean)
    assert _pdf_streams(styled) == _pdf_streams(clean)


def test_letter_paper():
    layout = cards_page_layout(DEFAULT_DESIGN, "letter")
    assert sorted(layout["page_m"]) == pytest.approx([8.5 * 0.0254, 11 * 0.0254])
    assert layout["per_page"] == 1
