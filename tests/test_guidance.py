"""Tests of the guidance state machine (ceilnav.guidance) with the camera in the loop.

The route map here is a small stand-in object (landmarks + next_hop); the
camera, vision and simulator are the package's. The classifier is a plain
nearest-neighbour over the design's feature points of a few symbols, so these
tests exercise the state machine independently of the recognition module.
"""

import math

import numpy as np
import pytest

from ceilnav.camera import CeilingCamera
from ceilnav.estimation import DeadReckoning
from ceilnav.features import feature_points
from ceilnav.guidance import (
    Guidance,
    GuidanceParams,
    State,
    fb_norms,
    observation_alpha,
    observation_centre,
)
from ceilnav.kinematics import heading_wheel_rates
from ceilnav.landmarks import DEFAULT_DESIGN, Landmark
from ceilnav.robot import RobotParams
from ceilnav.sim import KinematicSimulator

PARAMS = RobotParams()
SYMS = "12679"


class FakeMap:
    """Landmarks by symbol and a next-hop table {(current, target): next}."""

    def __init__(self, landmarks, table):
        self.landmarks = {lm.symbol: lm for lm in landmarks}
        self.table = dict(table)

    def next_hop(self, current, target):
        if (current, target) not in self.table:
            raise KeyError(f"no route from {current!r} to {target!r}")
        nxt = self.table[(current, target)]
        a, b = self.landmarks[current], self.landmarks[nxt]
        return nxt, math.atan2(b.y_m - a.y_m, b.x_m - a.x_m)


class Match:
    def __init__(self, symbol, distance):
        self.symbol, self.distance = symbol, distance


@pytest.fixture(scope="module")
def classify():
    templates = {s: DEFAULT_DESIGN.feature_points(s) for s in SYMS}

    def nn(obs):
        fp = np.asarray(feature_points(obs))
        dist = {s: float(np.abs(t - fp).sum()) for s, t in templates.items()}
        best = min(dist, key=dist.get)
        return Match(best, dist[best])

    return nn


class NoTruthRobot:
    """Wraps a simulator and refuses any access to the ground truth."""

    def __init__(self, sim):
        self._sim = sim
        self.params = sim.params

    @property
    def time_s(self):
        return self._sim.time_s

    @property
    def pose_world(self):
        raise AssertionError("guidance must not read the true pose")

    def step_frame(self, rates):
        return self._sim.step_frame(rates)

    def move(self, delta, profile=None, capture=True):
        return self._sim.move(delta, profile, capture=capture)


def lm(symbol, x, y, phi_deg):
    return Landmark(symbol, x, y, math.radians(phi_deg))


def two_card_map():
    a, b = lm("2", 0.0, 0.0, 335.0), lm("1", 0.78, -0.15, 207.0)
    return FakeMap([a, b], {("2", "1"): "1"})


def run(route_map, scene, start, target, classify, theta0=0.7, gp=None, observe=None,
        estimator=None):
    sim = KinematicSimulator(CeilingCamera(scene, PARAMS), PARAMS,
                             pose_world=(start.x_m, start.y_m, theta0))
    g = Guidance(route_map, NoTruthRobot(sim), gp, observe=observe, classify=classify,
                 estimator=estimator)
    return g.run(target), sim


def test_params_validation():
    with pytest.raises(ValueError, match="centre_tolerance_m"):
        GuidanceParams(centre_tolerance_m=0.0)
    with pytest.raises(ValueError, match="servo_max_iterations"):
        GuidanceParams(servo_max_iterations=2.5)
    with pytest.raises(ValueError, match="exceeds"):
        GuidanceParams(speed_m_s=1.0).speed_for(PARAMS)
    assert GuidanceParams().speed_for(PARAMS) == pytest.approx(0.1024, abs=1e-4)


def test_observation_norms():
    class Obs:
        F = np.array([0.03, -0.01])
        B = np.array([-0.01, 0.02])

    assert np.allclose(observation_centre(Obs), [0.01, 0.005])
    assert observation_alpha(Obs) == pytest.approx(math.atan2(0.03, -0.04))
    n1, d = fb_norms(Obs)
    assert n1 == pytest.approx(0.04) and d == pytest.approx(0.07)


