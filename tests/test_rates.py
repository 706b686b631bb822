"""Leg failure rates: the analytic acquisition model, the travel direction of the batched legs,
the fitted failure curve and its crossing, and the fast path against the analytic model."""

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import norm

from ceilnav.experiments.legs import SPACING_CASES, CaseModel, draw_cases, leg_specs
from ceilnav.experiments.legs.acquisition import (
    WORST_TRAVEL_RAD,
    acquisition_failure,
    acquisition_failure_curve,
    view_rectangle_robot_m,
)
from ceilnav.experiments.legs.rates import (
    FailureFit,
    adaptive_failure_curve,
    analytic_check,
    failure_rates,
    fast_path_sampler,
    fit_failure_curve,
    spacing_for_rate,
    start_yaw_rad,
)
from ceilnav.landmarks import Landmark

SIGMA = math.radians(0.5)
FAST = {"n_angle": 24, "n_delta": 801}  # coarse integration: the properties, not the digits


# -- the analytic model ------------------------------------------------------------------
@pytest.mark.parametrize("travel", [WORST_TRAVEL_RAD, 0.7, None])
def test_analytic_failure_grows_with_leg_length(travel):
    rates = acquisition_failure_curve([3.0, 5.0, 7.0, 9.0, 12.0], SIGMA, travel, **FAST)
    assert np.all(np.diff(rates) > 0.0)
    assert 0.0 <= rates[0] < rates[-1] <= 1.0


@pytest.mark.parametrize("travel", [WORST_TRAVEL_RAD, None])
def test_analytic_failure_grows_with_heading_sigma(travel):
    rates = [acquisition_failure(8.0, math.radians(s), travel, **FAST) for s in (0.3, 0.5, 1.0)]
    assert np.all(np.diff(rates) > 0.0)


def test_the_worst_direction_fails_at_least_as_often_as_any_and_the_average():
    for leg in (6.0, 8.0, 10.0):
        worst = acquisition_failure(leg, SIGMA, WORST_TRAVEL_RAD, **FAST)
        others = [acquisition_failure(leg, SIGMA, t, **FAST) for t in (0.4, 1.0, math.pi / 2)]
        assert worst >= max(others)
        assert worst >= acquisition_failure(leg, SIGMA, None, **FAST)


def test_the_disc_card_is_the_conservative_bound_of_the_exact_corners():
    for travel in (WORST_TRAVEL_RAD, None):
        exact = acquisition_failure(8.0, SIGMA, travel, **FAST)
        disc = acquisition_failure(8.0, SIGMA, travel, card_orientation="disc", **FAST)
        assert disc > exact


def test_disc_card_in_the_worst_direction_is_the_closed_form_band():
    # along x the card's origin stays at y = L sin(delta): whole while y0 + r <= y <= y1 - r
    leg = 8.0
    x0, x1, y0, y1 = view_rectangle_robot_m()
    corners = np.asarray(Landmark("8", 0.0, 0.0, 0.0).corners_world())
    r = float(np.max(np.hypot(corners[:, 0], corners[:, 1])))
    expected = (norm.cdf(math.asin((y0 + r) / leg) / SIGMA)
                + norm.sf(math.asin((y1 - r) / leg) / SIGMA))
    got = acquisition_failure(leg, SIGMA, WORST_TRAVEL_RAD, card_orientation="disc",
                              arrive_frames=1, n_delta=20001)
    assert got == pytest.approx(expected, rel=2e-3)


def test_analytic_model_rejects_bad_arguments():
    with pytest.raises(ValueError, match="leg_m"):
        acquisition_failure(-1.0)
    with pytest.raises(ValueError, match="heading_sigma_rad"):
        acquisition_failure(8.0, 0.0)
    with pytest.raises(ValueError, match="card_orientation"):
        acquisition_failure(8.0, card_orientation="square")
    with pytest.raises(ValueError, match="travel_rad"):
        acquisition_failure(8.0, SIGMA, float("nan"))


