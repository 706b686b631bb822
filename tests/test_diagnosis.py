"""check-ceiling's diagnosis: the share of views lost, the cause, where, what to do."""

import numpy as np
import pytest

from ceilnav.ceilings import METRES_PER_PIXEL, Ceiling, diagnose, recognition_margin_m, tile_grid
from ceilnav.recognition import default_table


def _striped(colour_bgr, period_px=245, width_px=25):
    img = np.full((980, 980, 3), (200, 203, 206), np.uint8)
    for r in range(0, 980, period_px):
        img[r:r + width_px] = colour_bgr
    return Ceiling("stripes", img, METRES_PER_PIXEL, np.zeros((980, 980), np.uint8))


def test_the_recognition_margin_is_the_default_tables_smallest_separation():
    m = recognition_margin_m()
    assert m == default_table().min_separation_m
    assert 0.005 < m < 0.05  # a centimetre, about: the cards' designed separation


def test_a_ceiling_that_defeats_the_vision_is_explained():
    # card-yellow stripes across the ceiling (and not marked as coloured, so cards are put
    # on them): the cards touching them are lost, and the diagnosis says so, where, and what
    # to do
    ceiling = _striped((62, 206, 232))
    d = diagnose(ceiling, np.random.default_rng(0), 12, symbols="AK7")
    assert d.survey.whole == 12 and d.lost_share > 0.5
    assert d.survey.misnamed == 0 and d.survey.bare_named == 0
    assert all(c.colour_gap_m < 0.01 for c in d.lost)
    for c in d.lost:
        assert c.symbol in "AK7" and c.cause in ("joined", "not whole")
        assert 0 <= c.photo_px[0] < 980 and 0 <= c.photo_px[1] < 980
    text = "\n".join(d.sentences())
    assert text.startswith(f"lost {len(d.lost)} of 12 whole-card views")
    assert "card-coloured region" in text and "where on the photo" in text
    assert "what to do: put the cards at least" in text
    assert "cards of another colour pair" in text  # 10 % of it is card yellow
    assert d.margin_m == recognition_margin_m()


def test_a_ceiling_the_vision_reads_says_nothing_defeats_it():
    d = diagnose(tile_grid(np.random.default_rng(0)), np.random.default_rng(1), 6)
    assert not d.lost and d.lost_share == 0.0
    assert d.sentences()[-1] == "nothing on this ceiling defeats the vision"


def test_places_on_a_photo_undo_the_mirrored_texture():
    from ceilnav.ceiling_photos import from_photo
    from ceilnav.ceilings.diagnosis import _photo_px

    photo = np.zeros((100, 150, 3), np.uint8)
    c = from_photo(photo, METRES_PER_PIXEL * 2)  # 300 x 200 px, mirrored into 600 x 400
    assert c.image_bgr.shape[:2] == (400, 600)
    s = c.metres_per_pixel
    for (u, v), (col0, row0) in (((10.0, 20.0), (10.0, 20.0)), ((590.0, 20.0), (9.0, 20.0)),
                                 ((10.0, 380.0), (10.0, 19.0))):
        col, row = _photo_px(c, np.array([u * s, -v * s]), photo.shape)
        assert (col, row) == (pytest.approx(col0 / 2), pytest.approx(row0 / 2))


def test_the_diagnosis_counts_the_views_as_the_survey_does():
    # one tally for both: on the same views diagnose's Survey is survey()'s, and every whole
    # view not named (or misnamed) is one lost card
    from ceilnav.ceilings import survey

    ceiling = _striped((62, 206, 232))
    d = diagnose(ceiling, np.random.default_rng(3), 8, symbols="AK")
    s = survey(ceiling, np.random.default_rng(3), 8, symbols="AK")
    assert d.survey == s
    assert (s.whole, s.half, s.bare) == (8, 2, 2)
    assert len(d.lost) >= s.whole - s.named
