import math

import numpy as np
import pytest

from ceilnav import RobotParams
from ceilnav import kinematics as kin
from ceilnav import motors as mot

P = RobotParams()


def _runs(levels):
    """Lengths of the high and low runs of a 0/1 train, and the rising-edge indices."""
    lv = np.asarray(levels, dtype=int)
    padded = np.concatenate([[0], lv, [0]])
    d = np.diff(padded)
    rises = np.flatnonzero(d == 1)
    falls = np.flatnonzero(d == -1)
    return falls - rises, rises


def _many_commands():
    rng = np.random.default_rng(7)
    cases = {(0, 1), (0, 17), (1, 2), (1, 3), (2, 4), (5, 10), (5, 11), (7, 15), (49, 100)}
    for n in (2, 3, 9, 10, 64, 101, 2249, 2250, 15744):
        cases |= {(0, n), (n // 2, n), (max(n // 2 - 1, 0), n), (1, n), (n // 3, n), (n // 7, n)}
    for _ in range(120):
        n = int(rng.integers(1, 3000))
        cases.add((int(rng.integers(0, n // 2 + 1)), n))
    return sorted(cases)


@pytest.mark.parametrize("s,n", _many_commands())
def test_divider_exact_count_duty_and_fsm_agree(s, n):
    fsm = mot.FrequencyDivider()
    fsm.load(s, n)
    levels = fsm.run()
    assert fsm.state == "done" and fsm.pulses == s and fsm.accumulator == 0
    assert levels.shape == (n,)
    np.testing.assert_array_equal(levels, mot.divider_pulse_train(s, n))
    highs, rises = _runs(levels)
    assert rises.size == s  # exact pulse count
    np.testing.assert_array_equal(rises, mot.divider_rising_edges(s, n))
    assert levels[-1] == 0  # trains concatenate without merging edges
    if s:
        half = n / (2 * s)
        # 50 % duty to within one input cycle: every half lasts floor or ceil of N/2S
        assert np.all((highs == math.floor(half)) | (highs == math.ceil(half)))
        lows = np.diff(rises) - highs[:-1]
        assert np.all((lows == math.floor(half)) | (lows == math.ceil(half)))
        # uniform rate: every period within one cycle of N/S, never faster than f_max
        periods = np.diff(rises)
        assert np.all(np.abs(periods - n / s) < 1 + 1e-12)
        assert np.all(periods >= 2)
        assert abs(int(levels.sum()) - n / 2) <= s / 2 + 1
    # closed-form count of emitted steps after every prefix of cycles
    k = np.arange(n + 1)
    counted = np.concatenate([[0], np.cumsum(np.diff(np.concatenate([[0], levels])) == 1)])
    np.testing.assert_array_equal(mot.divider_steps_done(s, n, k), counted)


def test_divider_max_rate_toggles_every_cycle():
    levels = mot.divider_pulse_train(50, 100)
    np.testing.assert_array_equal(levels, np.tile([1, 0], 50))


def test_divider_even_division_is_exactly_fifty_percent():
    # N / 2S whole: every half exactly N / 2S cycles
    highs, rises = _runs(mot.divider_pulse_train(8, 96))
    assert np.all(highs == 6) and np.all(np.diff(rises) == 12)


@pytest.mark.parametrize("s,n", [(51, 100), (2, 3), (1, 1), (1, 0)])
def test_divider_rejects_faster_than_fmax(s, n):
    with pytest.raises(ValueError, match="f_max"):
        mot.divider_pulse_train(s, n)
    with pytest.raises(ValueError, match="f_max"):
        mot.FrequencyDivider().load(s, n)


@pytest.mark.parametrize("s,n", [(-1, 10), (1.5, 10), (True, 10), (2, "10"), (None, 4)])
def test_divider_rejects_non_counts(s, n):
    with pytest.raises(ValueError, match="whole number"):
        mot.divider_pulse_train(s, n)


def test_fsm_idle_and_done_hold_output_low():
    fsm = mot.FrequencyDivider()
    assert fsm.state == "idle" and fsm.tick() == 0
    fsm.load(0, 0)
    assert fsm.state == "done" and fsm.run().size == 0
    fsm.load(1, 2)
    assert fsm.run().tolist() == [1, 0] and fsm.tick() == 0 and fsm.pulses == 1


def test_input_clock_is_twice_fmax():
    assert mot.input_clock_hz(P) == 2 * 7872.0


def test_quantisation_is_68_33_steps_per_wheel_degree():
    steps = mot.quantise_wheel_angles(np.radians([1.0, -10.0, 360.0]), P)
    np.testing.assert_array_equal(steps, [68, -683, 24600])
    rng = np.random.default_rng(1)
    d = rng.normal(size=(50, 3))
    for row in d:
        q = mot.quantise_wheel_angles(row, P)
        assert np.all(np.abs(q - row * P.steps_per_wheel_rad) <= 0.5)


def test_rectangular_move_eq13_all_wheels_finish_together():
    rng = np.random.default_rng(2)
    for _ in range(40):
        delta_robot = rng.uniform(-0.4, 0.4, size=2)
        inc = kin.move_increments(delta_robot, P)
        move = mot.plan_move(inc, P)
        steps = np.asarray(move.steps)
        s_max = np.abs(steps).max()
        # eq. (13) on the quantised increments, rounded up to whole input cycles
        t13 = P.wheel_radius_m * (s_max / P.steps_per_wheel_rad) / P.max_linear_speed_m_s
        assert t13 - 1e-12 <= move.duration_s < t13 + 1 / mot.input_clock_hz(P) + 1e-12
        assert move.cycles >= 2 * s_max  # fastest wheel at most f_max
        assert np.all(move.peak_step_rate_hz <= P.max_step_rate_hz * (1 + 1e-12))
        np.testing.assert_array_equal(move.steps_after_cycles(move.cycles), steps)
        np.testing.assert_array_equal(move.steps_after_cycles(0), 0)
        for w in range(3):
            train = move.pulse_train(w)
            expected = mot.divider_pulse_train(abs(steps[w]), move.cycles)
            np.testing.assert_array_equal(train, expected)
            times = move.pulse_times_s(w)
            assert times.size == abs(steps[w])
            assert np.all(times < move.duration_s)
            if times.size > 1:
                assert np.min(np.diff(times)) >= 1 / P.max_step_rate_hz - 1e-12


def test_rate_proportional_to_steps_so_motion_is_synchronous():
    move = mot.plan_steps([3000, -1500, 600], P)
    n = np.arange(0, move.cycles + 1, 97)
    done = move.steps_after_cycles(n)
    ideal = np.outer(n / move.cycles, move.steps)
    assert np.all(np.abs(done - ideal) <= 0.5 + 1e-9)


def test_slower_profile_takes_proportionally_longer():
    fast = mot.plan_steps([2000, 0, -2000], P)
    slow = mot.plan_steps([2000, 0, -2000], P, mot.MotionProfile(speed_m_s=0.05))
    ratio = slow.duration_s / fast.duration_s
    assert ratio == pytest.approx(P.max_linear_speed_m_s / 0.05, rel=1e-3)


@pytest.mark.parametrize("accel", [0.05, 0.2, 1.0, 10.0])
@pytest.mark.parametrize("steps", [[3915, -1958, 783], [40, 10, -25], [20000, 20000, 20000]])
def test_trapezoidal_profile(accel, steps):
    prof = mot.MotionProfile(accel_m_s2=accel)
    rect = mot.plan_steps(steps, P)
    trap = mot.plan_steps(steps, P, prof)
    assert trap.kind == "trapezoidal" and rect.kind == "rectangular"
    assert trap.duration_s > rect.duration_s
    assert np.all(trap.peak_step_rate_hz <= P.max_step_rate_hz * (1 + 1e-9))
    np.testing.assert_array_equal(trap.steps_after_cycles(trap.cycles), steps)
    # progress is monotone, starts and ends at rest, and is continuous at the phase joins
    t = np.linspace(0, trap.duration_s, 2001)
    u = trap.progress(t)
    assert u[0] == 0 and u[-1] == pytest.approx(1.0)
    assert np.all(np.diff(u) >= -1e-15)
    du = np.diff(u) / np.diff(t)
    eps = trap.ramp_s * 1e-3
    assert trap.progress(eps) / eps < 0.01 * du.max()
    assert (1 - trap.progress(trap.duration_s - eps)) / eps < 0.01 * du.max()
    # the fastest wheel's rim never exceeds V nor accelerates beyond A (beyond sampling slack)
    rim = np.abs(np.asarray(steps)).max() / P.steps_per_wheel_rad * P.wheel_radius_m
    assert np.max(du) * rim <= P.max_linear_speed_m_s * (1 + 1e-9)
    assert np.max(np.abs(np.diff(du) / np.diff(t)[1:])) * rim <= accel * 1.01
    for w in range(3):
        train = trap.pulse_train(w)
        highs, rises = _runs(train)
        assert rises.size == abs(steps[w])
        np.testing.assert_array_equal(rises, trap.rising_edge_cycles(w))
        if rises.size > 1:
            assert np.diff(rises).min() >= 2  # at most f_max
        # the count steps_after matches the train, and follows |S| u within half a step
        k = np.linspace(0, trap.cycles, 50).astype(np.int64)
        cum = np.concatenate([[0], np.cumsum(np.diff(np.concatenate([[0], train])) == 1)])
        np.testing.assert_array_equal(np.abs(trap.steps_after_cycles(k)[:, w]), cum[k])
        ideal = abs(steps[w]) * trap.progress(k / trap.f_in_hz)
        assert np.all(np.abs(cum[k] - ideal) <= 0.5 + 1e-6)


def test_zero_move_takes_no_time():
    move = mot.plan_move([0.0, 1e-6, -1e-6], P)
    assert move.steps == (0, 0, 0) and move.cycles == 0 and move.duration_s == 0.0
    np.testing.assert_array_equal(move.steps_after_cycles(5), 0)
    assert move.pulse_train(0).size == 0


def test_steps_at_time_counts_edges_strictly_before():
    move = mot.plan_steps([10, 5, 0], P)
    edges = move.pulse_times_s(0)
    assert move.steps_at(edges[3])[0] == 3
    assert move.steps_at(edges[3] + 0.5 / move.f_in_hz)[0] == 4
    assert move.steps_at(-1.0).tolist() == [0, 0, 0]
    assert move.steps_at(10.0).tolist() == [10, 5, 0]


def test_profile_and_move_validation():
    for bad in (0.0, -1.0, float("nan"), float("inf"), "fast", True):
        with pytest.raises(ValueError, match="speed_m_s"):
            mot.MotionProfile(speed_m_s=bad)
        with pytest.raises(ValueError, match="accel_m_s2"):
            mot.MotionProfile(accel_m_s2=bad)
    with pytest.raises(ValueError, match="f_max"):
        mot.plan_steps([100, 0, 0], P, mot.MotionProfile(speed_m_s=0.2))
    with pytest.raises(ValueError, match="whole numbers"):
        mot.plan_steps([1.5, 0, 0], P)
    with pytest.raises(ValueError, match="whole numbers"):
        mot.plan_steps([1, 2], P)
    with pytest.raises(ValueError, match="3 finite"):
        mot.plan_move([0.1, float("nan"), 0.0], P)
    with pytest.raises(ValueError, match="f_max"):
        mot.constant_rate_move([6, 0, 0], 10, P)
    with pytest.raises(ValueError, match="profile"):
        mot.plan_steps([1, 0, 0], P, profile="trapezoid")
    with pytest.raises(ValueError, match="wheel"):
        mot.plan_steps([1, 0, 0], P).pulse_train(3)
    with pytest.raises(ValueError, match="ramp_s"):
        mot.StepMove((1, 0, 0), 10, 100.0, ramp_s=1.0)


def _free_running_reference(acc, level, inc, n):
    """Per-cycle accumulator model of the free-running divider (Figure 10, no fixed N)."""
    m = mot.RATE_ACCUMULATOR_MODULUS
    rises = 0
    for _ in range(n):
        acc += inc
        if acc >= m:
            acc -= m
            level ^= 1
            rises += level
    return rises, acc, level


def test_free_running_divider_matches_per_cycle_model():
    rng = np.random.default_rng(5)
    m = mot.RATE_ACCUMULATOR_MODULUS
    for _ in range(60):
        acc = int(rng.integers(0, m))
        level = int(rng.integers(0, 2))
        inc = int(rng.choice([0, m, int(rng.integers(0, m + 1))]))
        n = int(rng.integers(0, 400))
        assert mot.free_running_divider(acc, level, inc, n) == _free_running_reference(
            acc, level, inc, n
        )
    # splitting a run anywhere changes nothing (the phase carries over)
    state = (0, 0)
    total = 0
    inc = mot.rate_increment(5000.0, 2 * 7872.0)
    for n in (2249, 2249, 2250, 1, 0, 777):
        r, a, lv = mot.free_running_divider(*state, inc, n)
        total += r
        state = (a, lv)
    assert total == mot.free_running_divider(0, 0, inc, 2249 * 2 + 2250 + 1 + 777)[0]


def test_rate_increment_caps_at_fmax():
    f_in = mot.input_clock_hz(P)
    assert mot.rate_increment(P.max_step_rate_hz, f_in) == mot.RATE_ACCUMULATOR_MODULUS
    assert mot.rate_increment(-P.max_step_rate_hz * (1 + 1e-12), f_in) == (
        mot.RATE_ACCUMULATOR_MODULUS
    )
    assert mot.rate_increment(0.0, f_in) == 0
    # one second at a rate gives that many steps, to within one
    inc = mot.rate_increment(1234.5, f_in)
    assert abs(mot.free_running_divider(0, 0, inc, int(f_in))[0] - 1234.5) <= 1
    with pytest.raises(ValueError, match="exceeds f_max"):
        mot.rate_increment(P.max_step_rate_hz * 1.01, f_in)
    with pytest.raises(ValueError, match="finite"):
        mot.rate_increment(float("nan"), f_in)
    with pytest.raises(ValueError, match="free_running_divider needs"):
        mot.free_running_divider(0, 2, 1, 1)
