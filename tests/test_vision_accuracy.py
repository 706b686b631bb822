"""F and B against the card as rendered, on every ceiling, clean and degraded.

The bounds were measured on the vision before it was made faster (the same
seeded views, the same code below); a faster vision must not read the cards
less accurately. Each bound is the measured figure plus 0.01 px (mean) or
0.05 px (worst view): room for rounding-level changes, not for a worse reader.
"""

import numpy as np
import pytest
from test_vision import rendered_truth  # the rendered F, B: one helper for both files

from ceilnav.camera import REALISTIC_CAMERA, CeilingCamera
from ceilnav.ceilings import GENERATORS, views
from ceilnav.experiments.ceiling_rates import CEILING_DEGRADATION
from ceilnav.robot import RobotParams
from ceilnav.vision import observe

N_VIEWS = 12
SEED = 5
CONDITIONS = {"clean": None, "realistic": REALISTIC_CAMERA, "moderate": CEILING_DEGRADATION}

#: Measured before the speed work (mean, worst view) of max(|F err|, |B err|), px, over the
#: N_VIEWS whole-card views of every ceiling that the vision found, and the views it found.
BASELINE = {
    ('plain', 'clean'): (0.016, 0.036, 12),
    ('plain', 'realistic'): (0.060, 0.111, 12),
    ('plain', 'moderate'): (0.080, 0.151, 12),
    ('tile grid, light bars', 'clean'): (0.028, 0.081, 12),
    ('tile grid, light bars', 'realistic'): (0.058, 0.128, 12),
    ('tile grid, light bars', 'moderate'): (0.059, 0.117, 12),
    ('tile grid, dark bars', 'clean'): (0.081, 0.197, 12),
    ('tile grid, dark bars', 'realistic'): (0.129, 0.321, 12),
    ('tile grid, dark bars', 'moderate'): (0.102, 0.178, 12),
    ('acoustic tiles', 'clean'): (0.062, 0.123, 12),
    ('acoustic tiles', 'realistic'): (0.074, 0.167, 12),
    ('acoustic tiles', 'moderate'): (0.078, 0.176, 12),
    ('plaster', 'clean'): (0.046, 0.120, 12),
    ('plaster', 'realistic'): (0.078, 0.210, 12),
    ('plaster', 'moderate'): (0.090, 0.311, 12),
    ('wood panels', 'clean'): (0.067, 0.154, 12),
    ('wood panels', 'realistic'): (0.085, 0.176, 12),
    ('wood panels', 'moderate'): (0.146, 0.203, 12),
    ('metal panels', 'clean'): (0.045, 0.117, 12),
    ('metal panels', 'realistic'): (0.120, 0.238, 12),
    ('metal panels', 'moderate'): (0.114, 0.231, 12),
    ('light panels', 'clean'): (0.077, 0.296, 12),
    ('light panels', 'realistic'): (0.050, 0.111, 12),
    ('light panels', 'moderate'): (0.063, 0.101, 12),
    ('vents and sprinklers', 'clean'): (0.071, 0.294, 12),
    ('vents and sprinklers', 'realistic'): (0.102, 0.466, 12),
    ('vents and sprinklers', 'moderate'): (0.097, 0.307, 12),
    ('cable trays', 'clean'): (0.156, 0.387, 12),
    ('cable trays', 'realistic'): (0.198, 0.658, 12),
    ('cable trays', 'moderate'): (0.213, 0.608, 12),
    ('signs', 'clean'): (0.027, 0.046, 12),
    ('signs', 'realistic'): (0.043, 0.075, 12),
    ('signs', 'moderate'): (0.058, 0.112, 12),
}


def errors(ceiling_name, condition, reader=observe):
    """max(|F err|, |B err|) (px) of every whole-card view ``reader`` found (observe's default)."""
    params = RobotParams()
    rng = np.random.default_rng(SEED)
    ceiling = None if ceiling_name == "plain" else GENERATORS[ceiling_name](rng)
    scene = {} if ceiling is None else {"ceiling_image": ceiling.image_bgr,
                                        "ceiling_metres_per_pixel": ceiling.metres_per_pixel}
    from ceilnav.ceilings import tile_grid

    placing = ceiling if ceiling is not None else tile_grid(np.random.default_rng(0))
    out = []
    for v in views(placing, rng, N_VIEWS, n_half=0, n_bare=0):
        lm = v.landmarks[0]
        cam = CeilingCamera([lm], params, **scene)
        frame = cam.capture(v.robot_pose_world, CONDITIONS[condition],
                            np.random.default_rng(v.seed))
        F, B = rendered_truth(lm, v.robot_pose_world, params)
        obs = [o for o in reader(frame, params) if o.complete]
        if obs:
            o = min(obs, key=lambda o: float(np.hypot(*(o.F_px - F))))
            out.append(max(float(np.hypot(*(o.F_px - F))), float(np.hypot(*(o.B_px - B)))))
    return np.array(out)


