"""The leg studies: the spec, the case generator, the batched driver per method, the
camera-in-the-loop checks, cells and Wilson intervals, the two studies' settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ceilnav.cli import main
from ceilnav.experiments import legs as L
from ceilnav.experiments.legs import (
    METHODS,
    SPACING_CASES,
    AcquisitionCell,
    CameraLeg,
    CaseModel,
    LegBatch,
    LegRecord,
    LegSpec,
    acquisition_table,
    camera_check,
    draw_cases,
    drive_legs,
    leg_batch,
    leg_specs,
    max_spacing_m,
    run_legs,
    wilson_interval,
)
from ceilnav.guidance import GuidanceParams, steer_to_card
from ceilnav.kinematics import heading_wheel_rates
from ceilnav.robot import RobotParams
from ceilnav.routemap import RouteMap
from ceilnav.sim.floor import SURFACES, Floor, floor_from_map


def _paper(specs, seed):
    """Paper legs on the landmark-spacing study's cases, drawn and driven from one seed."""
    return leg_batch(LegBatch("paper", tuple(specs), None, SPACING_CASES),
                     np.random.default_rng(seed))


def _record(spec, acquired):
    return LegRecord(spec, "paper", acquired, 2, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)


# -- the guidance law ---------------------------------------------------------------------
def test_steer_to_card_is_one_rule_for_one_robot_or_many():
    gp = GuidanceParams(steer_to_card=True)
    poses = np.array([[0.0, 0.0, 0.3], [1.0, 1.0, -2.0], [2.99, 0.01, 0.0]])
    card = np.array([3.0, 0.0])
    held = np.array([0.1, 0.2, 0.3])
    many = steer_to_card(poses, card, held, gp)
    one = [steer_to_card(p, card, h, gp)[0] for p, h in zip(poses, held, strict=True)]
    assert many.tolist() == one
    assert many[0] == pytest.approx(0.0) and many[1] == pytest.approx(math.atan2(-1.0, 2.0))
    assert many[2] == 0.3                          # within steer_hold_m: the held direction
    paper = steer_to_card(poses, card, held, GuidanceParams())
    assert paper.tolist() == held.tolist()         # the paper holds the route map's theta_g
    assert GuidanceParams().travel_budget_m(2.0) == pytest.approx(1.5 * 2.0 + 0.25)


def test_the_trapezoidal_start_is_one_profile():
    v = RobotParams().max_linear_speed_m_s
    ramp = L.start_ramp(v)
    assert len(ramp) == math.ceil(v / L.TRAPEZOIDAL.accel_m_s2 / L.RAMP_STEP_S)
    assert ramp[-1] == 1.0 and np.all(np.diff(ramp) > 0)
    # its distance: every step drives its share of the speed for one step
    assert L.cases.start_ramp_m(v) == pytest.approx(v * L.RAMP_STEP_S * ramp.sum(), rel=1e-12)


# -- the spec and the cases ---------------------------------------------------------------
def test_spec_bounds():
    with pytest.raises(ValueError, match="leg_m"):
        LegSpec(0.0)
    with pytest.raises(ValueError, match="level of 'radius'"):
        LegSpec(1.0, imperfection="radius", level=0.5)
    with pytest.raises(ValueError, match="floor"):
        LegSpec(1.0, floor="lava")
    with pytest.raises(ValueError, match="arrive_frames"):
        LegSpec(1.0, arrive_frames=2.5)
    with pytest.raises(ValueError, match="arrive_frames must be a whole number in"):
        LegSpec(1.0, arrive_frames="2")  # a parameter class reads no text
    with pytest.raises(ValueError, match="trials"):
        leg_specs([1.0], trials=0)
    with pytest.raises(ValueError, match="heading"):
        CaseModel(heading="half")
    legs = leg_specs([1.0, 2.0], floors=("tile", "wet"), trials=25)
    assert len(legs) == 100 and legs[0] == legs[24] and legs[25].leg_m == 2.0
    assert legs[50].floor == "wet"


