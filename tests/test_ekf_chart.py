"""The per-method design chart's fast path: sensors, cases, legs, agreement with the camera."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ceilnav.cli import main
from ceilnav.experiments import ekf_chart as ec
from ceilnav.experiments.ekf import METHODS, LegConfig, camera_check
from ceilnav.sim.sensors import Compass, Gyro, MagneticDisturbance
from ceilnav.spacing import LegTrialConfig


def test_batch_gyro_is_the_gyro_sampler_for_one_robot():
    gyro = Gyro()
    f_in = 15744.0
    w = 0.03  # rad/s: the heading is linear in time, so interpolation between frames is exact
    ref = gyro.sampler(np.random.default_rng(5), f_in)
    ref.start(0.2)
    bg = ec.BatchGyro(gyro, 1, np.random.default_rng(5), f_in, [0.2])
    c0 = 0
    for k in range(1, 8):
        c1 = k * 2249
        rates, dts = bg.frame(c0, 0.2 + w * c0 / f_in, c1, 0.2 + w * c1 / f_in)
        while (c := ref.next_cycle()) <= c1:
            ref.sample(c, 0.2 + w * c / f_in)
        r = ref.flush()
        np.testing.assert_allclose(rates[0], r["gyro_rad_s"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(dts, r["gyro_dt_s"], rtol=0, atol=1e-15)
        c0 = c1
    assert bg.bias[0] == pytest.approx(ref.bias_rad_s, abs=1e-15)


def test_compass_readings_are_the_compass_sampler_for_one_robot():
    comp = Compass(disturbances=(MagneticDisturbance((1.0, 0.0), 0.5, math.radians(10)),))
    ref = comp.sampler(np.random.default_rng(3))
    rng = np.random.default_rng(3)
    for pose in ((0.0, 0.0, 0.3), (1.1, 0.1, -3.1), (2.0, 0.0, 3.0)):
        want = ref.read(pose)["compass_rad"][0]
        assert ec.compass_readings(comp, [pose], rng)[0] == pytest.approx(want, abs=1e-12)


def test_the_start_heading_error_adds_up_to_the_spacing_study_s():
    """Installation error + one frame of vision noise: N(0, heading_sigma) as in ceilnav.spacing."""
    legs = [LegTrialConfig(2.0) for _ in range(1500)]
    cases = ec.draw_cases(legs, np.random.default_rng(0))
    recs = ec.method_legs("paper", cases, np.random.default_rng(1))
    sd = np.std([r.heading_error_rad for r in recs])
    assert sd == pytest.approx(legs[0].heading_sigma_rad, rel=0.06)
    assert ec.install_sigma_rad(math.radians(0.5)) == pytest.approx(math.radians(0.464),
                                                                    abs=math.radians(0.002))


def test_what_each_method_can_and_cannot_remove():
    """Same legs: the gyro removes the turn of unequal wheels, not the card's installation
    error; the compass removes that too (when it is not disturbed)."""
    legs = tuple(LegTrialConfig(3.0, "tile", "radius", 0.02) for _ in range(16))
    rms = {}
    for m in METHODS:
        recs = ec.method_leg_batch(ec.MethodLegBatch(m, legs, 11), np.random.default_rng(2))
        assert [r.method for r in recs] == [m] * len(legs)
        assert all(r.acquired and 25.0 < r.time_s < 32.0 for r in recs)
        rms[m] = math.sqrt(np.mean([r.cross_track_m ** 2 for r in recs]))
    assert rms["ekf+gyro"] < 0.7 * rms["paper"]
    assert rms["ekf+gyro+compass"] < rms["ekf+gyro"]
    # the same cases for every method: the heading errors the start card leaves are equal
    a = ec.method_leg_batch(ec.MethodLegBatch("paper", legs[:4], 11), np.random.default_rng(9))
    b = ec.method_leg_batch(ec.MethodLegBatch("ekf", legs[:4], 11), np.random.default_rng(9))
    assert [r.heading_error_rad for r in a] == pytest.approx([r.heading_error_rad for r in b])


def test_a_disturbed_compass_pulls_the_heading_off():
    legs = tuple(LegTrialConfig(3.0) for _ in range(12))
    rms = {}
    for m in ("ekf+gyro", "ekf+gyro+compass"):
        recs = ec.method_leg_batch(ec.MethodLegBatch(m, legs, 4,
                                                     compass_offset_rad=math.radians(2.0)),
                                   np.random.default_rng(2))
        rms[m] = math.sqrt(np.mean([r.cross_track_m ** 2 for r in recs]))
    assert rms["ekf+gyro+compass"] > rms["ekf+gyro"]


def test_fast_path_agrees_with_the_camera_in_the_loop():
    r = camera_check(LegConfig("ekf+gyro", 3.0, case_seed=12), np.random.default_rng(12))
    assert r["camera_reached"] and r["fast_acquired"]
    assert abs(r["camera_cross_track_m"] - r["fast_cross_track_m"]) < 0.006
    assert abs(r["camera_time_s"] - r["fast_time_s"]) <= 0.5


def test_method_batch_rejects_bad_configs():
    with pytest.raises(ValueError, match="method"):
        ec.MethodLegBatch("magic", (LegTrialConfig(2.0),), 0)
    with pytest.raises(ValueError, match="1 m"):
        ec.MethodLegBatch("ekf", (LegTrialConfig(0.5),), 0)
    with pytest.raises(ValueError, match="rectangular"):
        ec.MethodLegBatch("ekf", (LegTrialConfig(2.0, profile="trapezoidal"),), 0)
    with pytest.raises(ValueError, match="size"):
        ec.method_results("huge")
    with pytest.raises(ValueError, match="case_seed"):
        camera_check(LegConfig("ekf", 2.0), np.random.default_rng(0))


def _fake_results():
    cells = [{"leg_m": L, "n": 400, "acquired": a, "low": lo, "high": 1.0}
             for L, a, lo in ((2.0, 400, 0.9905), (4.0, 390, 0.95))]
    row = {"n": 200, "acquired": 198, "low": 0.96, "high": 1.0, "cross_track_rms_m": 0.021,
           "time_s": 38.0, "wheel_travel_m": 9.0}
    return {"size": "full", "trials": 400, "sweep_trials": 200, "sweep_leg_m": 4.0,
            "required": 0.99,
            "chart": {"tile/radius/0.01": {m: {"cells": cells, "max_spacing_m": 2.0}
                                           for m in METHODS}},
            "sweeps": {"drift": {"0.02": {m: row for m in METHODS}}}}


def test_headline_table_and_the_cli_reading_saved_results(tmp_path, capsys):
    text = ec.headline_table(_fake_results())
    assert "| longest spacing, 99 % (95 % lower bound), tile, radius +-1 % | 2 m |" in text
    assert "| 4 m legs, drift 2 %: acquired (rms cross-track) | 99.0 % (21 mm) |" in text
    p = tmp_path / "r.json"
    p.write_text(json.dumps(_fake_results()))
    assert main(["ekf-chart", "--from", str(p)]) == 0
    assert capsys.readouterr().out.strip() == text.strip()
    assert main(["ekf-chart", "--from", str(tmp_path / "missing.json")]) == 2
    assert "missing.json: cannot read" in capsys.readouterr().err
