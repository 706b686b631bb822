"""End-to-end missions (ceilnav.mission): route map, camera, vision, recognition, guidance."""

import json
import math

import numpy as np
import pytest

from ceilnav.camera import CeilingCamera
from ceilnav.cli.mission import format_summary
from ceilnav.landmarks import Landmark
from ceilnav.mission import (
    MissionResult,
    plan_route,
    run_mission,
)
from ceilnav.routemap import MapError, RouteMap, data_path, load_paper_map

JSON_KEYS = {
    "visited", "reached", "reason", "time_s", "final_position_error_m",
    "final_heading_error_deg", "path_length_m",
}


@pytest.fixture(scope="module")
def paper_map():
    return load_paper_map()


@pytest.fixture(scope="module")
def paper_runs(paper_map):
    return {seed: run_mission(paper_map, "2", "7", seed=seed) for seed in (0, 1, 2)}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_mission_reaches_7_through_1_and_6(paper_runs, paper_map, seed):
    r = paper_runs[seed]
    assert isinstance(r, MissionResult)
    assert r.reached and r.reason == "reached"
    assert r.visited == ("2", "1", "6", "7") == r.planned
    assert r.final_position_error_m < 0.005  # the acceptance: under 5 mm
    assert abs(r.final_heading_error_deg) < 1.0
    # the true path is close to the three straight legs of the map
    legs = sum(paper_map.distance_m(a, b) for a, b in (("2", "1"), ("1", "6"), ("6", "7")))
    assert r.path_length_m == pytest.approx(legs, abs=0.1)
    # the legs at V (relative moves may be up to 2/sqrt(3) faster), plus frames waited on
    v = 0.1024
    assert legs / (2 / math.sqrt(3) * v) < r.time_s < legs / v + 30.0
    # the start heading comes from the seed, the position from the map
    lm2 = paper_map.landmark("2")
    assert r.start_pose_world[:2] == pytest.approx([lm2.x_m, lm2.y_m])
    assert r.truth_pose_world.shape == (len(r.truth_t_s), 3)


def test_seed_changes_start_heading_not_outcome(paper_runs):
    headings = {round(float(r.start_pose_world[2]), 6) for r in paper_runs.values()}
    assert len(headings) == 3
    again = run_mission(None, "2", "7", seed=1)  # deterministic for a seed
    assert again.start_pose_world[2] == paper_runs[1].start_pose_world[2]
    assert again.time_s == paper_runs[1].time_s
    assert again.final_position_error_m == pytest.approx(paper_runs[1].final_position_error_m)


def test_figure_13_snapshots(paper_runs):
    names = [s.event.name for s in paper_runs[0].snapshots]
    expected = [
        "start at 2", "leaves 2", "moves 2->1", "arrives 1", "leaves 1", "moves 1->6",
        "arrives 6", "leaves 6", "moves 6->7", "arrives 7", "final at 7",
    ]
    assert names == expected  # the paper's panels (a)-(k), in order (legs of 1.8-2.4 m)
    times = [s.event.t_s for s in paper_runs[0].snapshots]
    assert times == sorted(times)
    assert all(s.frame.shape == (480, 800, 3) for s in paper_runs[0].snapshots)
    panels = paper_runs[0].figure_13_panels()
    assert [p[0] for p in panels] == list("abcdefghijk")
    assert [p[1] for p in panels] == expected


def test_json_dict_and_summary(paper_runs):
    r = paper_runs[0]
    d = r.to_json_dict()
    assert JSON_KEYS <= set(d)
    assert json.loads(json.dumps(d)) == d
    assert d["visited"] == ["2", "1", "6", "7"] and d["reached"] is True
    text = format_summary(r)
    assert "2 -> 1 -> 6 -> 7" in text and "mm" in text and "deg" in text