def test_the_start_heading_error_adds_up_whichever_way_it_is_drawn():
    """Installation error + one frame of vision noise ("split") or drawn whole: N(0, sigma)."""
    legs = [LegSpec(2.0) for _ in range(1500)]
    split = drive_legs("paper", draw_cases(legs, np.random.default_rng(0)),
                       np.random.default_rng(1))
    whole = _paper(legs, 0)
    for recs in (split, whole):
        sd = np.std([r.heading_error_rad for r in recs])
        assert sd == pytest.approx(legs[0].heading_sigma_rad, rel=0.06)
    assert L.install_sigma_rad(math.radians(0.5), 1e-4) == pytest.approx(
        math.radians(0.464), abs=math.radians(0.002))


# -- the paper's legs -----------------------------------------------------------------------
def test_short_legs_acquire_long_crooked_legs_miss():
    short = _paper([LegSpec(1.0)] * 3, 3)
    assert all(r.acquired for r in short)
    assert all(abs(r.cross_track_after_leg_m) < 0.05 for r in short)
    # a 4 deg heading error at 8 m puts the card 0.56 m aside: out of the 0.59 m tall view
    crooked = _paper([LegSpec(8.0, heading_sigma_rad=math.radians(4))] * 6, 4)
    assert sum(r.acquired for r in crooked) < 6
    assert max(abs(r.cross_track_after_leg_m) for r in crooked) > 0.2
    # a ramped start hardly slips: the open-loop model's miss, -L sin(delta), but for the
    # creep's turn (the ramp's unequal slips and the rollers' drag carried at a slip ratio
    # of roller_mu / C: a tenth of a degree at most, 14 mm over 8 m)
    ramped = _paper([LegSpec(8.0, heading_sigma_rad=math.radians(4),
                             profile="trapezoidal")] * 6, 4)
    for r in ramped:
        assert r.cross_track_after_leg_m == pytest.approx(
            -8.0 * math.sin(r.heading_error_rad), abs=8.0 * math.radians(0.1))


def test_legs_are_deterministic_for_a_seed():
    specs = [LegSpec(2.0, "carpet", "drift", 0.02, profile="trapezoidal")] * 3
    a, b = _paper(specs, 11), _paper(specs, 11)
    assert a == b
    # the ramped start hardly slips: the three wheels' creep under the rollers' drag,
    # a slip ratio of about roller_mu / C, over the leg
    carpet = SURFACES["carpet"]
    creep_m = 3 * 2.0 * carpet.roller_mu / carpet.slip_stiffness
    assert all(r.slip_m < 1.5 * creep_m for r in a)


def test_batched_legs_are_the_pymunk_sandbox_on_the_same_cases():
    p = RobotParams()
    v = p.max_linear_speed_m_s
    for spec in (LegSpec(6.0, "tile", "radius", 0.02),
                 LegSpec(3.0, "tile", "friction", 0.1, profile="trapezoidal")):
        cases = draw_cases([spec] * 3, np.random.default_rng(0), SPACING_CASES)
        recs = drive_legs("paper", cases, np.random.default_rng(1))
        from ceilnav.sim.physics import PhysicsSimulator

        for i, r in enumerate(recs):
            sim = PhysicsSimulator(None, p, (0.0, 0.0, float(cases.heading0[i])),
                                   np.random.default_rng(2), body=cases.bodies[i],
                                   floor=Floor(base=cases.surfaces[i]))
            rates = heading_wheel_rates(float(cases.theta_g[i]), float(cases.heading_est0[i]),
                                        p, v)
            ramp_m = 0.0
            if spec.profile == "trapezoidal":
                ramp = L.start_ramp(v)
                for scale in ramp:
                    sim.drive(rates * scale, L.RAMP_STEP_S, capture=False)
                ramp_m = v * L.RAMP_STEP_S * (len(ramp) + 1) / 2
            sim.drive(rates, (spec.leg_m - ramp_m) / v, capture=False)
            x, y, _ = sim.pose_world
            th = cases.theta_g[i]
            cross = -x * math.sin(th) + y * math.cos(th)
            # the batch judges at the frame nearest L (half a frame of travel off at most)
            assert r.cross_track_after_leg_m == pytest.approx(cross, abs=0.004 + 0.01 * abs(
                cross))


