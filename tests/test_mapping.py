"""Map building: the coverage lanes, the factor graph, surveys on the kinematic simulator.

The surveys run the whole chain (camera frames, vision, guidance legs, GTSAM) on the
kinematic simulator: the paper's world must come out within 2 cm and 1 deg of the truth
and drive a mission through the true world; a world with a loop, written here, on a
robot whose wheels are not quite the size the odometry believes, must come out whole,
and the loop closures must shrink its largest error.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from ceilnav.cli import main
from ceilnav.estimation import EkfParams
from ceilnav.frames import compose_poses, invert_pose
from ceilnav.landmarks import Landmark
from ceilnav.mapping import (
    Area,
    SurveyParams,
    accepted_pairs,
    estimate_map,
    landmarks_in_card_frame,
    lane_spacing_m,
    lawnmower_lanes,
    survey,
)
from ceilnav.mapping.record import Contact, KeyFrame, SurveyRecord, SurveySighting
from ceilnav.measurement import fb_robot
from ceilnav.robot import RobotParams
from ceilnav.routemap import RouteMap, load_paper_map
from ceilnav.sim import KinematicSimulator


def _truth_in_first_frame(result, symbol):
    first = result.symbols[0]
    return compose_poses(invert_pose(result.truth_world[first]), result.truth_world[symbol])


# -- the area and its lanes ------------------------------------------------------------------
def test_the_lanes_leave_no_point_of_the_area_farther_than_half_a_spacing():
    area = Area(-1.0, 0.5, 3.3, 2.0)
    s = lane_spacing_m()
    lanes = lawnmower_lanes(area, s)
    xs = np.array([a[0] for a, _ in lanes])
    grid = np.linspace(area.x0_m, area.x1_m, 401)
    assert np.abs(grid[:, None] - xs[None, :]).min(axis=1).max() <= s / 2 + 1e-12
    for k, (a, b) in enumerate(lanes):  # along y, alternately up and down, over the whole side
        assert a[0] == b[0]
        assert {a[1], b[1]} == {area.y0_m, area.y1_m}
        assert (b[1] > a[1]) == (k % 2 == 0)


def test_the_lane_spacing_lets_every_card_be_whole_in_view():
    from ceilnav.openloop import card_radius_m

    width, _ = RobotParams().field_of_view_m
    s = lane_spacing_m(margin_m=0.0)
    # a card halfway between two lanes still fits in the view's width
    assert s / 2 + card_radius_m() == pytest.approx(width / 2)
    assert lane_spacing_m() < s


@pytest.mark.parametrize("bad, what", [
    ((0, 0, 0, 1), "x side"), ((0, 0, 1, -1), "y side"), ((0, 0, 60, 1), "x side"),
    ((0, 0, float("nan"), 1), "finite"),
])
def test_a_malformed_area_is_refused_saying_what_was_expected(bad, what):
    with pytest.raises(ValueError, match=what):
        Area(*bad)


def test_an_area_is_parsed_from_the_command_line_text():
    assert Area.parse("-1,0.5,2,3").as_tuple() == (-1.0, 0.5, 2.0, 3.0)
    with pytest.raises(ValueError, match="X0,Y0,X1,Y1"):
        Area.parse("1,2,3")


def test_the_recorders_odometry_follows_the_exact_robot():
    from ceilnav.kinematics import heading_wheel_rates, move_increments
    from ceilnav.mapping import Recorder

    start = np.array([0.5, -0.2, 0.3])
    sim = KinematicSimulator(None, pose_world=start)
    rec = Recorder(sim, lambda image: (), lambda obs: None, EkfParams(), 0.06)
    rec.start(start, np.zeros(3))
    for _ in range(20):  # frames without images are counted as they come
        rec.robot.step_frame(heading_wheel_rates(1.0, 0.3, sim.params))
    rec.robot.move(move_increments((0.1, -0.2), sim.params))
    rec.robot.step_frame((0.0, 0.0, 0.0))  # the move ended between frames: the next one has it
    assert np.allclose(rec.pose_odom[:2], sim.pose_world[:2], atol=1e-4)
    assert abs(math.remainder(rec.pose_odom[2] - sim.pose_world[2], 2 * math.pi)) < 1e-4
    assert rec.travelled_m == pytest.approx(sim.log.path_length_m(), rel=1e-3)


# -- the factor graph on a record written here -------------------------------------------------
def _record_of(cards, robot_path, ekf, odometry_sd=(0.002, 0.002, 0.002)):
    """A survey record of exact odometry and exact observations of every card in view."""
    kfs, obs, contacts = [], [], {}
    cov = np.diag(np.square(odometry_sd))
    for k, pose in enumerate(robot_path):
        rel = np.zeros(3) if k == 0 else compose_poses(invert_pose(robot_path[k - 1]), pose)
        kfs.append(KeyFrame(k, float(k), np.asarray(pose, float), rel,
                            np.zeros((3, 3)) if k == 0 else cov))
        for lm in cards:
            if math.hypot(lm.x_m - pose[0], lm.y_m - pose[1]) < 0.3:
                c = contacts.setdefault(lm.symbol, Contact(len(contacts), np.zeros(2), k, k,
                                                           symbol=lm.symbol,
                                                           identified_keyframe=k))
                obs.append(SurveySighting(k, c.index, fb_robot(pose, lm)))
    return SurveyRecord(tuple(kfs), tuple(obs), tuple(contacts.values()), RobotParams(), ekf)


def test_the_graph_recovers_exact_cards_in_the_first_cards_frame():
    cards = [Landmark("3", 1.0, 2.0, 0.4), Landmark("A", 3.0, 2.5, 2.0),
             Landmark("K", 2.2, 4.0, -1.0)]
    path = [np.array([1.0 + 0.1 * i, 2.0 + 0.02 * i, 0.3]) for i in range(21)]
    path += [np.array([3.0 - 0.04 * i, 2.5 + 0.075 * i, 0.3]) for i in range(1, 21)]
    est = estimate_map(_record_of(cards, path, EkfParams()))
    assert est.symbols == ("3", "A", "K")
    ref = invert_pose((1.0, 2.0, 0.4))
    for lm in cards:
        truth = compose_poses(ref, (lm.x_m, lm.y_m, lm.phi_rad))
        got = est.pose_of(lm.symbol)
        assert np.allclose(got[:2], truth[:2], atol=1e-6)
        assert abs(math.remainder(got[2] - truth[2], 2 * math.pi)) < 1e-6
    # the first card defines the frame; the cards reached through more odometry are less sure
    assert est.sd[0].max() < 1e-6
    assert est.sd[2, :2].max() > est.sd[1, :2].max() > 0


def test_the_graph_refuses_a_record_without_a_named_card():
    empty = SurveyRecord((), (), (), RobotParams(), EkfParams())
    with pytest.raises(ValueError, match="no card was identified"):
        estimate_map(empty)


# -- the paper's world -----------------------------------------------------------------------
@pytest.fixture(scope="module")
def paper_survey():
    world = load_paper_map()
    xy = np.array([[lm.x_m, lm.y_m] for lm in world.landmarks])
    return survey(world, Area.around(xy, 0.3), seed=3)


def test_the_paper_world_is_surveyed_within_2_cm_and_1_deg(paper_survey):
    r = paper_survey
    assert sorted(r.symbols) == sorted(load_paper_map().symbols)
    assert not r.missed() and not r.stopped and not r.legs_failed
    errors = r.errors()
    assert set(errors) == set(r.symbols)
    for s, (m, deg) in errors.items():
        assert m < 0.02, (s, m)
        assert deg < 1.0, (s, deg)
    # the first card named is the origin and the axes
    assert np.allclose(r.estimate.poses[0], 0.0, atol=1e-6)
    # the survey's own uncertainty is stated and finite for every card
    assert np.all(np.isfinite(r.estimate.sd)) and r.max_sd[0] > 0


def test_the_surveyed_map_file_holds_links_table_and_standard_deviations(paper_survey, tmp_path):
    r = paper_survey
    path = r.route_map.save(tmp_path / "surveyed.json")
    rm = RouteMap.load(path)
    data = json.loads(path.read_text())
    assert set(data["landmark_sd"]) == set(r.symbols)
    assert set(data["landmark_sd"][r.symbols[-1]]) == {"x_m", "y_m", "phi_deg"}
    assert data["survey"]["seed"] == 3 and data["survey"]["lanes"] == r.lanes
    assert data["survey"]["first_card"] == r.symbols[0]
    # links: driven between with both named, and accepted by the map's own leg checks
    assert r.links and set(r.links) <= {tuple(sorted(p)) for p in accepted_pairs(rm.landmarks)}
    driven = {tuple(sorted(e)) for e in data["survey"]["legs_driven"]}
    assert set(r.links) <= driven
    # the paper's four links are drivable legs, so the survey found them
    assert {("1", "2"), ("1", "6"), ("1", "9"), ("6", "7")} <= set(r.links)
    # the table was computed from the links: every card reaches every other
    for a in rm.symbols:
        for b in rm.symbols:
            if a != b:
                assert rm.path(a, b)[-1] == b


def test_a_mission_on_the_surveyed_map_through_the_true_world_reaches_its_target(paper_survey):
    from ceilnav.camera import CeilingCamera
    from ceilnav.mission import run_mission

    r = paper_survey
    truth = landmarks_in_card_frame(load_paper_map().landmarks, r.symbols[0])
    camera = CeilingCamera(truth, RobotParams())  # the true ceiling, in the map's frame
    res = run_mission(r.route_map, "2", "7", seed=5, camera=camera)
    assert res.reached, res.detail
    t7 = next(lm for lm in truth if lm.symbol == "7")
    assert math.hypot(res.final_pose_world[0] - t7.x_m, res.final_pose_world[1] - t7.y_m) < 0.005


# -- a world with a loop, and a robot whose wheels are not the size believed -----------------------
class _MiscalibratedWheels(KinematicSimulator):
    """The kinematic robot with true wheel radii 0.5 % off, in opposite senses on wheels 1, 3:
    the odometry (nominal radii) then drifts in heading while the robot translates.
    """

    SCALE = (1.005, 1.0, 0.995)

    def _begin_segment(self, segment):
        super()._begin_segment(dataclasses.replace(
            segment, total_steps=tuple(s * k for s, k in zip(segment.total_steps, self.SCALE,
                                                             strict=True))))


_LOOP_WORLD = [  # a 4 m x 2 m ring of cards around an empty middle
    Landmark("A", 0.0, 0.0, math.radians(10)), Landmark("B", 2.0, 0.0, math.radians(100)),
    Landmark("C", 4.0, 0.0, math.radians(200)), Landmark("D", 4.0, 2.0, math.radians(300)),
    Landmark("E", 2.0, 2.0, math.radians(45)), Landmark("F", 0.0, 2.0, math.radians(135)),
]


def test_a_loop_world_is_surveyed_whole_and_the_loop_closures_shrink_the_largest_error():
    r = survey(_LOOP_WORLD, Area(-0.4, -0.4, 4.4, 2.4), seed=1, simulator=_MiscalibratedWheels)
    assert sorted(r.symbols) == list("ABCDEF") and not r.missed()
    # the ring is closed by its legs: every card is linked to two neighbours of the ring
    ring = {("A", "B"), ("B", "C"), ("C", "D"), ("D", "E"), ("E", "F"), ("A", "F")}
    assert ring <= set(r.links)
    assert r.estimate.loop_closures > 0
    with_closures = max(m for m, _ in r.errors().values())
    without = estimate_map(r.record, loop_closures=False)
    assert without.loop_closures == 0
    from ceilnav.mapping import card_errors

    without_max = max(m for m, _ in card_errors(without, r.truth_world).values())
    assert with_closures < without_max
    # and the drift is real: without the closures some card is off by several centimetres
    assert without_max > 0.03


def test_groups_of_cards_no_leg_joins_are_each_linked_and_joined_by_odometry():
    # 7 m between B and C: a leg the map check warns about (it misses its card about 0.7 %
    # of the time in its worst direction), so the survey does not drive it
    world = [Landmark("A", 0.0, 0.0, 0.3), Landmark("B", 2.0, 0.0, 1.0),
             Landmark("C", 9.0, 0.1, 2.0), Landmark("D", 11.0, 0.0, -1.0)]
    r = survey(world, Area(-0.3, -0.3, 11.3, 0.4), seed=2)
    assert sorted(r.symbols) == list("ABCD")
    assert set(r.links) == {("A", "B"), ("C", "D")} and not r.legs_failed
    # one map frame for both groups: the odometry between them is in the graph
    assert max(m for m, _ in r.errors().values()) < 0.02
    assert r.route_map.path("A", "B") == ["A", "B"]


# -- errors a user can make --------------------------------------------------------------------
def test_an_area_without_cards_is_refused_after_its_coverage():
    with pytest.raises(ValueError, match="no card was found in the area"):
        survey(load_paper_map(), Area(10.0, 10.0, 10.5, 10.3))


def test_a_start_outside_the_area_is_refused_before_anything_moves():
    with pytest.raises(ValueError, match="outside the area"):
        survey(load_paper_map(), Area(0, 0, 1, 1), start_pose_world=(2.0, 0.5, 0.0))


def test_an_area_too_large_for_the_travel_budget_is_refused_before_anything_moves():
    with pytest.raises(ValueError, match="travel budget"):
        survey(load_paper_map(), Area(0, 0, 40, 40))
    with pytest.raises(ValueError, match="travel budget"):
        survey(load_paper_map(), Area(0, 0, 4, 4), survey_params=SurveyParams(max_travel_m=10))


def test_survey_params_are_checked():
    with pytest.raises(ValueError, match="max_travel_m"):
        SurveyParams(max_travel_m=-1.0)
    with pytest.raises(ValueError, match="guidance"):
        SurveyParams(guidance="fast")


def test_the_cli_writes_the_map_and_prints_the_errors(tmp_path, capsys):
    out = tmp_path / "m"
    code = main(["survey", "--world", "corridor", "--area=-0.3,-0.3,2.3,0.3", "--out", str(out),
                 "--seed", "2", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "2 cards found" in text and "largest sd" in text and "error per card" in text
    rm = RouteMap.load(tmp_path / "m.json")
    assert set(rm.symbols) == {"A", "B"} and rm.links == (("A", "B"),)


@pytest.mark.parametrize("argv, message", [
    (["--area", "1,2,3"], "X0,Y0,X1,Y1"),
    (["--area", "0,0,0,1"], "x side"),
    (["--world", "nowhere.json"], "nowhere.json"),
    (["--out", "/nonexistent-folder/m.json"], "does not exist"),
])
def test_bad_cli_input_is_one_line_and_exit_2_before_the_survey(argv, message, capsys,
                                                                 tmp_path):
    full = ["survey", "--out", str(tmp_path / "m.json"), *argv]
    assert main(full) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not (tmp_path / "m.json").exists()