def test_two_card_mission_centres_within_tolerance(classify):
    rm = two_card_map()
    res, sim = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", classify)
    assert res.reached and res.reason == "reached"
    assert res.visited == ("2", "1")
    x, y, th = sim.pose_world
    target = rm.landmarks["1"]
    assert math.hypot(x - target.x_m, y - target.y_m) < 0.003
    assert abs(math.degrees(res.theta_est_rad - th)) < 1.0
    kinds = [e.kind for e in res.events]
    for k in ("start", "leaves", "moves", "arrives", "final"):
        assert k in kinds
    assert kinds.index("start") < kinds.index("moves") < kinds.index("arrives") < kinds.index(
        "final")
    names = [s.event.name for s in res.snapshots]
    assert len(names) == 5
    assert set(names) == {"start at 2", "leaves 2", "moves 2->1", "arrives 1", "final at 1"}
    for s in res.snapshots:
        assert s.frame.shape == (480, 800, 3) and s.frame.dtype == np.uint8
    log = res.log
    n = len(log)
    assert n > 20
    for arr in (log.t_s, log.state, log.n_observations, log.complete):
        assert arr.shape == (n,)
    assert log.F_robot.shape == (n, 2) and log.wheel_rates_rad_s.shape == (n, 3)
    assert np.all(np.diff(log.frame_index) == 1)  # every frame logged, once
    assert np.all(np.diff(log.t_s) > 0)
    assert set(np.unique(log.state)) >= {State.MOVE, State.ARRIVE}
    # while moving, the wheels turn at eq. (10) rates, at most f_max
    moving = log.state == State.MOVE
    assert np.all(np.abs(log.wheel_rates_rad_s[moving]) <= PARAMS.max_wheel_rate_rad_s + 1e-9)


def test_startup_without_landmark(classify):
    rm = two_card_map()
    far = lm("2", 5.0, 5.0, 0.0)  # robot starts under a position with no card above
    res, sim = run(rm, list(rm.landmarks.values()), far, "1", classify)
    assert not res.reached and res.reason == "no_landmark_at_startup"
    assert res.visited == ()
    assert sim.time_s < 1.0
    assert math.isnan(res.theta_est_rad)


def test_missing_card_is_lost_within_budget(classify):
    rm = two_card_map()
    scene = [rm.landmarks["2"]]  # card "1" is on the map but not on the ceiling
    gp = GuidanceParams()
    res, sim = run(rm, scene, rm.landmarks["2"], "1", classify, gp=gp)
    assert res.reason == "lost" and not res.reached
    leg = math.hypot(0.78, -0.15)
    budget = gp.travel_budget_factor * leg + gp.travel_budget_margin_m
    assert res.travelled_m == pytest.approx(budget, abs=0.03)
    assert sim.time_s < budget / gp.speed_for(PARAMS) + 2.0
    assert res.events[-1].kind == "stop"


def test_swapped_card_stops_with_reason(classify):
    rm = two_card_map()
    b = rm.landmarks["1"]
    scene = [rm.landmarks["2"], lm("9", b.x_m, b.y_m, math.degrees(b.phi_rad))]
    rm.landmarks["9"] = lm("9", 3.0, 3.0, 117.0)  # "9" is on the map, far away
    res, _ = run(rm, scene, rm.landmarks["2"], "1", classify)
    assert not res.reached and res.reason == "unexpected_landmark"
    assert "'9'" in res.detail and "'1'" in res.detail
    assert res.visited == ("2",)


def test_unknown_card_stops_with_reason(classify):
    rm = two_card_map()
    b = rm.landmarks["1"]
    scene = [rm.landmarks["2"], lm("7", b.x_m, b.y_m, math.degrees(b.phi_rad))]
    res, _ = run(rm, scene, rm.landmarks["2"], "1", classify)
    assert res.reason == "unknown_landmark" and "'7'" in res.detail


def test_rejected_card_stops_with_reason(classify):
    rm = two_card_map()

    def reject_all_but_start(obs, _calls=[]):  # noqa: B006 - counts calls
        _calls.append(1)
        return classify(obs) if len(_calls) == 1 else None

    res, _ = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", reject_all_but_start)
    assert res.reason == "unrecognised_landmark" and res.visited == ("2",)
    assert "in 5 of 5 frames" in res.detail and "'1' was expected" in res.detail
    # every retry is a new frame, logged in RECOGNISE, the robot standing still
    assert np.sum(res.log.state == State.RECOGNISE) >= 4