# -- the travel direction of the batched legs ---------------------------------------------
def test_a_fixed_travel_direction_keeps_every_other_draw():
    specs = leg_specs([4.0, 8.0], trials=20)
    free = draw_cases(specs, np.random.default_rng(5), SPACING_CASES)
    again = draw_cases(specs, np.random.default_rng(5), replace(SPACING_CASES, travel_rad=None))
    fixed = draw_cases(specs, np.random.default_rng(5), replace(SPACING_CASES, travel_rad=0.3))
    for name in ("heading0", "theta_g", "phi_b", "install", "heading_est0"):
        np.testing.assert_array_equal(getattr(free, name), getattr(again, name))
    for name in ("theta_g", "phi_b", "install"):
        np.testing.assert_array_equal(getattr(free, name), getattr(fixed, name))
    # the same heading error delta, only the robot's heading turned
    np.testing.assert_allclose(fixed.heading_est0 - fixed.heading0,
                               free.heading_est0 - free.heading0, atol=1e-12)
    # the robot believes it travels 0.3 rad off its x axis, every leg
    np.testing.assert_allclose(fixed.theta_g - fixed.heading_est0, 0.3, atol=1e-12)
    assert np.ptp(free.theta_g - free.heading_est0) > 1.0


def test_the_default_draws_are_the_documented_stream():
    # bit for bit what the spacing study always drew: per leg delta, psi, theta_g, phi_b
    specs = leg_specs([6.0], trials=8)
    cases = draw_cases(specs, np.random.default_rng(9), SPACING_CASES)
    rng = np.random.default_rng(9)
    for k in range(8):
        delta = float(np.clip(rng.normal(0.0, specs[k].heading_sigma_rad), -1.0, 1.0))
        psi, theta_g, phi_b = (float(rng.uniform(-math.pi, math.pi)) for _ in range(3))
        assert cases.theta_g[k] == theta_g and cases.phi_b[k] == phi_b
        assert cases.heading_est0[k] == theta_g - psi
        assert cases.heading0[k] == (theta_g - psi) - delta


def test_a_fixed_travel_direction_in_split_cases():
    specs = leg_specs([4.0], trials=10)
    free = draw_cases(specs, np.random.default_rng(2), CaseModel())
    fixed = draw_cases(specs, np.random.default_rng(2), CaseModel(travel_rad=-0.5))
    np.testing.assert_array_equal(free.heading0, fixed.heading0)
    rel = np.angle(np.exp(1j * (fixed.theta_g - fixed.heading0)))
    np.testing.assert_allclose(rel, -0.5, atol=1e-12)


def test_case_model_rejects_a_bad_travel_direction():
    for bad in (float("inf"), "x", True):
        with pytest.raises(ValueError, match="travel_rad"):
            CaseModel(travel_rad=bad)


# -- the fast path against the analytic model ----------------------------------------------
def test_fast_path_agrees_with_the_analytic_model_at_6_8_and_10_m():
    # 300 legs per point and direction keeps this a test (a few seconds); the full check at
    # 3,000 legs is the study rates.analytic_check. 99 % Wilson intervals; the seed is fixed.
    # The model where it applies: the start card's heading error plus the sandbox's start yaw.
    rows = analytic_check((6.0, 8.0, 10.0), trials=300, travel_rads=(WORST_TRAVEL_RAD, None),
                          seed=11, batch=300, confidence=0.99, n_angle=36)
    assert len(rows) == 6
    for row in rows:
        assert row.agrees_with_start_yaw, row
        assert row.analytic_start_yaw >= row.analytic
    worst = {r.leg_m: r.rate.rate for r in rows if r.travel_rad is not None}
    assert worst[10.0] > worst[6.0]