def test_study_records_in_the_order_of_the_legs():
    legs = leg_specs([3.0, 1.0], trials=6) + [LegSpec(2.0, profile="trapezoidal")]
    kw = dict(seed=5, batch=4, model=SPACING_CASES, shared_cases=False)
    records = run_legs(legs, ("paper",), **kw)["paper"]
    assert [r.config for r in records] == legs
    assert all(r.acquired for r in records)
    assert run_legs(legs, ("paper",), **kw)["paper"] == records
    # a mixed batch judges each leg on its own budget: the 1 m legs match their own batch
    alone = run_legs(legs[6:12], ("paper",), **{**kw, "batch": 6})["paper"]
    assert [r.frames_whole > 0 for r in alone] == [True] * 6
    with pytest.raises(ValueError, match="methods"):
        run_legs(legs, ("kalman",))


def test_wilson_interval_and_the_design_number():
    lo, hi = wilson_interval(0, 10)
    assert lo == 0.0 and 0.27 < hi < 0.29                 # the textbook 10-trial bound
    lo, _ = wilson_interval(400, 400)
    assert lo > 0.99                                       # 400 of 400 proves 99 %
    lo, _ = wilson_interval(200, 200)
    assert lo < 0.99                                       # 200 of 200 does not
    recs = [_record(LegSpec(length), ok)
            for length, ok in [(1.0, True)] * 400 + [(2.0, True)] * 400 + [(3.0, False)] * 5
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


# -- the EKF-aided legs ---------------------------------------------------------------------
def test_what_each_method_can_and_cannot_remove():
    """Same legs: the gyro removes the turn of unequal wheels, not the card's installation
    error; the compass removes that too (when it is not disturbed)."""
    legs = tuple(LegSpec(3.0, "tile", "radius", 0.02) for _ in range(16))
    clean = CaseModel(compass_field_sd_rad=0.0, compass_mounting_sd_rad=0.0)
    rms = {}
    for m in METHODS:
        recs = leg_batch(LegBatch(m, legs, 11, clean), np.random.default_rng(2))
        assert [r.method for r in recs] == [m] * len(legs)
        assert all(r.acquired and 25.0 < r.time_s < 32.0 for r in recs)
        rms[m] = math.sqrt(np.mean([r.cross_track_m ** 2 for r in recs]))
    assert rms["ekf+gyro"] < 0.7 * rms["paper"]
    assert rms["ekf+gyro+compass"] < rms["ekf+gyro"]
    # the same cases for every method: the heading errors the start card leaves are equal
    a = leg_batch(LegBatch("paper", legs[:4], 11), np.random.default_rng(9))
    b = leg_batch(LegBatch("ekf", legs[:4], 11), np.random.default_rng(9))
    assert [r.heading_error_rad for r in a] == pytest.approx([r.heading_error_rad for r in b])


def test_a_disturbed_compass_pulls_the_heading_off():
    # the same legs and the same compass errors, with and without a uniform 5 deg offset
    legs = tuple(LegSpec(3.0) for _ in range(12))
    rms = {}
    for off in (0.0, 5.0):
        recs = leg_batch(LegBatch("ekf+gyro+compass", legs, 4,
                                  CaseModel(compass_offset_rad=math.radians(off))),
                         np.random.default_rng(2))
        rms[off] = math.sqrt(np.mean([r.cross_track_m ** 2 for r in recs]))
    assert rms[5.0] > rms[0.0]


def test_fast_path_agrees_with_the_camera_in_the_loop():
    r = camera_check(CameraLeg("ekf+gyro", 3.0, case_seed=12), np.random.default_rng(12))
    assert r["camera_reached"] and r["fast_acquired"]
    assert abs(r["camera_cross_track_m"] - r["fast_cross_track_m"]) < 0.006
    assert abs(r["camera_time_s"] - r["fast_time_s"]) <= 0.5


def test_the_driver_refuses_what_it_cannot_drive():
    cases = draw_cases((LegSpec(2.0),), np.random.default_rng(0))
    with pytest.raises(ValueError, match="method"):
        drive_legs("magic", cases, np.random.default_rng(0))
    with pytest.raises(ValueError, match="1 m"):
        leg_batch(LegBatch("ekf", (LegSpec(0.5),), 0), np.random.default_rng(0))
    with pytest.raises(ValueError, match="rectangular"):
        leg_batch(LegBatch("ekf", (LegSpec(2.0, profile="trapezoidal"),), 0),
                  np.random.default_rng(0))
    with pytest.raises(ValueError, match="size"):
        L.method_results("huge")
    with pytest.raises(ValueError, match="case_seed"):
        camera_check(CameraLeg("ekf", 2.0), np.random.default_rng(0))
    with pytest.raises(ValueError, match="method"):
        CameraLeg("kalman", 1.0)


def test_method_setup():
    assert L.method_setup("paper") == ((), None, None)
    sensors, est, gp = L.method_setup("ekf+gyro+compass")
    assert [type(m).__name__ for m in sensors] == ["Gyro", "Compass"]
    assert est.gyro is not None and est.compass is not None and gp.steer_to_card


# -- the studies' settings ------------------------------------------------------------------
def test_the_docs_describe_the_design_chart_study():
    from pathlib import Path

    page = Path(__file__).resolve().parents[1] / "docs" / "physics.md"
    text = " ".join(page.read_text().split())
    full = L.SPACING_STUDY["sizes"]["full"]
    assert f"at least {full['near_legs'][0]:,} legs" in text
    assert "worst travel direction" in text and "averaged over directions" in text
    assert all(f"{100 * r:g} %" in text for r in L.REQUIRED)
    assert "N(0, 0.5°)" in text and math.isclose(LegSpec(1.0).heading_sigma_rad,
                                                   math.radians(0.5))


def test_every_setting_of_the_curves_is_a_value_of_the_study():
    """The sizes carry the adaptive sampler's settings and the legs they put at 1 %."""
    for study in (L.SPACING_STUDY, L.METHOD_STUDY):
        for name, sz in study["sizes"].items():
            assert len(sz["near_legs"]) == len(L.REQUIRED), name
            assert sz["legs_m"] == tuple(sorted(sz["legs_m"])) and len(sz["legs_m"]) >= 2
    # the paper's guidance: 3,000 legs at the 1 % crossing; the EKF methods (frame by
    # frame, about 50 times the cost) 1,000 (METHOD_STUDY's comment says why)
    assert L.SPACING_STUDY["sizes"]["full"]["near_legs"][0] >= 3000
    assert L.METHOD_STUDY["sizes"]["full"]["near_legs"][0] >= 1000
    field, levels = L.METHOD_STUDY["compass_sweep"]
    assert field in {f.name for f in __import__("dataclasses").fields(CaseModel)}
    assert levels == tuple(sorted(levels))
    assert L.DIRECTIONS == {"worst": L.WORST_TRAVEL_RAD, "averaged": None}


def _entry(floor, kind, level, profile, direction, failed=(0, 1)):
    rates = [{"leg_m": leg, "n": 100, "failed": f, "low": 0.0, "high": 0.05}
             for leg, f in zip((2.0, 6.0), failed, strict=True)]
    spacing = {"required": 0.01, "leg_m": 5.5, "low": 5.0, "high": None, "confidence": 0.95}
    return {"floor": floor, "imperfection": kind, "level": level, "profile": profile,
            "direction": direction, "curve": {"rates": rates,
                                              "fit": {"intercept": 0.0, "slope_m": -10.0},
                                              "spacings": [spacing]}}


def test_the_study_has_friction_and_profile_series_in_their_own_panel():
    panel = L.SPACING_STUDY["panels"]["friction and profile"]
    mus = sorted({lv for _, kind, lv, _ in panel if kind == "friction"})
    assert mus == [0.1, 0.2, 0.3, 0.5]
    assert ("tile", "none", 0.0, "trapezoidal") in panel      # tile's own mu, both starts
    for floor, kind, level, _ in panel:                        # every level has both profiles
        assert {p for f, k, lv, p in panel if (f, k, lv) == (floor, kind, level)} == {
            "rectangular", "trapezoidal"}
    series = L.SPACING_STUDY["series"]
    assert len(series) == len(set(series)) and set(panel) <= set(series)
    assert L.spacing_series("smoke") == tuple(p[0] for p in L.SPACING_STUDY["panels"].values())
    with pytest.raises(ValueError, match="size must be one of"):
        L.spacing_series("huge")
    records = {"required": [0.01], "series": [
        _entry(f, k, lv, p, d) for f, k, lv, p in panel[:3] for d in ("averaged", "worst")]}
    mine = L.panel_series(records, "friction and profile")
    assert [(e["level"], e["profile"], e["direction"]) for e in mine] == [
        (0.1, "rectangular", "worst"), (0.1, "rectangular", "averaged"),
        (0.1, "trapezoidal", "worst"), (0.1, "trapezoidal", "averaged"),
        (0.2, "rectangular", "worst"), (0.2, "rectangular", "averaged")]
    assert L.panel_series(records, "imperfections") == []
    with pytest.raises(ValueError, match="panel must be one of"):
        L.panel_series(records, "colour")
    table = L.spacing_table(records)
    assert "| tile, friction 0.1, rectangular | 5.5 m [5.0, > 6] | 5.5 m [5.0, > 6] |" in table


def test_profile_pairs_share_the_draws_and_differ_at_the_start():
    pairs = L.profile_pairs(0.1, leg_m=3.0, n=24, seed=1)
    rect, trap = pairs.unexplained_m["rectangular"], pairs.unexplained_m["trapezoidal"]
    assert rect.shape == trap.shape == (24,)
    # the abrupt start on mu 0.1 slips centimetres and turns the robot; the ramp far less
    # (its slip is mostly the creep's steady part, the same for both)
    assert pairs.slip_m["trapezoidal"].mean() < 0.5 * pairs.slip_m["rectangular"].mean()
    assert np.sqrt(np.mean(trap ** 2)) < 0.25 * np.sqrt(np.mean(rect ** 2))
    assert np.sqrt(np.mean(rect ** 2)) > 0.02
    # on tile the ramped legs drive straight along the drawn heading: the draws are shared
    tile = L.profile_pairs(0.6, leg_m=3.0, n=8, seed=1)
    # (but for the creep's turn, a tenth of a degree at most)
    assert np.abs(tile.unexplained_m["trapezoidal"]).max() < 3.0 * math.radians(0.1)
    with pytest.raises(ValueError, match="n must be"):
        L.profile_pairs(0.3, n=0)


def _fake_results():
    curve = _entry("tile", "radius", 0.01, "rectangular", "worst")["curve"]
    curve = {**curve, "spacings": [
        {"required": 0.01, "leg_m": 5.5, "low": 5.0, "high": None, "confidence": 0.95},
        {"required": 0.001, "leg_m": 1.5, "low": 1.0, "high": 2.5, "confidence": 0.95}]}
    row = {"n": 200, "failed": 2, "low": 0.0028, "high": 0.036, "cross_track_rms_m": 0.021,
           "time_s": 38.0, "wheel_travel_m": 9.0}
    return {"size": "full", "required": [0.01, 0.001], "sweep_trials": 200, "sweep_leg_m": 4.0,
            "compass_leg_m": 9.0, "compass_trials": 300, "compass_field": "compass_offset_rad",
            "chart": {"tile/radius/0.01": {m: {"worst": curve, "averaged": curve}
                                           for m in METHODS}},
            "sweeps": {"drift": {"0.02": {m: {"worst": row} for m in METHODS}},
                       "compass": {f"{math.radians(2.0):g}": {m: {"averaged": row}
                                                              for m in METHODS}}}}


def test_headline_table_and_the_cli_reading_saved_results(tmp_path, capsys):
    text = L.headline_table(_fake_results())
    row = "| tile, radius +-1 %, worst direction: spacing for 1 % failure | 5.5 m [5.0, > 6] |"
    assert row in text
    assert ("| tile, radius +-1 %, averaged direction: spacing for 0.1 % failure "
            "| < 2 m [< 2, 2.5] |") in text
    assert "| 4 m legs, drift 2 %, worst direction: failed | 1 % [0.28, 3.6] |" in text
    assert "| 9 m legs, compass off by 2 deg, averaged direction: failed |" in text  # its own legs
    from ceilnav.results import load_study, results_path

    committed = results_path("estimation_method_chart")
    assert main(["ekf-chart", "--from", str(committed)]) == 0
    table = L.headline_table(load_study("estimation_method_chart").records)
    assert capsys.readouterr().out.strip() == table.strip()
    assert main(["ekf-chart", "--from", str(tmp_path / "missing.json")]) == 2
    assert "missing.json: cannot read" in capsys.readouterr().err


def test_the_leg_studies_import_nothing_that_imports_them():
    """experiments.ekf (the filter's own checks) sits on the leg studies, never below them."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "ceilnav" / "experiments"
    for path in (root / "legs").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                target = "." * node.level + (node.module or "")
                assert target not in ("..ekf", "..physics", "...experiments.ekf"), (path, target)
