"""Recognition experiments: the paper's trials, sweeps, ArUco comparison, rejection, CLI."""

import io
import re

import numpy as np
import pytest

from ceilnav import experiments as ex
from ceilnav.camera import CeilingCamera
from ceilnav.landmarks import DEFAULT_DESIGN, SYMBOLS, Landmark
from ceilnav.recognition import Template, TemplateTable


def test_paper_experiment_reduced_is_perfect_and_gives_the_heading():
    res = ex.paper_experiment(n_orientations=3, rng=np.random.default_rng(5), symbols="0O8BXQ")
    assert res.trials.n == 18
    assert res.accuracy == 1.0
    assert not res.trials.misnamed.any() and not res.trials.rejected.any()
    assert res.trials.complete.all()
    assert np.all(res.trials.true_distance_m == res.trials.distance_m)
    # theta = phi - alpha (section 4.1) within a degree
    assert np.nanmax(np.abs(res.theta_error_rad)) < np.radians(1.0)
    conf = res.confusion
    assert conf.shape == (6, 7)
    assert np.array_equal(np.diag(conf[:, :6]), np.full(6, 3)) and conf.sum() == 18


def test_sweep_shapes_and_determinism():
    kw = dict(rng=None, n_orientations=2, symbols="7AK")
    a = ex.degradation_sweep("offset", (0.0, 0.6), **{**kw, "rng": np.random.default_rng(3)})
    b = ex.degradation_sweep("offset", (0.0, 0.6), **{**kw, "rng": np.random.default_rng(3)})
    assert a.trials.n == 2 * 3 * 2
    for rate in (a.correct_rate, a.rejected_rate, a.misnamed_rate):
        assert rate.shape == (2,)
    assert np.allclose(a.correct_rate + a.rejected_rate + a.misnamed_rate, 1.0)
    assert np.array_equal(a.n_per_level, [6, 6])
    assert np.array_equal(a.trials.predicted, b.trials.predicted)
    assert np.array_equal(a.trials.orientation_rad, b.trials.orientation_rad)
    # a card seen whole anywhere in the image is recognised (the camera is affine)
    assert np.all(a.correct_rate == 1.0)


def test_noise_sweep_is_deterministic_for_a_seed():
    runs = [ex.degradation_sweep("noise", (20.0,), rng=np.random.default_rng(11),
                                 n_orientations=1, symbols="5S") for _ in range(2)]
    assert np.array_equal(runs[0].trials.distance_m, runs[1].trials.distance_m, equal_nan=True)


def test_partial_views_are_never_named():
    res = ex.degradation_sweep("partial", (0.1, 0.3), rng=np.random.default_rng(2),
                               n_orientations=2, symbols="7H")
    assert res.trials.rejected.all()
    assert not res.trials.complete.any()  # the vision flags them: classify never names them


def test_aruco_marker_renders_and_decodes_with_its_id():
    design = ex.aruco_design()
    assert np.isclose(design.width_m * design.height_m,
                      DEFAULT_DESIGN.width_m * DEFAULT_DESIGN.height_m)
    for sym in "0Z":
        cam = CeilingCamera([Landmark(sym, 0.0, 0.0, 0.4, design=design)],
                            colours=ex.ARUCO_COLOURS)
        ids, centres = ex.detect_aruco(cam.capture((0.05, -0.02, 1.0)))
        assert ids.tolist() == [SYMBOLS.index(sym)]
        assert centres.shape == (1, 2)


def test_aruco_sweep_shapes_and_scale_robustness():
    res = ex.aruco_sweep("scale", (0.9, 1.1), rng=np.random.default_rng(0), n_orientations=1,
                         symbols="3W")
    assert res.method == "aruco" and res.trials.n == 4
    assert np.all(res.correct_rate == 1.0)


def test_rejection_experiment_names_no_non_landmark():
    res = ex.rejection_experiment(np.random.default_rng(4), n_per_kind=2, damage_levels=(0.5,),
                                  symbols="7K")
    assert res.non_landmarks.n == 2 * len(ex.NON_LANDMARK_KINDS)
    assert res.non_landmark_rejected_rate == 1.0
    assert not res.non_landmarks.misnamed.any()
    assert res.damaged.n == 2 and res.ink_fraction.shape == (2,)
    rates = res.damaged_rates()
    total = rates[ex.CORRECT] + rates[ex.REJECTED] + rates[ex.MISNAMED]
    assert np.allclose(total, 1.0)