def test_start_yaw_has_the_three_wheels_symmetry():
    psi = np.array([0.0, 0.3, 1.1])
    yaw = start_yaw_rad(8.0, np.concatenate([psi, psi + 2 * math.pi / 3, psi + math.pi / 3]))
    a, b, c = yaw.reshape(3, -1)
    np.testing.assert_allclose(b, a, atol=1e-6)
    # nearly: the wheels' rates differ there, and with them the creep's slip (a slip ratio)
    # and the servo's torque (its torque-speed line limits a motoring wheel, not a braking one)
    np.testing.assert_allclose(c, -a, atol=0.15 * np.abs(a).max())
    assert 0.0 < np.abs(a).max() < math.radians(1.0)


# -- the failure curve and its crossing -----------------------------------------------------
def _truth(crossing_m: float = 8.0, required: float = 0.01, slope_m: float = -30.0):
    """A curve Phi(a + c / L) that reaches ``required`` at ``crossing_m``."""
    a = norm.ppf(required) - slope_m / crossing_m
    return FailureFit(a, slope_m)


def test_failure_rates_from_counts_and_their_intervals():
    rates = failure_rates({6.0: (1000, 0), 8.0: (1000, 12)})
    assert [r.leg_m for r in rates] == [6.0, 8.0]
    assert rates[0].low == pytest.approx(0.0, abs=1e-12) and 0.0 < rates[0].high < 0.005
    assert rates[1].low < 0.012 < rates[1].high
    with pytest.raises(ValueError, match="failures"):
        failure_rates({6.0: (10, 11)})


def test_fit_is_monotone_and_recovers_its_own_curve():
    truth = _truth()
    legs = np.array([4.0, 6.0, 8.0, 10.0, 12.0])
    n = np.full(len(legs), 10**9)
    counts = {float(L): (int(k), int(round(k * p))) for L, k, p in
              zip(legs, n, truth.rate_at(legs), strict=True)}
    fit = fit_failure_curve(failure_rates(counts))
    assert fit.slope_m < 0.0
    assert np.all(np.diff(fit.rate_at(np.linspace(1.0, 30.0, 50))) > 0.0)
    assert fit.spacing_for(0.01) == pytest.approx(8.0, rel=1e-4)


def test_crossing_interval_covers_the_true_crossing():
    truth, rng = _truth(), np.random.default_rng(3)
    legs = np.array([5.0, 6.5, 8.0, 9.5, 11.0])
    n = np.full(len(legs), 800)
    reps, covered = 150, 0
    for _ in range(reps):
        failed = rng.binomial(n, truth.rate_at(legs))
        rates = failure_rates({float(L): (int(k), int(f))
                               for L, k, f in zip(legs, n, failed, strict=True)})
        s = spacing_for_rate(rates, 0.01, n_boot=300, rng=rng)
        assert s.low <= s.leg_m <= s.high
        covered += s.low <= 8.0 <= s.high
    # 95 % intervals: 150 replicates give 142.5 on average (binomial sd 2.7)
    assert 132 <= covered <= 150


def test_adaptive_sampler_puts_its_legs_at_the_crossings():
    truth, sim_rng = _truth(), np.random.default_rng(4)
    asked = []

    def sample(leg_m, n, round_):
        asked.append((leg_m, n))
        return int(sim_rng.binomial(n, float(truth.rate_at(leg_m))))

    curve = adaptive_failure_curve(sample, [4.0, 6.0, 8.0, 10.0, 12.0, 14.0], initial_legs=200,
                                   near_legs=3000, batch_legs=1000, n_boot=300,
                                   rng=np.random.default_rng(5))
    for required in (0.01, 0.001):
        true_leg = truth.spacing_for(required)
        near = sum(r.n for r in curve.rates if abs(r.leg_m - true_leg) <= 0.75)
        assert near >= 3000
        s = curve.spacing(required)
        assert s.low <= true_leg <= s.high
        assert s.high - s.low < 1.0
    assert len(asked) > 6  # legs were added after the initial grid