@pytest.mark.parametrize("rejections, limit, reached", [(2, 5, True), (2, 2, False)])
def test_recognition_retries_on_new_frames_before_giving_up(classify, rejections, limit,
                                                            reached):
    rm = two_card_map()
    calls = []

    def flaky(obs):  # the start card is named; the next one rejected `rejections` times
        calls.append(1)
        if 1 < len(calls) <= 1 + rejections:
            return None
        return classify(obs)

    gp = GuidanceParams(recognise_max_frames=limit)
    res, sim = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", flaky, gp=gp)
    assert res.reached is reached
    if reached:
        assert res.visited == ("2", "1") and len(calls) == 2 + rejections
        end = rm.landmarks["1"]
        assert math.hypot(sim.pose_world[0] - end.x_m, sim.pose_world[1] - end.y_m) < 0.003
    else:
        assert res.reason == "unrecognised_landmark" and "2 of 2 frames" in res.detail
    with pytest.raises(ValueError, match="recognise_max_frames"):
        GuidanceParams(recognise_max_frames=0)


def test_relocalises_on_a_known_card_on_the_way(classify):
    # the table sends 2 -> 6 directly, but card 1 lies on that line: guidance must
    # recognise 1, adopt it (dead reckoning agrees) and re-plan 1 -> 6
    a, mid, c = lm("2", 0.0, 0.0, 335.0), lm("1", 0.75, 0.0, 207.0), lm("6", 1.5, 0.0, 272.0)
    rm = FakeMap([a, mid, c], {("2", "6"): "6", ("1", "6"): "6"})
    res, sim = run(rm, [a, mid, c], a, "6", classify, theta0=-2.0)
    assert res.reached and res.visited == ("2", "1", "6")
    assert any(e.kind == "relocalised" for e in res.events)
    x, y, _ = sim.pose_world
    assert math.hypot(x - 1.5, y) < 0.003


def test_no_route_and_unknown_target(classify):
    rm = two_card_map()
    rm.landmarks["6"] = lm("6", 3.0, 0.0, 0.0)
    res, _ = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "6", classify)
    assert res.reason == "no_route" and res.visited == ("2",)
    sim = KinematicSimulator(CeilingCamera([], PARAMS), PARAMS)
    with pytest.raises(KeyError, match="'Z'"):
        Guidance(rm, sim, classify=classify).run("Z")


def test_servo_gives_up_after_its_iteration_limit(classify):
    from ceilnav.vision import observe

    class Biased:  # vision with half the true scale: each relative move covers only half
        def __init__(self, o):
            self.F, self.B, self.complete, self.sums = 0.5 * o.F, 0.5 * o.B, o.complete, o.sums

    rm = two_card_map()
    gp = GuidanceParams(servo_max_iterations=3)
    res, _ = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", classify, gp=gp,
                 observe=lambda im: [Biased(o) for o in observe(im, PARAMS)])
    assert res.reason == "servo_failed" and "3 relative moves" in res.detail
    assert "mm away" in res.detail and "whole in" in res.detail


def test_servo_failed_says_when_the_card_is_never_whole(classify):
    from ceilnav.vision import observe

    class Cut:  # vision that never finds the card complete (e.g. a card touching another)
        def __init__(self, o):
            self.F, self.B, self.complete, self.sums = o.F, o.B, False, o.sums

    rm = two_card_map()
    gp = GuidanceParams(servo_max_iterations=2)
    res, _ = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", classify, gp=gp,
                 observe=lambda im: [Cut(o) for o in observe(im, PARAMS)])
    assert res.reason == "servo_failed" and "never seen whole" in res.detail


def test_startup_servos_to_an_off_centre_card(classify):
    rm = two_card_map()
    a = rm.landmarks["2"]
    off = lm("2", a.x_m + 0.3, a.y_m - 0.12, 0.0)  # the card is near the image border
    res, sim = run(rm, list(rm.landmarks.values()), off, "1", classify, theta0=-1.2)
    assert res.reached and res.visited == ("2", "1")
    first_servo = res.log.state[: np.argmax(res.log.state == State.MOVE)]
    assert State.ARRIVE in set(first_servo.tolist())  # a relative move before the first leg
    x, y, _ = sim.pose_world
    assert math.hypot(x - 0.78, y + 0.15) < 0.003


@pytest.mark.parametrize("profile_kw", [{"accel_m_s2": 0.2}, {"speed_m_s": 0.05}])
def test_relative_move_profiles(classify, profile_kw):
    from ceilnav.motors import MotionProfile

    rm = two_card_map()
    gp = GuidanceParams(profile=MotionProfile(**profile_kw), speed_m_s=0.08)
    res, sim = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", classify, gp=gp)
    assert res.reached
    x, y, _ = sim.pose_world
    assert math.hypot(x - 0.78, y + 0.15) < 0.003
    moving = res.log.state == State.MOVE
    speed = PARAMS.wheel_radius_m * np.abs(res.log.wheel_rates_rad_s[moving]).max(axis=1)
    assert np.all(speed <= 0.08 + 1e-9)  # eq. (10) at the requested V


