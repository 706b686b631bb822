"""Tests of ceilnav.openloop: the open-loop leg's miss against the camera's view."""

import math

import numpy as np
import pytest

from ceilnav import openloop as ol
from ceilnav.camera import CeilingCamera
from ceilnav.landmarks import DEFAULT_DESIGN, Landmark
from ceilnav.robot import RobotParams
from ceilnav.routemap import load_paper_map

#: The heading error the paper map's leg lengths were chosen for (ceilnav/data/paper_map.json).
STATED_HEADING_ERROR_RAD = math.radians(2.0)


@pytest.fixture(scope="module")
def paper_map():
    return load_paper_map()


@pytest.mark.parametrize("leg_m", [0.5, 1.6, 2.4, 4.0])
@pytest.mark.parametrize("delta_deg", [-6.0, -0.5, 0.0, 1.0, 3.0, 10.0])
@pytest.mark.parametrize("psi_deg", [0.0, 73.0])
def test_simulated_miss_agrees_with_analytic(leg_m, delta_deg, psi_deg):
    delta = math.radians(delta_deg)
    sim = ol.simulate_leg(leg_m, delta, theta_g_rad=1.1, travel_dir_robot_rad=math.radians(psi_deg))
    q = ol.quantisation_bound_m(leg_m)
    # signed components: the robot travels along theta_g - delta
    assert abs(sim.cross_track_m - (-leg_m * math.sin(delta))) <= q
    assert abs(sim.along_track_m - (-leg_m * (1 - math.cos(delta)))) <= q
    if delta != 0.0:
        assert abs(sim.lateral_miss_m - ol.lateral_miss_m(leg_m, delta)) <= q
        assert abs(sim.endpoint_miss_m - ol.endpoint_miss_m(leg_m, delta)) <= q
        assert sim.lateral_miss_m <= ol.miss_bound_m(leg_m, delta)
    assert sim.duration_s == pytest.approx(leg_m / RobotParams().max_linear_speed_m_s, abs=1e-4)


def test_quantisation_is_small_and_grows_with_length():
    q = ol.quantisation_bound_m(np.array([0.0, 1.0, 2.4]))
    assert np.all(np.diff(q) > 0)
    assert q[0] < 50e-6 and q[2] < 0.3e-3  # tens of micrometres, < 0.3 mm on the longest leg
    assert ol.step_rim_m() == pytest.approx(0.05093 * 2 * math.pi / 24600)


def test_leg_study_grid():
    study = ol.leg_study([1.0, 3.0], np.radians([0.5, 4.0]))
    assert study.simulated_m.shape == (2, 2)
    assert study.within_quantisation
    assert study.max_model_error_m < 1e-4
    assert np.allclose(study.analytic_m, [[1, 1], [3, 3]] * np.abs(np.sin(np.radians([0.5, 4]))))


def test_allowable_miss_is_half_short_extent_minus_card_radius():
    params = RobotParams()
    width_m, height_m = params.field_of_view_m
    r = ol.card_radius_m()
    half_diagonal = math.hypot(DEFAULT_DESIGN.width_m, DEFAULT_DESIGN.height_m) / 2
    assert half_diagonal - 1e-9 <= r < 1.5 * half_diagonal  # the origin is near the card centre
    assert ol.allowable_miss_m() == pytest.approx(height_m / 2 - r)
    # along the image's short axis the lateral window is the long one
    assert ol.allowable_miss_m(travel_dir_robot_rad=math.pi / 2) == pytest.approx(width_m / 2 - r)
    psis = np.linspace(0, 2 * np.pi, 73)
    assert min(ol.allowable_miss_m(travel_dir_robot_rad=p) for p in psis) == pytest.approx(
        ol.allowable_miss_m())


def test_max_leg_length_decreases_with_heading_error():
    deltas = np.radians(np.linspace(0.0, 30.0, 61))
    lmax = ol.max_leg_length_m(deltas)
    assert np.all(np.diff(lmax) < 0)
    assert np.isfinite(lmax[0])
    # the limit is where the bound meets the allowable miss
    for d, length in zip(deltas[1:], lmax[1:], strict=True):
        assert ol.miss_bound_m(length, d) == pytest.approx(ol.allowable_miss_m(), rel=1e-9)
    # and max_heading_error_rad is its inverse
    assert ol.max_heading_error_rad(lmax[10]) == pytest.approx(deltas[10], rel=1e-9)