def test_fast_path_sampler_is_seeded_by_round_and_counts_failures():
    sample = fast_path_sampler(replace(SPACING_CASES, travel_rad=WORST_TRAVEL_RAD), seed=2)
    first = sample(16.0, 200, 0)
    assert first == sample(16.0, 200, 0)
    assert 0 < first < 200  # about a quarter fail at 16 m along the long axis
    assert sample(3.0, 200, 1) == 0


def test_adaptive_sampler_leaves_crossings_beyond_the_tested_range_alone():
    truth = _truth(crossing_m=14.0)  # 1 % at 14 m, beyond the spacings tested; 0.1 % at 10 m
    asked = []

    def sample(leg_m, n, round_):
        asked.append(leg_m)
        return int(np.random.default_rng(round_).binomial(n, float(truth.rate_at(leg_m))))

    curve = adaptive_failure_curve(sample, [4.0, 8.0, 12.0], required=(0.01, 0.001),
                                   initial_legs=500, near_legs=(3000, 500), batch_legs=500,
                                   inside_only=True, n_boot=100, rng=np.random.default_rng(0))
    cross = fit_failure_curve(curve.rates).spacing_for(0.001)
    assert 4.0 <= cross <= 12.0  # the 0.1 % crossing is inside: it got its legs
    assert sum(r.n for r in curve.rates if abs(r.leg_m - cross) <= 0.5) >= 500
    assert all(abs(leg - 12.0) > 1e-9 for leg in asked[3:])  # none at the range's end for 1 %
    with pytest.raises(ValueError, match="one per required rate"):
        adaptive_failure_curve(sample, [4.0, 8.0], near_legs=(1, 2, 3),
                               rng=np.random.default_rng(0))


def test_a_curve_survives_its_json_record():
    from ceilnav.experiments.legs import curve_from_record, curve_record

    truth, rng = _truth(), np.random.default_rng(6)
    legs = [5.0, 8.0, 11.0]
    counts = {L: (1000, int(rng.binomial(1000, float(truth.rate_at(L))))) for L in legs}
    from ceilnav.experiments.legs import failure_curve

    curve = failure_curve(failure_rates(counts), n_boot=50, rng=rng)
    assert curve_from_record(curve_record(curve)) == curve
    never = curve_record(curve)
    never["spacings"][0]["high"] = None  # a results file's null: never reached
    assert curve_from_record(never).spacings[0].high == math.inf


# -- the physics of the fast path: monotone, and the worst direction is the worst ------------
@pytest.fixture(scope="module")
def direction_curves():
    """300 fast-path legs at 4-16 m per direction (the paper's method, the ideal robot)."""
    from ceilnav.experiments.legs import DIRECTIONS, failure_curve

    out = {}
    for d, (name, travel) in enumerate(DIRECTIONS.items()):
        sample = fast_path_sampler(replace(SPACING_CASES, travel_rad=travel), seed=20 + d)
        counts = {L: (300, sample(L, 300, k)) for k, L in enumerate((4.0, 7.0, 10.0, 13.0, 16.0))}
        out[name] = failure_curve(failure_rates(counts), n_boot=200,
                                  rng=np.random.default_rng(d))
    return out


def test_the_failure_rate_does_not_fall_with_spacing_on_the_fast_path(direction_curves):
    for name, curve in direction_curves.items():
        rates = curve.rates
        for i, shorter in enumerate(rates):
            for longer in rates[i + 1:]:
                assert longer.high >= shorter.low, (name, shorter, longer)
        assert rates[-1].rate > rates[0].rate, name  # and it does grow over 4-16 m
        fitted = curve.fit.rate_at(np.linspace(2.0, 20.0, 60))
        assert np.all(np.diff(fitted) >= 0.0), name


def test_the_worst_direction_needs_the_closest_cards(direction_curves):
    worst, averaged = direction_curves["worst"], direction_curves["averaged"]
    for w, a in zip(worst.rates, averaged.rates, strict=True):
        assert w.high >= a.low, (w, a)  # fails at least as often, within the intervals
    for required in (0.01, 0.001):
        assert worst.spacing(required).leg_m <= averaged.spacing(required).leg_m, required