def test_every_stop_reason_is_in_the_state_table():
    import inspect
    import re

    from ceilnav import guidance

    raised = set(re.findall(r'_Stop\(\s*"([a-z_]+)"', inspect.getsource(guidance.machine)))
    listed = {r for reasons in guidance.STOP_REASONS.values() for r in reasons}
    assert raised and raised <= listed, raised - listed
    assert set(guidance.STOP_REASONS) == {s.name for s in guidance.State}


class RecordingEstimator(DeadReckoning):
    """Dead reckoning that records what guidance asks of it."""

    def __init__(self, params):
        super().__init__(params)
        self.frames, self.corrections = [], []

    def predict(self, frame):
        self.frames.append(int(frame.index))
        return super().predict(frame)

    def correct(self, observation, landmark):
        self.corrections.append(landmark.symbol)
        return super().correct(observation, landmark)


def test_guidance_asks_the_estimator_and_logs_it(classify):
    rm = two_card_map()
    est = RecordingEstimator(PARAMS)
    res, sim = run(rm, list(rm.landmarks.values()), rm.landmarks["2"], "1", classify,
                   estimator=est)
    assert res.reached
    assert est.corrections == ["2", "1"]  # every recognised landmark
    assert est.frames == sorted(set(est.frames))  # every frame once, in order
    assert set(res.log.frame_index) <= set(est.frames)
    log = res.log
    assert log.pose_est_world.shape == (len(log), 3)
    assert log.covariance_est.shape == (len(log), 3, 3) and np.isnan(log.covariance_est).all()
    # the final estimate is the pose the last landmark gives: within the servo tolerance
    assert math.hypot(*(res.pose_est_world[:2] - sim.pose_world[:2])) < 0.003
    # eq. (10) from the estimate on every frame: the rates follow its heading
    moving = np.flatnonzero(log.state == State.MOVE)
    nxt, theta_g = rm.next_hop("2", "1")
    for i in moving[1:-1]:
        expected = heading_wheel_rates(theta_g, log.pose_est_world[i, 2], PARAMS)
        assert np.allclose(log.wheel_rates_rad_s[i], expected, atol=1e-12)
    with pytest.raises(ValueError, match="PoseEstimator"):
        Guidance(rm, NoTruthRobot(sim), classify=classify, estimator=object())


class SkewedMap(FakeMap):
    """The route map's direction theta_g is 10 deg off; the card positions are right."""

    def next_hop(self, current, target):
        nxt, theta_g = super().next_hop(current, target)
        return nxt, theta_g + math.radians(10.0)


def test_steer_to_card_arrives_where_the_open_loop_heading_misses(classify):
    from ceilnav.estimation import EkfEstimator

    a, b = lm("2", 0.0, 0.0, 335.0), lm("1", 1.2, 0.2, 207.0)
    rm = SkewedMap([a, b], {("2", "1"): "1"})
    scene = [a, b]
    paper, _ = run(rm, scene, a, "1", classify)
    assert not paper.reached and paper.reason == "lost"
    ekf = EkfEstimator(PARAMS)
    aided, sim = run(rm, scene, a, "1", classify, gp=GuidanceParams(steer_to_card=True),
                     estimator=ekf)
    assert aided.reached and aided.visited == ("2", "1")
    assert float(np.hypot(*(sim.pose_world[:2] - [b.x_m, b.y_m]))) < 0.005
    assert any(u.symbol == "1" and u.accepted for u in ekf.updates)
    with pytest.raises(ValueError, match="steer_to_card"):
        GuidanceParams(steer_to_card=1)


@pytest.mark.parametrize("name,bad", [("max_legs", 1001), ("servo_max_iterations", 101),
                                      ("recognise_max_frames", 10 ** 9), ("max_snapshots", -1),
                                      ("max_snapshots", 1001), ("max_snapshots", 2.0),
                                      ("max_legs", "5")])
def test_counts_are_bounded(name, bad):
    with pytest.raises(ValueError, match=name):
        GuidanceParams(**{name: bad})