def test_paper_map_legs_within_limit_at_stated_heading_error(paper_map):
    legs = ol.map_legs(paper_map)
    assert {leg.name for leg in legs} == {"1-2", "1-6", "1-9", "6-7"}
    lmax = ol.max_leg_length_m(STATED_HEADING_ERROR_RAD)
    for leg in legs:
        assert leg.leg_m <= lmax
        assert ol.miss_bound_m(leg.leg_m, STATED_HEADING_ERROR_RAD) < ol.allowable_miss_m()
        assert leg.leg_m >= ol.min_leg_length_m()  # leaves before the next card arrives
        assert ol.max_heading_error_rad(leg.leg_m) > STATED_HEADING_ERROR_RAD


def test_simulated_limit_of_map_leg_is_at_least_analytic(paper_map):
    leg = next(leg for leg in ol.map_legs(paper_map) if leg.name == "1-6")
    sim_limit = ol.simulated_max_heading_error_rad(paper_map, leg, tol_rad=2e-4)
    analytic = ol.max_heading_error_rad(leg.leg_m)
    assert analytic <= sim_limit < analytic + math.radians(2.0)
    # just inside the analytic limit the card is seen whole for several frames; far outside, never
    inside = ol.simulate_map_leg(paper_map, leg, 0.98 * analytic)
    outside = ol.simulate_map_leg(paper_map, leg, 1.5 * sim_limit)
    assert inside.frames_card_whole >= 3
    assert outside.frames_card_whole == 0


def test_card_whole_in_view_matches_camera():
    lm = Landmark("6", 1.0, 0.5, math.radians(272))
    cam = CeilingCamera([lm])
    rng = np.random.default_rng(4)
    poses = np.column_stack([rng.uniform(0.4, 1.6, 200), rng.uniform(0.1, 0.9, 200),
                             rng.uniform(-math.pi, math.pi, 200)])
    ours = ol.card_whole_in_view(lm, poses)
    ref = np.array([len(cam.landmarks_in_view(p)) == 1 for p in poses])
    assert ours.any() and not ours.all()
    assert np.array_equal(ours, ref)
    assert ol.card_whole_in_view(lm, (1.0, 0.5, 0.0)) is True


@pytest.mark.parametrize(
    "call",
    [
        lambda: ol.lateral_miss_m(-1.0, 0.01),
        lambda: ol.lateral_miss_m(1.0, math.pi / 2),
        lambda: ol.lateral_miss_m(float("nan"), 0.01),
        lambda: ol.endpoint_miss_m(0.0, 0.01),
        lambda: ol.max_leg_length_m(2.0),
        lambda: ol.max_leg_length_m("a lot"),
        lambda: ol.max_heading_error_rad(0.0),
        lambda: ol.max_heading_error_rad(1e5),
        lambda: ol.quantisation_bound_m(-0.1),
        lambda: ol.quantisation_bound_m(1.0, speed_m_s=1.0),
        lambda: ol.allowable_miss_m(card_radius=0.3),
        lambda: ol.allowable_miss_m(card_radius=-0.01),
        lambda: ol.allowable_miss_m(params="paper"),
        lambda: ol.card_radius_m([]),
        lambda: ol.card_radius_m(["?"]),
        lambda: ol.simulate_leg(1.0, 0.01, overshoot_m=-1.0),
        lambda: ol.simulate_leg(1.0, 0.01, theta_g_rad=float("inf")),
        lambda: ol.simulate_leg(1.0, 0.01, landmark="6"),
        lambda: ol.simulate_leg(1.0, 0.01, speed_m_s=0.0),
        lambda: ol.card_whole_in_view("6", (0.0, 0.0, 0.0)),
    ],
)
def test_bad_arguments_raise_value_error(call):
    with pytest.raises(ValueError):
        call()


def test_bad_bisection_arguments_raise(paper_map):
    leg = ol.map_legs(paper_map)[0]
    with pytest.raises(ValueError, match="min_frames_whole"):
        ol.simulated_max_heading_error_rad(paper_map, leg, min_frames_whole=0)
    with pytest.raises(ValueError, match="min_frames_whole must be a whole number"):
        ol.simulated_max_heading_error_rad(paper_map, leg, min_frames_whole="2")
    with pytest.raises(ValueError, match="tol_rad"):
        ol.simulated_max_heading_error_rad(paper_map, leg, tol_rad=0.0)
    with pytest.raises(ValueError, match="direction"):
        ol.simulated_max_heading_error_rad(paper_map, leg, travel_dirs_robot_rad=())