def test_plot_mission(paper_runs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ceilnav.figures.guidance import plot_mission_path

    ax = plot_mission_path(paper_runs[0])
    assert len(ax.lines) >= 1
    plt.close(ax.figure)


def test_corridor_map_end_to_end():
    rm = RouteMap.load(data_path("corridor_map.json"))
    route = plan_route(rm, "A", "G")
    r = run_mission(rm, "A", "G", seed=3)
    assert r.reached and r.visited == tuple(route)
    assert r.final_position_error_m < 0.005


def test_hand_written_map_file(tmp_path):
    text = json.dumps({
        "landmarks": [
            {"symbol": "K", "x_m": 0.0, "y_m": 0.0, "phi_deg": 10},
            {"symbol": "P", "x_m": 0.3, "y_m": -1.6, "phi_deg": 200},
        ],
        "links": [["K", "P"]],
    })
    path = tmp_path / "office.json"
    path.write_text(text)
    d = run_mission(path, "K", "P", seed=5).to_json_dict()  # the CLI run: tests/test_cli.py
    assert d["visited"] == ["K", "P"] and d["reached"]
    assert d["final_position_error_m"] < 0.005


def test_no_landmark_at_startup(paper_map):
    r = run_mission(paper_map, "2", "7", camera=CeilingCamera([]))
    assert not r.reached and r.reason == "no_landmark_at_startup"
    assert r.visited == () and r.time_s < 1.0
    assert math.isnan(r.final_position_error_m)
    assert r.to_json_dict()["final_position_error_m"] is None


def test_missing_card_is_lost_in_bounded_time(paper_map):
    scene = [lm for lm in paper_map.landmarks if lm.symbol != "1"]
    r = run_mission(paper_map, "2", "7", camera=CeilingCamera(scene))
    assert not r.reached and r.reason == "lost"
    assert r.visited == ("2",)
    budget = 1.5 * paper_map.distance_m("2", "1") + 0.25
    assert r.time_s < budget / 0.1024 + 3.0
    assert r.events[-1].kind == "stop"
    # the error of a failed mission is measured from the last recognised landmark, and says so
    assert r.final_position_error_from == "2" == r.to_json_dict()["final_position_error_from"]


def test_swapped_card_is_not_ignored(paper_map):
    one = paper_map.landmark("1")
    scene = [lm for lm in paper_map.landmarks if lm.symbol != "1"]
    scene.append(Landmark("9", one.x_m, one.y_m, one.phi_rad))  # "9" printed where "1" hangs
    r = run_mission(paper_map, "2", "7", camera=CeilingCamera(scene))
    assert not r.reached
    assert r.reason == "unexpected_landmark"
    assert "'9'" in r.detail
    assert r.visited == ("2",)


def test_unreachable_target(tmp_path):
    data = {
        "landmarks": [
            {"symbol": "A", "x_m": 0.0, "y_m": 0.0, "phi_deg": 0},
            {"symbol": "B", "x_m": 2.0, "y_m": 0.0, "phi_deg": 90},
            {"symbol": "C", "x_m": 0.0, "y_m": 5.0, "phi_deg": 45},
            {"symbol": "D", "x_m": 2.0, "y_m": 5.0, "phi_deg": 135},
        ],
        "links": [["A", "B"], ["C", "D"]],
    }
    path = tmp_path / "islands.json"
    path.write_text(json.dumps(data))
    try:
        rm = RouteMap.load(path)
    except MapError as exc:  # a map layer may refuse disconnected maps outright
        assert "A" in str(exc) or "C" in str(exc)
    else:
        with pytest.raises((MapError, KeyError, ValueError)):
            run_mission(rm, "A", "D")


def test_heading_error_definition(paper_runs):
    r = paper_runs[2]
    est = r.guidance.theta_est_rad
    true = r.final_pose_world[2]
    diff = (math.degrees(est - true) + 180.0) % 360.0 - 180.0
    assert r.final_heading_error_deg == pytest.approx(diff)
    assert np.isfinite(r.truth_pose_world).all()


def two_card_file(tmp_path, dx=1.5):
    path = tmp_path / "two.json"
    path.write_text(json.dumps({
        "landmarks": [
            {"symbol": "K", "x_m": 0.0, "y_m": 0.0, "phi_deg": 10},
            {"symbol": "P", "x_m": dx, "y_m": 0.2, "phi_deg": 200},
        ],
        "links": [["K", "P"]],
    }))
    return path


def test_ready_simulator_and_animation(tmp_path):
    from ceilnav.robot import RobotParams
    from ceilnav.sim import KinematicSimulator

    rm = RouteMap.load(two_card_file(tmp_path))
    params = RobotParams()
    sim = KinematicSimulator(CeilingCamera(rm.landmarks, params), params,
                             pose_world=(0.0, 0.0, 2.5))
    r = run_mission(rm, "K", "P", robot=sim)
    assert r.reached and r.start_pose_world[2] == pytest.approx(2.5)
    assert r.final_position_error_m < 0.005
    import matplotlib

    matplotlib.use("Agg")
    from ceilnav.figures.guidance import animate_mission

    gif = animate_mission(r, tmp_path / "m.gif", step=25)
    assert gif.exists() and gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


def test_bench_mission_reports_numbers(tmp_path):
    from ceilnav.mission import bench_mission

    b = bench_mission(route_map=RouteMap.load(two_card_file(tmp_path)), start="K", target="P")
    assert {"real_time_factor", "sim_time_s", "wall_time_s", "frames"} <= set(b)
    assert b["reached"] and b["frames"] > 50 and b["sim_time_s"] > 10.0
    assert b["real_time_factor"] > 0 and b["wall_time_s"] > 0
    assert b["repeats"] == 1 and b["median_real_time_factor"] == b["real_time_factor"]


def test_bench_mission_keeps_the_fastest_of_its_runs(tmp_path):
    from ceilnav.mission import bench_mission

    made = []

    def setup():
        made.append(object())
        return None, None

    b = bench_mission(route_map=RouteMap.load(two_card_file(tmp_path)), start="K", target="P",
                      estimator_setup=setup, repeats=3)
    assert len(made) == 4  # one warm-up and three timed runs
    assert b["repeats"] == 3 and b["real_time_factor"] >= b["median_real_time_factor"] > 0
    assert b["wall_time_s"] == pytest.approx(b["sim_time_s"] / b["real_time_factor"])
    for bad in (0, 101, 2.0, True):
        with pytest.raises(ValueError, match="repeats"):
            bench_mission(repeats=bad)


def test_bench_mission_runs_an_estimate_aided_mission(tmp_path):
    from ceilnav.estimation import EkfEstimator
    from ceilnav.guidance import GuidanceParams
    from ceilnav.mission import bench_mission

    made = []

    def setup():
        made.append(EkfEstimator())
        return made[-1], GuidanceParams(steer_to_card=True)

    b = bench_mission(route_map=RouteMap.load(two_card_file(tmp_path)), start="K", target="P",
                      estimator_setup=setup)
    # a fresh estimator for the warm-up and for the timed run, each used
    assert b["reached"] and len(made) == 2 and made[0] is not made[1]
    assert all(e.localised for e in made)


def test_target_is_start(paper_map):
    r = run_mission(paper_map, "7", "7", seed=4)
    assert r.reached and r.visited == ("7",) and r.planned == ("7",)
    assert r.final_position_error_m < 0.005 and r.time_s < 2.0
    with pytest.raises(ValueError, match="seed"):
        run_mission(paper_map, "7", "7", seed="x")
    with pytest.raises(KeyError):
        run_mission(paper_map, "7", "Q")


def test_mission_under_a_degraded_camera_still_reaches_7():
    from ceilnav.camera import Degradation

    deg = Degradation(noise_sigma=6.0, gain=0.75, gradient=0.4, defocus_sigma_px=1.0,
                      colour_cast=(1.05, 1.0, 0.95), bayer=True)
    res = run_mission(None, "2", "7", seed=2, degradation=deg)
    assert res.reached and tuple(res.visited) == ("2", "1", "6", "7")
    assert res.final_position_error_m < 0.005


def test_degradation_with_a_ready_simulator_is_refused():
    from ceilnav.camera import CeilingCamera, Degradation
    from ceilnav.routemap import load_paper_map
    from ceilnav.sim import KinematicSimulator

    rm = load_paper_map()
    lm = rm.landmark("2")
    sim = KinematicSimulator(CeilingCamera(rm.landmarks), pose_world=(lm.x_m, lm.y_m, 0.0))
    with pytest.raises(ValueError, match="ready simulator"):
        run_mission(rm, "2", "7", robot=sim, degradation=Degradation(noise_sigma=2.0))
    with pytest.raises(ValueError, match="robot="):  # an instance is not a factory
        run_mission(rm, "2", "7", simulator=sim)


def test_degraded_camera_draws_fresh_noise_and_validates():
    from ceilnav.camera import CeilingCamera, Degradation, DegradedCamera
    from ceilnav.landmarks import Landmark

    cam = CeilingCamera([Landmark("5", 0.0, 0.0, 0.0)])
    view = DegradedCamera(cam, Degradation(noise_sigma=5.0), np.random.default_rng(0))
    a, b = view.capture((0, 0, 0)), view.capture((0, 0, 0))
    assert a.shape == (480, 800, 3) and not np.array_equal(a, b)
    with pytest.raises(ValueError, match="rng"):
        DegradedCamera(cam, Degradation(), None)
    with pytest.raises(ValueError, match="Degradation"):
        DegradedCamera(cam, "noisy", np.random.default_rng(0))


def test_simulator_class_is_a_factory_and_gets_the_simulator_stream(paper_runs):
    from ceilnav.sim import KinematicSimulator

    # the class itself (it once raised TypeError)
    r = run_mission(None, "2", "7", simulator=KinematicSimulator)
    assert r.reached and r.visited == ("2", "1", "6", "7")
    assert r.time_s == paper_runs[0].time_s  # the default factory is this class
    seen = {}

    def factory(camera, params, pose_world, rng):
        seen["rng"] = rng
        seen["pose"] = np.array(pose_world)
        return KinematicSimulator(camera, params, pose_world, rng)

    r2 = run_mission(None, "2", "7", seed=0, simulator=factory)
    assert r2.reached and isinstance(seen["rng"], np.random.Generator)
    assert seen["pose"] == pytest.approx(r2.start_pose_world)
    with pytest.raises(ValueError, match="factory"):
        run_mission(None, "2", "7", simulator="kinematic")


def test_named_streams_from_one_seed_sequence():
    from ceilnav.mission import STREAMS, mission_streams

    a, b = mission_streams(5), mission_streams(5)
    assert tuple(a) == STREAMS
    draws = {name: g.uniform(size=4) for name, g in a.items()}
    for name, g in b.items():  # deterministic for a seed
        assert np.array_equal(g.uniform(size=4), draws[name])
    # independent streams; the start heading keeps the default_rng(seed) of earlier releases
    assert len({tuple(v) for v in draws.values()}) == 3
    assert np.array_equal(draws["start_heading"], np.random.default_rng(5).uniform(size=4))
    with pytest.raises(ValueError, match="seed"):
        mission_streams(-1)


def test_estimate_beside_the_truth(paper_runs):
    r = paper_runs[0]
    n = len(r.guidance.log)
    assert r.estimate_pose_world.shape == r.truth_at_frames_world.shape == (n, 3)
    assert np.isfinite(r.truth_at_frames_world).all()
    loc = r.guidance.log.localised
    assert loc[-1] and loc.mean() > 0.9  # localised from the start landmark on
    # dead reckoning from the commanded steps follows the no-slip truth to within millimetres
    err = np.hypot(*(r.estimate_pose_world[loc, :2] - r.truth_at_frames_world[loc, :2]).T)
    assert err.max() < 0.005
    assert r.final_estimate_error_m < 0.005
    assert r.estimator == "DeadReckoning" and r.final_estimate_std is None
    d = r.to_json_dict()
    assert JSON_KEYS <= set(d)
    assert d["estimator"] == "DeadReckoning" and d["final_estimate_std"] is None
    assert d["final_position_error_from"] == "7" == r.final_position_error_from
    assert d["final_estimate_world"] == pytest.approx(list(r.final_estimate_world))
    assert np.isnan(r.guidance.log.covariance_est).all()