def test_snapshots_are_bounded_by_max_snapshots():
    from ceilnav.mission import run_mission
    from ceilnav.routemap import RouteMap, paper_map_path

    rm = RouteMap.load(paper_map_path())
    full = run_mission(rm, "2", "7", seed=0)
    n = len(full.snapshots)
    assert n > 4
    capped = run_mission(rm, "2", "7", seed=0, guidance=GuidanceParams(max_snapshots=4))
    assert capped.reached and len(capped.snapshots) == 4
    # the first events keep their frames; the later ones are still logged
    assert [s.event for s in capped.snapshots] == [s.event for s in full.snapshots[:4]]
    assert len(capped.guidance.events) == len(full.guidance.events)
    none = run_mission(rm, "2", "7", seed=0, guidance=GuidanceParams(max_snapshots=0))
    assert none.reached and none.snapshots == ()


def test_servo_slows_down_where_full_speed_moves_keep_slipping():
    import functools

    from ceilnav.mission import run_mission
    from ceilnav.routemap import RouteMap, paper_map_path
    from ceilnav.sim.physics import Floor, PhysicsSimulator

    rm = RouteMap.load(paper_map_path())
    # mu 0.03, under a third of the wet floor's: with creep, the released traction clamp and
    # the servo drive (which lets its lag grow at the move's abrupt start), full-speed moves
    # on mu 0.05 now land; on this one they keep slipping
    wet = functools.partial(PhysicsSimulator, floor=Floor.uniform(0.03, 0.003))
    paper = run_mission(rm, "2", "1", seed=0, simulator=wet,
                        guidance=GuidanceParams(servo_slowdown_max=0))
    assert paper.reason == "servo_failed" and "mm away after 8 relative moves" in paper.detail
    slowed = run_mission(rm, "2", "1", seed=0, simulator=wet)
    assert slowed.reached and slowed.final_position_error_m < 2e-3
    # on the exact simulator the first two moves land: the paper's mission is unchanged
    a = run_mission(rm, "2", "7", seed=0)
    b = run_mission(rm, "2", "7", seed=0, guidance=GuidanceParams(servo_slowdown_max=0))
    assert a.time_s == b.time_s and np.array_equal(a.truth_pose_world, b.truth_pose_world)
    with pytest.raises(ValueError, match="servo_slowdown_max"):
        GuidanceParams(servo_slowdown_max=11)


def test_centre_under_card_moves_by_eq12_until_centred_and_counts_what_it_saw():
    """The shared ARRIVE loop on a card the test moves: the wheel increments of eq. (12)
    towards the centre, the tolerance, the lost card and the exhausted moves."""
    from types import SimpleNamespace

    from ceilnav.guidance import centre_under_card, retry_profile
    from ceilnav.kinematics import move_increments

    p, gp = RobotParams(), GuidanceParams()
    tol = gp.centre_tolerance_m

    def card(centre, complete=True):  # a card centred at ``centre`` (F and B 0.1 m apart)
        c = np.asarray(centre, dtype=float)
        return SimpleNamespace(F=c + [0.05, 0.0], B=c - [0.05, 0.0], complete=complete)

    # each move lands a third short of the centre: three moves reach the tolerance
    where, moves = [np.array([0.3, -0.2])], []

    def move(inc, k, obs, centre):
        assert np.allclose(inc, move_increments(centre, p))
        moves.append(k)
        where[0] = where[0] - centre * (1 - 1 / 3)

    done = centre_under_card(lambda k: card(where[0]), move, gp, p)
    assert done.observation is not None and not done.lost
    assert np.hypot(*done.centre_robot) <= tol < np.hypot(*(3 * done.centre_robot))
    assert moves == list(range(len(moves))) and done.seen == len(moves) + 1 == done.whole
    # a card that is never complete is never centred: every move is made, all counted
    moves.clear()
    done = centre_under_card(lambda k: card((0.0, 0.0), complete=False),
                             lambda inc, k, o, c: moves.append(k), gp, p)
    assert done.observation is None and not done.lost
    assert done.seen == gp.servo_max_iterations + 1 == len(moves) and done.whole == 0
    # out of view after the first move
    done = centre_under_card(lambda k: card((0.2, 0.0)) if k == 0 else None,
                             lambda inc, k, o, c: None, gp, p)
    assert done.lost and done.seen == 1 and np.allclose(done.centre_robot, (0.2, 0.0))
    # the later moves slow down, by halves, to the slowdown limit
    speeds = [retry_profile(gp, p, k).speed_m_s for k in range(2, 2 + gp.servo_slowdown_max + 2)]
    v = gp.speed_for(p)
    assert speeds[:gp.servo_slowdown_max] == [v / 2 ** n
                                             for n in range(1, gp.servo_slowdown_max + 1)]
    assert speeds[-1] == speeds[-2]
    assert retry_profile(gp, p, 0) == retry_profile(gp, p, 1) == gp.move_profile(p)
