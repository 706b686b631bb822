"""The map-building studies: survey accuracy per floor and sensor set, start anywhere, a missed leg.

Each study runs at its smoke size into a temporary folder: the file passes its schema and its
figure draws it. The statistics helpers are checked on samples whose answer is known.
"""

import math

import matplotlib as mpl
import numpy as np
import pytest

from ceilnav import figures, results
from ceilnav.mapping.graph import compass_places
from ceilnav.mapping.study import (
    ACCURACY_STUDY,
    ELLIPSE_SIGMA,
    accuracy_trial,
    path_bins,
    quantile_interval,
    survey_accuracy_results,
)


def test_the_order_statistic_interval_covers_the_true_quantile_at_its_level():
    # exponential samples: the true median is ln 2, the true 90 % quantile ln 10
    rng = np.random.default_rng(3)
    for q, truth in ((0.5, math.log(2.0)), (0.9, math.log(10.0))):
        hits = 0
        for _ in range(400):
            est, low, high = quantile_interval(rng.exponential(size=60), q)
            assert low is not None and high is not None and low <= est <= high
            hits += low <= truth <= high
        assert hits / 400 >= 0.92  # at least 95 % by construction; 400 draws' spread


def test_a_bound_the_sample_cannot_give_is_none_and_bad_input_is_refused():
    # four values: the chance that all four lie on one side of the median is 1/16 > 2.5 %
    est, low, high = quantile_interval([1.0, 2.0, 3.0, 4.0], 0.5)
    assert est == 2.5 and low is None and high is None
    # 35 values cannot bound the 90 % quantile from above at 95 % (0.9^35 > 2.5 %); 36 can
    _, low, high = quantile_interval(np.arange(35.0), 0.9)
    assert low is not None and high is None
    assert quantile_interval(np.arange(36.0), 0.9)[2] is not None
    for bad in ([], [1.0, math.nan]):
        with pytest.raises(ValueError, match="finite value"):
            quantile_interval(bad, 0.5)
    with pytest.raises(ValueError, match=r"\(0, 1\)"):
        quantile_interval([1.0], 1.0)


def test_path_bins_take_each_card_once_by_the_path_driven_to_it():
    cards = [{"error_m": [0.003, 0.004], "path_m": 2.0}, {"error_m": [0.0, 0.01], "path_m": 12.0},
             {"error_m": [0.0, 0.03], "path_m": 14.0}, {"error_m": [0.0, 0.05], "path_m": 40.0}]
    rows = path_bins(cards)
    assert [r["n"] for r in rows] == [1, 2, 1] and sum(r["n"] for r in rows) == len(cards)
    assert rows[0]["median_m"] == pytest.approx(0.005) and rows[1]["median_m"] == 0.02
    assert rows[-1]["hi_m"] is None  # the last bin is open


def test_compass_key_frames_are_grouped_by_place():
    xy = [(0.0, 0.0), (0.3, 0.1), (2.0, 0.0), (0.1, -0.2), (2.5, 0.4), (5.0, 5.0)]
    place = compass_places(xy, 1.0)
    assert place.tolist() == [0, 0, 1, 0, 1, 2]


def test_unknown_sizes_and_sensor_sets_are_refused():
    with pytest.raises(ValueError, match="size must be one of"):
        survey_accuracy_results("huge")
    with pytest.raises(ValueError, match="sensors must be one of"):
        accuracy_trial(("tile", "lidar", 0, 1, 0.01, 0.01))
    from ceilnav.experiments.recovery import missed_leg_results, start_anywhere_results

    for run in (start_anywhere_results, missed_leg_results):
        with pytest.raises(ValueError, match="size must be one of"):
            run("huge")