def test_table1_and_its_paper_layout():
    pts = np.zeros((3, 4, 2))
    pts[1, 0, 0] = 0.002  # 2 mm from template 0
    pts[2, 0, 0] = -0.005  # 5 mm from template 0, 7 mm from template 1
    table = TemplateTable([Template(s, p) for s, p in zip("ABC", pts, strict=True)])
    t1 = ex.table1(table)
    assert t1.nearest == ("B", "A", "A")
    assert np.allclose(t1.distance_m, [0.002, 0.002, 0.005])
    assert np.isclose(t1.min_distance_m, 0.002) and set(t1.closest_pair) == {"A", "B"}
    text = ex.format_table1(t1, per_row=2)
    lines = text.splitlines()
    assert lines[0].split() == ["Landmark", "A", "B"] and lines[2].split()[-1] == "2.0"
    assert lines[4].split() == ["Landmark", "C"]


def test_default_table1_has_a_positive_margin():
    t1 = ex.table1()
    assert t1.symbols == SYMBOLS
    assert t1.min_distance_m > 0.0005
    assert len(ex.PAPER_TABLE1) == 36 and ex.PAPER_TABLE1["T"] == ("U", 240)


def test_confusion_matrix_counts_rejections_in_the_last_column():
    rows = [("A", "A", 0.0, True, 0.0, 0.0, 0, True, 0.0),
            ("A", "", np.nan, False, 0.0, 0.0, 0, False, np.nan),
            ("B", "A", 0.0, True, 0.0, 0.0, 0, True, 0.01)]
    trials = ex._trials(rows)
    m = ex.confusion_matrix(trials, "AB")
    assert m.tolist() == [[1, 0, 1], [1, 0, 0]]
    assert trials.outcome.tolist() == [ex.CORRECT, ex.REJECTED, ex.MISNAMED]
    with pytest.raises(ValueError, match="not one of"):
        ex.confusion_matrix(trials, "A")


def test_pose_invariance_of_the_feature_points():
    res = ex.pose_invariance("R", 5, rng=np.random.default_rng(1))
    assert res.points.shape == (5, 4, 2)
    assert res.spread_m < 0.0015  # about one pixel
    assert np.max(np.abs(res.alpha_error_rad)) < np.radians(1.0)


def test_bad_arguments_are_clear_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="kind must be one of"):
        ex.degradation_sweep("fog", rng=rng)
    with pytest.raises(ValueError, match="rng must be"):
        ex.paper_experiment(rng=None)
    with pytest.raises(ValueError, match="offset levels"):
        ex.degradation_sweep("offset", (1.5,), rng=rng)
    with pytest.raises(ValueError, match="symbol"):
        ex.aruco_sweep("noise", (0.0,), rng=rng, symbols="a")
    with pytest.raises(ValueError, match="damage_levels"):
        ex.rejection_experiment(rng, damage_levels=(0.0,))


def test_recognize_main_prints_the_table_and_returns_zero():
    buf = io.StringIO()
    assert ex.recognize_main(stream=buf, seed=0, quick=True) == 0
    text = buf.getvalue()
    assert "paper's experiment" in text and "(100.0 %)" in text
    for kind in ex.SWEEPS:
        assert f"  {kind} " in text
    # every level is printed with its unit
    assert re.search(r"^  noise +\d+(\.\d+)? grey lvl ", text, re.M)
    assert re.search(r"^  blur +\d+(\.\d+)? px ", text, re.M)
    for kind, spec in ex.SWEEPS.items():
        rows = re.findall(rf"^  {kind} +\S+ (\S+)", text, re.M)
        assert rows and set(rows) == {spec.unit.split()[0]}, kind
    assert "non-landmarks" in text and "0 named" in text


def test_unknown_landmarks_with_a_uniform_radius_are_rejected():
    base = ex.default_table()

    def uniform(templates):
        return TemplateTable(templates, threshold_m=base.threshold_m)

    res = ex.unknown_landmark_experiment(np.random.default_rng(0), n_per_symbol=1,
                                         symbols="FPGO", base_table=base, make_table=uniform)
    assert res.n == 4 and res.detected.all()
    assert res.rejected.all()  # a card the table does not know is not named
    with pytest.raises(ValueError, match="no template"):
        ex.unknown_landmark_experiment(np.random.default_rng(0), symbols="F",
                                       base_table=uniform(base.templates[:3]))


