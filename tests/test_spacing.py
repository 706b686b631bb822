"""The landmark-spacing Monte Carlo: trials, cells, Wilson intervals, the design number."""

import math

import numpy as np
import pytest

from ceilnav.routemap import RouteMap
from ceilnav.sim.floor import floor_from_map
from ceilnav.spacing import (
    AcquisitionCell,
    LegBatch,
    LegRecord,
    LegTrialConfig,
    acquisition_table,
    leg_batch,
    leg_trial,
    max_spacing_m,
    spacing_configs,
    spacing_study,
    wilson_interval,
)


def test_short_legs_acquire_long_crooked_legs_miss():
    rng = np.random.default_rng(3)
    short = [leg_trial(LegTrialConfig(1.0), rng) for _ in range(3)]
    assert all(r.acquired for r in short)
    assert all(abs(r.cross_track_m) < 0.05 for r in short)
    # a 4 deg heading error at 8 m puts the card 0.56 m aside: out of the 0.59 m tall view
    rng = np.random.default_rng(4)
    crooked = [leg_trial(LegTrialConfig(8.0, heading_sigma_rad=math.radians(4)), rng)
               for _ in range(3)]
    assert sum(r.acquired for r in crooked) < 3
    assert max(abs(r.cross_track_m) for r in crooked) > 0.2


def test_trials_are_deterministic_for_a_seed():
    cfg = LegTrialConfig(2.0, "carpet", "drift", 0.02, profile="trapezoidal")
    a = leg_trial(cfg, np.random.default_rng(11))
    b = leg_trial(cfg, np.random.default_rng(11))
    assert a == b
    assert a.slip_m < 1e-3                              # the ramped start does not slip


def test_config_bounds():
    with pytest.raises(ValueError, match="leg_m"):
        LegTrialConfig(0.0)
    with pytest.raises(ValueError, match="level of 'radius'"):
        LegTrialConfig(1.0, imperfection="radius", level=0.5)
    with pytest.raises(ValueError, match="floor"):
        LegTrialConfig(1.0, floor="lava")
    with pytest.raises(ValueError, match="trials"):
        spacing_configs([1.0], trials=0)
    legs = spacing_configs([1.0, 2.0], floors=("tile", "wet"), trials=25)
    assert len(legs) == 100 and legs[0] == legs[24] and legs[25].leg_m == 2.0
    assert legs[50].floor == "wet"


def test_wilson_interval_and_the_design_number():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and 0.27 < hi < 0.29                 # the textbook 10-trial bound
    lo, _ = wilson_interval(400, 400)
    assert lo > 0.99                                       # 400 of 400 proves 99 %
    lo, _ = wilson_interval(200, 200)
    assert lo < 0.99                                       # 200 of 200 does not
    recs = [LegRecord(LegTrialConfig(L), ok, 2, 0.0, 0.0, 0.0)
            for L, ok in [(1.0, True)] * 400 + [(2.0, True)] * 400 + [(3.0, False)] * 5
            + [(3.0, True)] * 395]
    cells = acquisition_table(recs)
    assert [c.leg_m for c in cells] == [1.0, 2.0, 3.0]
    assert isinstance(cells[0], AcquisitionCell) and cells[2].acquired == 395
    assert max_spacing_m(cells) == 2.0


def test_a_map_may_carry_a_floor():
    text = ('{"landmarks": [{"symbol": "A", "x_m": 0, "y_m": 0, "phi_deg": 0},'
            ' {"symbol": "B", "x_m": 2, "y_m": 0, "phi_deg": 0}], "links": [["A", "B"]],'
            ' "floor": {"base": "tile", "zones": [{"polygon_m": [[0.5, -0.5], [1.5, -0.5],'
            ' [1.5, 0.5], [0.5, 0.5]], "surface": "wet"}]}}')
    floor = floor_from_map(RouteMap.loads(text))
    assert floor.surface_at(1.0, 0.0).name == "wet"
    assert floor_from_map(RouteMap.loads(text.replace('"floor"', '"notes"'))) is None
    bad = text.replace('"wet"', '"lava"')
    with pytest.raises(ValueError, match="unknown surface 'lava'"):
        floor_from_map(RouteMap.loads(bad))


def test_batched_legs_tell_the_same_story_as_single_legs():
    cell = LegTrialConfig(6.0, "tile", "radius", 0.02)
    batched = leg_batch(LegBatch((cell,) * 60), np.random.default_rng(0))
    single = [leg_trial(cell, np.random.default_rng(k)) for k in range(12)]
    rate_b = np.mean([r.acquired for r in batched])
    rate_s = np.mean([r.acquired for r in single])
    assert 0.2 < rate_b < 0.9 and 0.1 < rate_s < 0.95       # a marginal cell for both
    spread_b = np.std([r.cross_track_m for r in batched])
    spread_s = np.std([r.cross_track_m for r in single])
    assert 0.4 < spread_b / spread_s < 2.5