def test_map_leg_limits_of_paper_map(paper_map):
    limits = ol.map_leg_limits(paper_map, STATED_HEADING_ERROR_RAD, tol_rad=5e-4)
    assert len(limits) == 2 * len(paper_map.links)
    for lim in limits:
        assert lim.within_limit
        assert lim.miss_m < ol.allowable_miss_m()
        # the exact card shape never does worse than the any-orientation disc
        assert lim.simulated_max_heading_error_rad >= lim.max_heading_error_rad - 5e-4
    text = ol.format_leg_limits(limits)
    assert "1-6" in text and "6-1" in text and "2.00 deg" in text


def test_with_orientation_error(paper_map):
    err = math.radians(3.0)
    moved = ol.with_orientation_error(paper_map, "2", err)
    for sym in paper_map.symbols:
        shift = moved.landmark(sym).phi_rad - paper_map.landmark(sym).phi_rad
        assert shift == pytest.approx(err if sym == "2" else 0.0)
    assert moved.links == paper_map.links
    assert moved.next_hop("2", "7") == paper_map.next_hop("2", "7")
    with pytest.raises(ValueError, match="'5'"):
        ol.with_orientation_error(paper_map, "5", err)
    with pytest.raises(ValueError):
        ol.with_orientation_error(paper_map, "2", float("nan"))


def test_simulate_leg_takes_a_simulator_factory():
    from ceilnav.sim import KinematicSimulator

    calls = []

    def factory(camera, params, pose_world, rng):
        calls.append((camera, np.array(pose_world), rng))
        return KinematicSimulator(camera, params, pose_world, rng)

    rng = np.random.default_rng(1)
    a = ol.simulate_leg(1.8, 0.02, theta_g_rad=0.3, simulator=factory, rng=rng)
    b = ol.simulate_leg(1.8, 0.02, theta_g_rad=0.3)  # the kinematic simulator by default
    assert len(calls) == 1 and calls[0][0] is None and calls[0][2] is rng
    np.testing.assert_array_equal(a.frame_poses_world, b.frame_poses_world)
    assert a.cross_track_m == b.cross_track_m
    with pytest.raises(ValueError, match="factory"):
        ol.simulate_leg(1.0, 0.01, simulator="kinematic")
    with pytest.raises(ValueError, match="rng"):
        ol.simulate_leg(1.0, 0.01, rng=1)


def test_leg_study_runs_its_legs_on_run_trials_with_the_same_results():
    from concurrent.futures import ThreadPoolExecutor

    lengths, deltas = [1.0, 2.5], np.radians([-1.0, 3.0])
    # what the study computed before it ran on run_trials: one simulate_leg per cell
    direct = [[ol.simulate_leg(length, delta, theta_g_rad=0.4).lateral_miss_m
               for delta in deltas] for length in lengths]
    serial = ol.leg_study(lengths, deltas, theta_g_rad=0.4)
    with ThreadPoolExecutor(2) as pool:
        pooled = ol.leg_study(lengths, deltas, theta_g_rad=0.4, executor=pool, seed=5)
    assert np.array_equal(serial.simulated_m, direct)
    assert np.array_equal(pooled.simulated_m, direct)


def test_map_leg_limits_run_their_legs_on_run_trials_with_the_same_results(paper_map):
    from concurrent.futures import ThreadPoolExecutor

    legs = ol.map_legs(paper_map)[:3]
    direct = [ol.simulated_max_heading_error_rad(paper_map, leg, tol_rad=2e-3) for leg in legs]
    with ThreadPoolExecutor(2) as pool:
        limits = ol.map_leg_limits(paper_map, STATED_HEADING_ERROR_RAD, both_directions=False,
                                   tol_rad=2e-3, executor=pool)
    assert [lim.leg for lim in limits] == ol.map_legs(paper_map)
    assert [lim.simulated_max_heading_error_rad for lim in limits[:3]] == direct
    with pytest.raises(ValueError, match="rng"):
        ol.simulated_max_heading_error_rad(paper_map, legs[0], rng=3)