CEILINGS = ("plain",) + tuple(GENERATORS)


@pytest.mark.parametrize("condition", tuple(CONDITIONS))
@pytest.mark.parametrize("ceiling_name", CEILINGS)
def test_fb_error_no_worse_than_measured(ceiling_name, condition):
    mean0, worst0, found0 = BASELINE[(ceiling_name, condition)]
    e = errors(ceiling_name, condition)
    assert e.size >= found0
    assert float(e.mean()) <= mean0 + 0.01
    assert float(e.max()) <= worst0 + 0.05


#: docs/performance.md ("The reference reader"): the bench's checkless reader, mean error (px)
#: and views called whole, against the same seeded views as above.
REFERENCE_READER = {
    ("plain", "clean"): (0.023, 12), ("plain", "realistic"): (0.062, 12),
    ("tile grid, light bars", "clean"): (0.046, 12),
    ("tile grid, light bars", "realistic"): (0.070, 12),
}


def test_the_reference_reader_reads_the_bench_ceilings_but_not_a_textured_one():
    # what docs/performance.md says of the reader the bench prints: near the pipeline's
    # accuracy on the bench's ceilings, yet over the pipeline's bound on realistic tile
    # frames (the colour gate and rim model earn their time), and pixels off on acoustic
    # tiles, whose texture its ceiling colour does not model (the checks it leaves out)
    from ceilnav.experiments.bench import reference_reader

    for (name, condition), (mean, found) in REFERENCE_READER.items():
        e = errors(name, condition, reference_reader)
        assert e.size == found and abs(float(e.mean()) - mean) < 0.0015, (name, condition)
    mean0 = BASELINE[("tile grid, light bars", "realistic")][0]
    assert REFERENCE_READER[("tile grid, light bars", "realistic")][0] > mean0 + 0.01
    for condition in ("clean", "realistic"):
        e = errors("acoustic tiles", condition, reference_reader)
        assert 5 <= e.size <= 6 and 3.6 <= float(e.mean()) <= 4.2, condition  # 3.7-4.1 px


#: docs/performance.md ("Where the targets stand"): whole cards (of 36 per ceiling) the
#: reference reader names in ``ceiling_rates`` / ``clutter_rates`` at their defaults but the
#: condition (noise-free, realistic), where the pipeline names all 36 of every one.
REFERENCE_RATES = {
    "noise-free": {
        "acoustic tiles": 1, "cable trays": 20, "light panels": 33, "metal panels": 0,
        "plaster": 28, "signs": 36, "tile grid, dark bars": 7, "tile grid, light bars": 36,
        "vents and sprinklers": 24, "wood panels": 36,
        "warm wood": 2, "posters": 7, "warm lights": 8, "ducts": 3,
    },
    "realistic": {
        "acoustic tiles": 0, "cable trays": 15, "light panels": 33, "metal panels": 0,
        "plaster": 21, "signs": 36, "tile grid, dark bars": 7, "tile grid, light bars": 36,
        "vents and sprinklers": 24, "wood panels": 36,
        "warm wood": 1, "posters": 6, "warm lights": 5, "ducts": 2,
    },
}


@pytest.mark.parametrize("condition", tuple(REFERENCE_RATES))
def test_the_checks_the_reference_reader_leaves_out_are_what_names_the_cards(condition):
    # the checks the speed targets would have to do without: the reference reader, scored
    # on the rate studies' own views, names the cards of the bench's two ceilings and few of
    # the textured and cluttered ones; the pipeline names every one, and neither misnames
    from ceilnav.experiments.bench import reference_reader
    from ceilnav.experiments.ceiling_rates import ceiling_rates, clutter_rates

    degradation = {"noise-free": None, "realistic": REALISTIC_CAMERA}[condition]
    for reader in (reference_reader, None):
        rates = [ceiling_rates(degradation=degradation, aruco=False, reader=reader)]
        if reader is not None:  # the pipeline's 144 of 144 on these clutter views, none
            # misnamed: tests/test_readme_claims.py::test_the_readmes_clutter_table
            rates.append(clutter_rates(n_views=36, n_bare=9, degradation=degradation,
                                       reader=reader))
        named = {n: s.named for r in rates for n, s in zip(r.generators, r.ours, strict=True)}
        for r in rates:
            for s in r.ours:
                assert s.whole == 36 and s.misnamed == 0 and s.half_named == 0
                assert s.bare_named == 0
        if reader is None:
            assert set(named.values()) == {36}, named
        else:
            assert named == REFERENCE_RATES[condition]


if __name__ == "__main__":  # print the baseline table of today's vision
    for c in CEILINGS:
        for k in CONDITIONS:
            e = errors(c, k)
            print(f"    ({c!r}, {k!r}): ({e.mean():.3f}, {e.max():.3f}, {e.size}),", flush=True)