def test_study_records_in_the_order_of_the_legs():
    legs = spacing_configs([3.0, 1.0], trials=6) + [LegTrialConfig(2.0, profile="trapezoidal")]
    records = spacing_study(legs, seed=5, batch=4, progress=False)
    assert [r.config for r in records] == legs
    assert all(r.acquired for r in records)
    again = spacing_study(legs, seed=5, batch=4, progress=False)
    assert again == records
    # a mixed batch judges each leg on its own budget: the 1 m legs match their own batch
    alone = spacing_study(legs[6:12], seed=5, batch=6, progress=False)
    assert [r.frames_whole > 0 for r in alone] == [True] * 6


def test_the_docs_quote_the_design_chart_study():
    from pathlib import Path

    from ceilnav.experiments.physics import SPACING_STUDY

    text = " ".join((Path(__file__).resolve().parents[1] / "docs" / "physics.md").read_text().split())
    full = SPACING_STUDY["sizes"]["full"]
    assert f"({full['trials']} legs per point" in text
    assert f"at least {100 * full['required']:g} % of legs acquire" in text
    assert "N(0, 0.5°)" in text and math.isclose(LegTrialConfig(1.0).heading_sigma_rad,
                                                   math.radians(0.5))


def test_the_study_has_friction_and_profile_series_in_their_own_panel():
    from ceilnav.experiments.physics import SPACING_STUDY, panel_cells, spacing_series

    panel = SPACING_STUDY["panels"]["friction and profile"]
    mus = sorted({lv for _, kind, lv, _ in panel if kind == "friction"})
    assert mus == [0.1, 0.2, 0.3, 0.5]
    assert ("tile", "none", 0.0, "trapezoidal") in panel      # tile's own mu, both starts
    for floor, kind, level, _ in panel:                        # every level has both profiles
        assert {p for f, k, lv, p in panel if (f, k, lv) == (floor, kind, level)} == {
            "rectangular", "trapezoidal"}
    series = SPACING_STUDY["series"]
    assert len(series) == len(set(series)) and set(panel) <= set(series)
    assert spacing_series("smoke") == tuple(p[0] for p in SPACING_STUDY["panels"].values())
    with pytest.raises(ValueError, match="size must be one of"):
        spacing_series("huge")
    recs = [LegRecord(LegTrialConfig(L, "tile", kind, lv, profile=prof), True, 2, 0.0, 0.0, 0.0)
            for L in (2.0, 3.0) for _, kind, lv, prof in panel[:3]]
    mine = panel_cells(acquisition_table(recs), "friction and profile")
    assert [(c.level, c.profile, c.leg_m) for c in mine] == [
        (0.1, "rectangular", 2.0), (0.1, "rectangular", 3.0), (0.1, "trapezoidal", 2.0),
        (0.1, "trapezoidal", 3.0), (0.2, "rectangular", 2.0), (0.2, "rectangular", 3.0)]
    assert panel_cells(acquisition_table(recs), "imperfections") == []
    with pytest.raises(ValueError, match="panel must be one of"):
        panel_cells([], "colour")


def test_profile_pairs_share_the_draws_and_differ_at_the_start():
    from ceilnav.experiments.physics import profile_pairs

    pairs = profile_pairs(0.1, leg_m=3.0, n=24, seed=1)
    rect, trap = pairs.unexplained_m["rectangular"], pairs.unexplained_m["trapezoidal"]
    assert rect.shape == trap.shape == (24,)
    # the abrupt start on mu 0.1 slips centimetres and turns the robot; the ramp far less
    assert pairs.slip_m["trapezoidal"].mean() < 0.15 * pairs.slip_m["rectangular"].mean()
    assert np.sqrt(np.mean(trap ** 2)) < 0.25 * np.sqrt(np.mean(rect ** 2))
    assert np.sqrt(np.mean(rect ** 2)) > 0.02
    # on tile the ramped legs drive straight along the drawn heading: the draws are shared
    tile = profile_pairs(0.6, leg_m=3.0, n=8, seed=1)
    assert np.abs(tile.unexplained_m["trapezoidal"]).max() < 1e-3
    with pytest.raises(ValueError, match="n must be"):
        profile_pairs(0.3, n=0)
