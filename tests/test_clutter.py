"""Cards touched by coloured clutter: wood, posters, warm lights, ducts."""

import numpy as np
import pytest

from ceilnav.camera import REALISTIC_CAMERA, CeilingCamera
from ceilnav.ceilings import CLUTTER_GENERATORS, touching_views
from ceilnav.ceilings.clutter import _footprint
from ceilnav.experiments.ceiling_rates import CEILING_DEGRADATION, clutter_rates

#: whole cards per clutter ceiling and condition in the seeded samples
SAMPLE = 24


@pytest.mark.parametrize("name", sorted(CLUTTER_GENERATORS))
def test_generators_are_seeded_repeating_and_mark_their_clutter(name):
    a = CLUTTER_GENERATORS[name](np.random.default_rng(4))
    b = CLUTTER_GENERATORS[name](np.random.default_rng(4))
    np.testing.assert_array_equal(a.image_bgr, b.image_bgr)
    assert a.image_bgr.shape[:2] == a.coloured.shape
    share = np.count_nonzero(a.coloured) / a.coloured.size
    assert 0.03 < share < 0.8  # clutter, not a coloured ceiling


@pytest.mark.parametrize("name", sorted(CLUTTER_GENERATORS))
def test_touching_views_put_the_card_beside_the_clutter_never_on_it(name):
    c = CLUTTER_GENERATORS[name](np.random.default_rng(5))
    clutter = c.coloured > 0
    for v in touching_views(c, np.random.default_rng(6), 6, n_bare=0):
        corners = v.landmarks[0].corners_world()
        rows, cols, inside = _footprint(c, corners, 0.0)
        assert not clutter[np.ix_(rows, cols)][inside].any()
        rows, cols, near = _footprint(c, corners, 0.005)
        assert clutter[np.ix_(rows, cols)][near].any()
        cam = CeilingCamera([v.landmarks[0]], ceiling_image=c.image_bgr,
                            ceiling_metres_per_pixel=c.metres_per_pixel)
        assert cam.landmarks_in_view(v.robot_pose_world, margin_px=4)
    with pytest.raises(ValueError, match="no clutter"):
        from ceilnav.ceilings import tile_grid

        touching_views(tile_grid(np.random.default_rng(0)), np.random.default_rng(0), 1)


@pytest.mark.parametrize("degradation", [None, REALISTIC_CAMERA, CEILING_DEGRADATION],
                         ids=["clean", "realistic", "moderate"])
def test_cards_touched_by_clutter_are_named_and_nothing_else(degradation):
    # the card is told from clutter of another hue by its own hues (its yellow where it meets
    # its blue: an amber lamp's rim is 10 deg off it) and by its blue lying inside its yellow
    # field (a blue duct or poster at its edge is not its ink): >= 95 % named on each
    r = clutter_rates(seed=7, n_views=SAMPLE, n_bare=6, degradation=degradation)
    for name, s in zip(r.generators, r.ours, strict=True):
        assert s.misnamed == 0 and s.bare_named == 0, (name, s)
        assert s.named >= 0.95 * s.whole, (name, s)
    with pytest.raises(ValueError, match="unknown clutter"):
        clutter_rates(generators=["lava"])


def test_a_rate_study_scores_another_reader_or_says_why_not():
    from ceilnav.ceilings import recogniser
    from ceilnav.experiments.bench import reference_reader
    from ceilnav.vision import VisionParams

    with pytest.raises(ValueError, match="reader must be a callable"):
        recogniser(reader="observe")
    with pytest.raises(ValueError, match="not both"):
        recogniser(vision=VisionParams(), reader=reference_reader)
    # the reader's observations are what is scored: a reader that sees nothing names nothing
    r = clutter_rates(n_views=2, n_bare=1, degradation=None, generators=["ducts"],
                      reader=lambda frame, params: [])
    assert (r.ours[0].whole, r.ours[0].named, r.ours[0].bare) == (2, 0, 1)