def test_bench_reference_reader_is_a_complete_reader_of_the_bench_frames():
    # the reference the bench prints reads what the pipeline reads on the bench's own frames
    # (plain and tile grid, clean and realistic): every card found once, whole, named, with F
    # and B within 0.15 px of the pipeline's; it is a timing of the essential work, so it
    # must not be a shortcut that skips any of it
    from ceilnav.camera import REALISTIC_CAMERA
    from ceilnav.ceilings import tile_grid
    from ceilnav.experiments.bench import _frames, reference_reader
    from ceilnav.recognition import default_table
    from ceilnav.robot import RobotParams
    from ceilnav.vision import observe

    p = RobotParams()
    table = default_table(p)
    for ceiling in (None, tile_grid(np.random.default_rng(0))):
        for degradation in (None, REALISTIC_CAMERA):
            frames, _, truth, _ = _frames(6, np.random.default_rng(2), p, degradation, ceiling)
            for frame, symbol in zip(frames, truth, strict=True):
                (o,) = observe(frame, p)
                (r,) = reference_reader(frame, p)
                assert r.complete and not r.touches_border
                assert table.classify(r).symbol == symbol
                assert np.hypot(*(r.F_px - o.F_px)) < 0.15 and np.hypot(*(r.B_px - o.B_px)) < 0.15
    # a frame without a card gives nothing; a frame of the wrong size is refused
    assert reference_reader(np.full((480, 800, 3), 200, np.uint8), p) == []
    with pytest.raises(ValueError):
        reference_reader(np.zeros((10, 10, 3), np.uint8), p)


def test_steady_heap_is_set_where_the_c_library_is_glibc():
    import platform

    from ceilnav.experiments.bench import steady_heap

    assert steady_heap() is (platform.libc_ver()[0] == "glibc")


def test_bench_vision_runs_both_methods_on_matching_frames():
    # a smoke run: the numbers are timings (printed by `python -m ceilnav bench`), not asserted
    res = ex.bench_vision(n_frames=3, repeats=1, rng=np.random.default_rng(4))
    assert res["recognised"] == 1.0 and res["aruco_detected"] == 1.0
    for key in ("observe_classify_ms", "tracked_ms", "aruco_ms", "ratio", "tracked_ratio",
                "carried_ms", "carried_ratio", "reference_ms", "reference_ratio"):
        assert np.isfinite(res[key]) and res[key] > 0
    text = ex.format_bench(res)
    assert "ratio aruco / ours" in text and "reference reader, not a bound" in text
    assert res["reference_named"] == 1.0
    assert res["frames"] == "noise-free" and "noise-free" in text
    with pytest.raises(ValueError, match="n_frames"):
        ex.bench_vision(n_frames=0)


def test_sweep_counts_keep_the_rates_and_survive_a_results_file():
    from ceilnav.experiments.sweeps import SweepCounts, sweep_counts, sweeps_from_records

    res = ex.degradation_sweep("noise", (0.0, 64.0), rng=np.random.default_rng(3),
                               n_orientations=2, symbols="8B")
    counts = SweepCounts.of(res)
    for name in ("correct_rate", "rejected_rate", "misnamed_rate", "n_per_level", "levels"):
        assert np.array_equal(getattr(counts, name), getattr(res, name)), name
    assert ex.format_sweep(counts) == ex.format_sweep(res)
    records = sweep_counts("scale", n_orientations=1, symbols="8")
    per = sweeps_from_records(records)
    assert set(per) == {"ceilnav", "aruco", "ceilnav, scale-invariant templates"}
    assert per["aruco"].method == "aruco" and per["ceilnav"].kind == "scale"
    assert all(c.to_record() == records["methods"][m] for m, c in per.items())


def test_rejection_counts_keep_what_the_figure_draws():
    from ceilnav.experiments.rejection import RejectionCounts

    res = ex.rejection_experiment(np.random.default_rng(4), n_per_kind=2, damage_levels=(0.3, 0.6),
                                  symbols="7K")
    counts = RejectionCounts.of(res)
    assert counts.n_non_landmarks == res.non_landmarks.n and counts.n_damaged == res.damaged.n
    for name, rate in res.damaged_rates().items():
        assert np.allclose(counts.damaged_rates()[name], rate)
    back = RejectionCounts.from_record(counts.to_record())
    assert back.to_record() == counts.to_record() and back.kinds == counts.kinds