def test_the_accuracy_study_at_smoke_size_writes_a_file_its_figure_draws(tmp_path):
    """One survey with gyro and compass on tile: every card found, honest ellipses.

    The same robot and seed as the CI run, whose compass factors, before they weighed a
    place's readings as one look at its field, put no card inside its 3-sigma ellipse.
    """
    path = results.recompute("survey_accuracy", "smoke", data_dir=tmp_path)
    res = results.load_results(path, study="survey_accuracy")
    z = ACCURACY_STUDY["sizes"]["smoke"]
    rec = res.records
    (cell,) = rec["cells"]
    (survey,) = rec["surveys"]
    assert (cell["floor"], cell["sensors"]) == (z["floors"][0], z["sensors"][0])
    assert survey["found"] == 5 and not survey["missed"] and cell["complete"] == 1
    paths = [c["path_m"] for c in survey["cards"]]
    assert all(0.0 < p < survey["path_length_m"] for p in paths)
    # the compass's factors weigh a place's readings as one look at its field: the ellipses hold
    inside = sum(c["mahalanobis"] <= ELLIPSE_SIGMA for c in survey["cards"])
    assert cell["inside"] == inside >= len(survey["cards"]) - 1
    errors = [math.hypot(*c["error_m"]) for c in survey["cards"]]
    assert cell["position_m"]["median"] == pytest.approx(float(np.median(errors)))
    fig = figures.make("mapping_accuracy", data_dir=tmp_path)
    try:
        assert len(fig.get_axes()) == 4
    finally:
        mpl.pyplot.close(fig)


def test_the_recovery_studies_at_smoke_size_write_files_their_figure_draws(tmp_path):
    for name in ("recovery_start_anywhere", "recovery_missed_leg"):
        results.recompute(name, "smoke", data_dir=tmp_path)
    start = results.load_study("recovery_start_anywhere", tmp_path).records
    (world,) = start["worlds"]
    assert world["missions"] == len(world["records"]) == sum(r["n"] for r in world["rows"])
    assert world["reached"] == sum(r["reached"] for r in world["records"])
    miss = results.load_study("recovery_missed_leg", tmp_path).records
    assert miss["missions"] == sum(r["n"] for r in miss["rows"])
    assert miss["search"]["reached"] == sum(r["search_reached"] for r in miss["rows"])
    fig = figures.make("mapping_recovery", data_dir=tmp_path)
    try:
        assert len(fig.get_axes()) == 2
    finally:
        mpl.pyplot.close(fig)


def test_the_committed_accuracy_surveys_touch_walls_as_the_docs_say():
    """docs/mapping.md: 10 of 54 surveys touch a wall, robots 1, 4 and 8 only, none loses a card,
    and no survey pushes for longer than a few hop pieces (a piece is about 17 frames)."""
    from ceilnav.mapping.driver import HOP_PIECE_M
    from ceilnav.sim.sensors import READING_SPACING_M  # travel per camera frame at full speed

    rec = results.load_study("survey_accuracy").records
    surveys = rec["surveys"]
    touched = [s for s in surveys if s["wall_contacts"] > 0]
    assert len(surveys) == 54 and len(touched) == 10
    assert {s["index"] for s in touched} == {1, 4, 8}
    assert all(s["found"] == 5 and not s["missed"] for s in surveys)
    robot4 = {(s["floor"], s["sensors"]): s["wall_contacts"] for s in surveys if s["index"] == 4}
    assert robot4[("tile", "odometry")] == 0 and robot4[("wet", "odometry")] == 0
    assert robot4[("tile", "gyro")] == robot4[("tile", "gyro+compass")] == 11
    assert sorted((robot4[("wet", "gyro")], robot4[("wet", "gyro+compass")])) == [17, 18]
    assert [(s["floor"], s["sensors"], s["wall_contacts"]) for s in touched if s["index"] == 1] \
        == [("wet", "odometry", 2)]
    robot8 = [s["wall_contacts"] for s in touched if s["index"] == 8]
    assert robot8 == [2] * 5
    frames_per_piece = HOP_PIECE_M / READING_SPACING_M
    assert max(s["wall_contacts"] for s in surveys) <= 2 * frames_per_piece
    # the cells' maxima are the surveys' own
    for c in rec["cells"]:
        own = [s["wall_contacts"] for s in surveys
               if (s["floor"], s["sensors"]) == (c["floor"], c["sensors"])]
        assert c["max_wall_contacts"] == max(own)
