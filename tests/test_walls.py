"""Walls and obstacles: the world file's keys, the physics sandbox's contacts, the kinematic stop.

A robot driven into a wall stops at it (pymunk's contact solver) and its wheels slip; driven
obliquely it slides along; its bumper says so. The kinematic simulator stops geometrically
where the footprint first touches. Old map files load unchanged, malformed walls are refused
naming the file, line and entry, and the shipped worlds fit their cards.
"""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest

from ceilnav.kinematics import heading_wheel_rates, move_increments
from ceilnav.mission import run_mission
from ceilnav.robot import RobotParams
from ceilnav.routemap import (
    SHIPPED_MAPS,
    SHIPPED_WORLDS,
    MapError,
    RouteMap,
    shipped_map_path,
    shipped_world_path,
)
from ceilnav.sim import KinematicSimulator
from ceilnav.sim.floor import SURFACES, FloorZone
from ceilnav.sim.physics import DriveParams, PhysicsSimulator
from ceilnav.sim.walls import (
    MAX_WALL_VERTICES,
    MAX_WALLS,
    Bumper,
    Footprint,
    Obstacle,
    Wall,
    Walls,
    walls_from_map,
)

W = RobotParams().body_radius_m          # the footprint: the paper's platform, radius W
V = RobotParams().max_linear_speed_m_s
WALL_X = 0.5                             # a long wall along x = 0.5 m
WALL = Walls(walls=(Wall(((WALL_X, -3.0), (WALL_X, 3.0))),))
CONTACT_X = WALL_X - W                   # where the robot's centre is when its rim touches


def _drive(sim, theta_g_rad, frames):
    """Hold the wheel rates of eq. (10) for world direction theta_g (heading 0 assumed)."""
    rates = heading_wheel_rates(theta_g_rad, 0.0)
    return [sim.step_frame(rates) for _ in range(frames)]


def _bumps(frames):
    return np.array([f.readings["bump"] for f in frames])


# -- the physics sandbox -------------------------------------------------------------------
def test_a_robot_driven_into_a_wall_stops_at_it_and_its_wheels_slip():
    sim = PhysicsSimulator(None, walls=WALL, bumper=Bumper())
    free = PhysicsSimulator(None)
    frames = _drive(sim, 0.0, 70)        # 10 s at V: 1 m asked for, the wall at 0.27 m
    _drive(free, 0.0, 70)
    log = sim.log
    x = log.pose_world[:, 0]
    assert np.all(np.isfinite(log.pose_world))
    # never through: at most pymunk's allowed overlap past the contact, and it got there
    assert x.max() <= CONTACT_X + 1e-3
    assert x[-1] == pytest.approx(CONTACT_X, abs=1e-3)
    assert WALL.clearance_m(sim.pose_world[:2]) == pytest.approx(W, abs=1e-3)
    # from contact on, the wheels are driven (the commands go on) but the body is held:
    # the rims slip by about what they were asked to roll towards the wall
    at = int(np.argmax(x > CONTACT_X - 2e-3))
    rows = sim.physics_log
    rim_slip = rows.slip_m[-1].sum() - rows.slip_m[at].sum()
    t_held = log.time_s[-1] - log.time_s[at]
    assert t_held > 5.0
    assert rim_slip > 0.5 * V * t_held
    assert free.slip_m.sum() < 0.05 * rim_slip          # the same drive without a wall
    # the motors keep up (slipping wheels need little torque): no step lost to the wall
    np.testing.assert_array_equal(sim.lost_steps, free.lost_steps)
    # the bumper: pressed first in the frame that brought the rim to the wall, in front
    # (sector 0, +x_r, the heading's side), then every frame it is held there; never behind
    bumps = _bumps(frames)
    first = int(np.argmax(bumps.any(axis=1)))
    frame_x = log.pose_world[log.is_frame, 0]
    assert frame_x[first - 1] < CONTACT_X - 1e-3 <= frame_x[first] + 1e-3
    assert bumps[first:].any(axis=1).all() and bumps[first:first + 5, 0].all()
    assert not bumps[:, 2].any()


def test_weak_motors_against_a_wall_lose_steps_and_nothing_blows_up():
    weak = DriveParams.synchronous(holding_torque_n_m=0.01)
    sim = PhysicsSimulator(None, walls=WALL, drive=weak)
    free = PhysicsSimulator(None, drive=weak)
    _drive(sim, 0.0, 70)
    _drive(free, 0.0, 70)
    assert np.abs(free.lost_steps).sum() > 0          # these motors lose steps when starting
    assert np.all(np.isfinite(sim.log.pose_world)) and np.all(np.isfinite(sim.slip_m))
    assert np.all(sim.lost_steps % 4 == 0)            # whole electrical periods, counted
    assert np.all(sim.physics_log.lost_steps[-1] == sim.lost_steps)
    assert sim.log.pose_world[:, 0].max() <= CONTACT_X + 1e-3
    speed = np.hypot(*np.diff(sim.log.pose_world[:, :2], axis=0).T) / np.diff(sim.log.time_s)
    assert speed.max() < 2 * V


def test_a_robot_driven_obliquely_into_a_wall_slides_along_it():
    sim = PhysicsSimulator(None, walls=WALL, bumper=Bumper())
    frames = _drive(sim, math.radians(45.0), 70)
    log = sim.log
    x, y = log.pose_world[:, 0], log.pose_world[:, 1]
    assert x.max() <= CONTACT_X + 1e-3
    at = int(np.argmax(x > CONTACT_X - 2e-3))
    assert log.time_s[-1] - log.time_s[at] > 4.0
    # after the contact it stays at the wall and moves along it, as the kinematic one does not
    assert np.all(np.abs(x[at:] - CONTACT_X) < 2e-3)
    assert y[-1] - y[at] > 0.05
    assert _bumps(frames)[-10:, 0].all()
    kin = KinematicSimulator(None, walls=WALL)
    _drive(kin, math.radians(45.0), 70)
    k_at = int(np.argmax(kin.log.pose_world[:, 0] > CONTACT_X - 1e-6))
    assert kin.log.pose_world[-1, 1] == pytest.approx(kin.log.pose_world[k_at, 1], abs=1e-9)


def test_the_contact_and_the_slide_converge_in_the_step_size():
    # the oblique run at the default substep and at twice the rate: the same wall position,
    # the same slide along it to within a centimetre and a few degrees
    ends = []
    for hz in (508.0, 1016.0):
        sim = PhysicsSimulator(None, walls=WALL, substep_hz=hz)
        _drive(sim, math.radians(45.0), 70)
        ends.append(sim.pose_world)
    assert ends[1][0] == pytest.approx(ends[0][0], abs=2e-4)
    assert ends[1][1] == pytest.approx(ends[0][1], abs=0.01)
    assert ends[1][2] == pytest.approx(ends[0][2], abs=math.radians(3.0))


def test_walls_far_away_change_nothing():
    far = Walls(walls=(Wall(((20.0, -3.0), (20.0, 3.0))),),
                obstacles=(Obstacle(((-20.0, 0.0), (-19.0, 0.0), (-19.0, 1.0))),))
    runs = []
    for walls in (None, far):
        sim = PhysicsSimulator(None, walls=walls)
        _drive(sim, 1.0, 30)
        runs.append(sim.log.pose_world)
    np.testing.assert_allclose(runs[1], runs[0], atol=1e-9)


def test_a_bumper_without_walls_reads_false_and_without_a_bumper_there_is_no_reading():
    for cls in (PhysicsSimulator, KinematicSimulator):
        frame = cls(None, bumper=Bumper(sectors=3)).step_frame([1.0, 1.0, 1.0])
        assert frame.readings["bump"].shape == (3,) and not frame.readings["bump"].any()
        frame = cls(None, walls=WALL).step_frame([1.0, 1.0, 1.0])
        assert "bump" not in frame.readings


@pytest.mark.parametrize("cls", [PhysicsSimulator, KinematicSimulator])
def test_a_start_inside_a_wall_or_an_obstacle_is_refused(cls):
    with pytest.raises(ValueError, match=r"0\.100 m from the nearest wall.*radius 0\.227 m"):
        cls(None, pose_world=(WALL_X - 0.1, 0.0, 0.0), walls=WALL)
    block = Walls(obstacles=(Obstacle(((-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0))),))
    with pytest.raises(ValueError, match="inside an obstacle"):
        cls(None, walls=block)
    with pytest.raises(ValueError, match="walls must be a Walls or None"):
        cls(None, walls=[((0, 0), (1, 0))])
    cls(None, pose_world=(0.0, 0.0, 0.0), walls=WALL, footprint=Footprint(radius_m=0.49))
    with pytest.raises(ValueError, match="radius 0.510 m"):
        cls(None, walls=WALL, footprint=Footprint(radius_m=0.51))


# -- the kinematic simulator ---------------------------------------------------------------
def test_the_kinematic_simulator_stops_where_the_footprint_touches():
    sim = KinematicSimulator(None, walls=WALL, bumper=Bumper())
    frames = _drive(sim, 0.0, 40)
    x = sim.log.pose_world[:, 0]
    assert x.max() <= CONTACT_X + 1e-9
    assert x[-1] == pytest.approx(CONTACT_X, abs=1e-6)
    assert sim.commanded_steps[1] > 0                  # the drive went on
    bumps = _bumps(frames)
    first = int(np.argmax(bumps.any(axis=1)))
    assert first > 0 and not bumps[:first].any() and bumps[first:, 0].all()
    # held there: the wall blocks pushing, but backing off, sliding along and turning are free
    held = sim.pose_world.copy()
    _drive(sim, math.radians(10.0), 5)
    np.testing.assert_allclose(sim.pose_world, held, atol=1e-9)
    _drive(sim, math.radians(90.0), 7)
    assert sim.pose_world[1] - held[1] == pytest.approx(V, rel=0.02)
    sim.step_frame([1.0, 1.0, 1.0])
    assert sim.pose_world[2] != pytest.approx(held[2], abs=1e-3)
    _drive(sim, math.radians(180.0), 7)
    assert sim.pose_world[0] < CONTACT_X - 0.05


def test_a_long_move_stops_at_a_thin_wall_and_never_passes_it():
    thin = Walls(walls=(Wall(((1.0, -3.0), (1.0, 3.0))),))       # 0 thickness: a line
    sim = KinematicSimulator(None, walls=thin, bumper=Bumper(sectors=1))
    frames = sim.move(move_increments([3.0, 0.4]))                  # through the line if free
    assert sim.pose_world[0] == pytest.approx(1.0 - W, abs=1e-6)
    assert sim.log.pose_world[:, 0].max() <= 1.0 - W + 1e-9
    assert sum(bool(f.readings["bump"][0]) for f in frames) == 1   # one stop, one press
    # against a corner: the disc stops at the wall's end point
    corner = Walls(walls=(Wall(((1.0, 0.1), (1.0, 3.0))),))
    sim = KinematicSimulator(None, walls=corner)
    sim.move(move_increments([3.0, 0.0]))
    assert corner.clearance_m(sim.pose_world[:2]) == pytest.approx(W, abs=1e-6)
    x, y = sim.pose_world[:2]                     # the rim on the end point (1, 0.1)
    assert 0.0 < 0.1 - y < W and x == pytest.approx(1.0 - math.sqrt(W**2 - (0.1 - y)**2),
                                                    abs=1e-6)


def test_free_travel_is_the_contact_distance_of_a_disc():
    walls = Walls(walls=(Wall(((2.0, -1.0), (2.0, 1.0)), thickness_m=0.2),))
    for angle in (0.0, 0.3, -0.5):
        c, s = math.cos(angle), math.sin(angle)

        def point_at(s_m, c=c, s=s):
            return (s_m * c, s_m * s)

        expected = (2.0 - 0.1 - 0.3) / c                          # face at 1.9, radius 0.3
        assert walls.free_travel_m(point_at, 5.0, 0.3) == pytest.approx(expected, abs=1e-6)
        assert walls.free_travel_m(point_at, 1.0, 0.3) == 1.0      # stops short of it


def test_clearance_is_signed_inside_obstacles():
    box = Obstacle(((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)))
    walls = Walls(obstacles=(box,))
    got = walls.clearance_m([(1.0, 0.5), (1.0, 2.0), (3.0, 0.5)])
    np.testing.assert_allclose(got, [-0.5, 1.0, 1.0])
    assert walls.inside_obstacle((1.0, 0.5)) and not walls.inside_obstacle((3.0, 0.5))
    assert Walls().clearance_m((0.0, 0.0)) == math.inf and not Walls()


def test_the_bumper_sectors_split_the_circle_about_the_robot_frame():
    b = Bumper(sectors=4)
    assert [b.sector(math.radians(a)) for a in (0, 44, 46, 90, 180, 269, 316, -10)] == \
        [0, 0, 1, 1, 2, 3, 0, 0]
    assert Bumper(sectors=1).sector(2.0) == 0
    for bad in (0, 37, 2.5, True):
        with pytest.raises(ValueError, match="Bumper.sectors"):
            Bumper(sectors=bad)


# -- the world file ------------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(SHIPPED_MAPS))
def test_old_map_files_load_unchanged(name, tmp_path):
    path = shipped_map_path(name)
    m = RouteMap.load(path)
    assert walls_from_map(m) is None
    assert "walls" not in m.extras and "obstacles" not in m.extras
    text = json.loads(path.read_text())
    out = m.to_dict()
    assert [lm["symbol"] for lm in out["landmarks"]] == [lm["symbol"] for lm in text["landmarks"]]
    assert out.get("notes") == text.get("notes")
    # a world keeps its keys through a save and a load, as any extra key is kept
    world = RouteMap.load(shipped_world_path(name))
    again = RouteMap.load(world.save(tmp_path / "w.json"))
    assert again.extras["walls"] == world.extras["walls"]
    assert walls_from_map(again) == walls_from_map(world)


def _world(walls=None, obstacles=None) -> str:
    """A small world's JSON text, one key per line so that line numbers are known."""
    lines = ['{',
             '"landmarks": [{"symbol": "A", "x_m": 0, "y_m": 0, "phi_deg": 0},',
             '              {"symbol": "B", "x_m": 2, "y_m": 0, "phi_deg": 0}],',
             '"links": [["A", "B"]]']
    for key, value in (("walls", walls), ("obstacles", obstacles)):
        if value is not None:
            lines[-1] += ","
            lines.append(f'"{key}": {json.dumps(value)}')
    return "\n".join(lines + ["}"])


SQUARE = [[-1, -1], [3, -1], [3, 1], [-1, 1]]


@pytest.mark.parametrize("walls, obstacles, message", [
    ({"polygon_m": SQUARE}, None, r"walls must be a list of objects, got an object"),
    ([SQUARE], None, r"walls\[0\] must be an object"),
    ([{"polygon_m": SQUARE, "polyline_m": SQUARE}], None,
     r"walls\[0\]: both 'polyline_m' and 'polygon_m'"),
    ([{"points": SQUARE}], None, r"walls\[0\]: unknown keys \['points'\]"),
    ([{"polyline_m": [[0, 0]]}], None,
     r"walls\[0\]\.polyline_m needs at least 2 points \[\[x, y\], \.\.\.\] in metres, "
     r"got 1"),
    ([{"polygon_m": [[0, 0], [1, 0]]}], None, r"walls\[0\]\.polygon_m needs at least 3 points"),
    ([{"polyline_m": [[0, 0], [1, 0, 2]]}], None,
     r"walls\[0\]\.polyline_m\[1\] must be a point \[x, y\] in metres, got \[1, 0, 2\]"),
    ([{"polyline_m": [[0, 0], [1e5, 0]]}], None,
     r"walls\[0\]\.polyline_m\[1\]\[0\] must be in \[-10000, 10000\] m, got 100000"),
    ([{"polyline_m": [[0, 0], ["1", 0]]}], None,
     r"walls\[0\]\.polyline_m\[1\]\[0\] must be a finite number, got '1'"),
    ([{"polyline_m": [[0, 0], [1, 0], [1, 0], [2, 0]]}], None,
     r"walls\[0\]\.polyline_m: points 1 and 2 are 0 m apart; pieces must be at least 0.001 m"),
    ([{"polygon_m": [[0, 0], [1, 1], [1, 0], [0, 1]]}], None,
     r"walls\[0\]\.polygon_m: pieces 0 and 2 cross or touch; expected a simple polygon"),
    ([{"polyline_m": [[0, 0], [2, 0], [2, 1], [1, -1]]}], None,
     r"walls\[0\]\.polyline_m: pieces 0 and 2 cross or touch; expected a polyline"),
    ([{"polyline_m": [[0, 0], [2, 0], [1, 0]]}], None,
     r"walls\[0\]\.polyline_m: pieces 0 and 1 cross or touch"),           # folds back on itself
    ([{"polyline_m": SQUARE, "thickness_m": -0.1}], None,
     r"walls\[0\]\.thickness_m must be in \[0, 1\] m, got -0.1"),
    ([{"polyline_m": SQUARE, "thickness_m": 5}], None, r"walls\[0\]\.thickness_m must be in"),
    (None, [{"polygon_m": [[0, 0], [1, 0], [2, 0]]}],
     r"obstacles\[0\]\.polygon_m must enclose an area"),
    (None, [{"polyline_m": SQUARE}], r"obstacles\[0\] must be an object with exactly the "
     r"key 'polygon_m'"),
    (None, [SQUARE, {"polygon_m": [[0, 0], [1, 1], [1, 0], [0, 1]]}],
     r"obstacles\[0\] must be an object"),
])
def test_malformed_walls_are_refused_naming_the_file_line_and_entry(walls, obstacles, message):
    # the value is written on one line, line 5: every entry's line is that one
    with pytest.raises(MapError, match=r"^world\.json, line 5: " + message):
        RouteMap.loads(_world(walls, obstacles), source="world.json")


def test_sizes_are_bounded_with_clear_errors():
    ring = [[math.cos(a), math.sin(a)] for a in np.linspace(0, 2 * math.pi, 1001,
                                                            endpoint=False)]
    with pytest.raises(MapError, match=f"polygon_m has 1001 vertices; at most {MAX_WALL_VERTICES}"):
        RouteMap.loads(_world([{"polygon_m": ring}]), source="w.json")
    Walls.from_dict([{"polygon_m": ring[:MAX_WALL_VERTICES]}])
    many = [{"polyline_m": [[i, 5], [i, 6]]} for i in range(MAX_WALLS + 1)]
    with pytest.raises(ValueError, match=f"walls: 1001 given, at most {MAX_WALLS}"):
        Walls.from_dict(many)
    combs = [{"polyline_m": [[i + 0.05 * k, 5 + k % 2] for k in range(12)]}
             for i in range(MAX_WALLS)]
    with pytest.raises(ValueError, match="more than 10000 pieces of wall and obstacle edge"):
        Walls.from_dict(combs)                          # 11 pieces each: refused at the 910th
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match=r"walls\[0\]\.polyline_m\[1\]\[1\] must be a finite"):
            Walls.from_dict([{"polyline_m": [[0, 0], [1, bad]]}])
    with pytest.raises(ValueError, match="Wall.points_m needs at least 2 points"):
        Wall(((0.0, 0.0),))
    with pytest.raises(ValueError, match=r"Walls.walls\[0\] must be a Wall"):
        Walls(walls=([(0, 0), (1, 0)],))
    for bad in (0.0, -1.0, 3.0, math.nan):
        with pytest.raises(ValueError, match="Footprint.radius_m"):
            Footprint(radius_m=bad)


def test_a_well_formed_world_round_trips_through_its_dict():
    walls = Walls.from_dict([{"polygon_m": SQUARE, "thickness_m": 0.1},
                             {"polyline_m": [[0, 0.5], [1, 0.5]]}],
                            [{"polygon_m": [[1.5, -0.5], [2, -0.5], [2, 0]]}])
    assert Walls.from_dict(**walls.to_dict()) == walls
    m = RouteMap.loads(_world(walls.to_dict()["walls"], walls.to_dict()["obstacles"]))
    assert walls_from_map(m) == walls


# -- the shipped worlds --------------------------------------------------------------------
#: What a world's walls leave the robot's centre at every card and along every straight leg,
#: as the world's notes say: its footprint W and a margin for heading errors of a few degrees
#: and the centring arcs.
CLEARANCE_M = {"paper": 0.7, "corridor": 0.45}


@pytest.mark.parametrize("name", sorted(SHIPPED_WORLDS))
def test_the_shipped_worlds_fit_their_cards(name):
    world = RouteMap.load(shipped_world_path(name))
    plain = RouteMap.load(shipped_map_path(name))
    assert world.to_dict()["landmarks"] == plain.to_dict()["landmarks"]
    assert world.links == plain.links and world.routes == plain.routes
    walls = walls_from_map(world)
    assert walls.walls and walls.obstacles
    cards = np.array([(lm.x_m, lm.y_m) for lm in world.landmarks])
    assert not walls.inside_obstacle(cards).any()
    least = CLEARANCE_M[name]
    assert least > W + 0.2
    assert f"at least {least} m between the robot's centre and the nearest wall" in json.dumps(
        world.extras["notes"])
    assert walls.clearance_m(cards).min() >= least
    for a, b in world.links:
        pa, pb = cards[world.symbols.index(a)], cards[world.symbols.index(b)]
        leg = pa + np.linspace(0.0, 1.0, 400)[:, None] * (pb - pa)
        assert walls.clearance_m(leg).min() >= least, (a, b)
    # every card is inside the world's outline (its first wall, a closed room)
    room = FloorZone(walls.walls[0].points_m, SURFACES["tile"])
    assert walls.walls[0].closed and all(room.contains(x, y) for x, y in cards)


@pytest.mark.parametrize("name, start, target, cls", [
    ("paper", "2", "7", KinematicSimulator),
    ("corridor", "A", "G", KinematicSimulator),
    ("paper", "9", "2", PhysicsSimulator),
])
def test_a_mission_in_a_shipped_world_reaches_its_target_clear_of_the_walls(
        name, start, target, cls):
    world = RouteMap.load(shipped_world_path(name))
    walls = walls_from_map(world)
    r = run_mission(world, start, target, seed=2,
                    simulator=functools.partial(cls, walls=walls, bumper=Bumper()))
    assert r.reached, r.detail
    assert walls.clearance_m(r.truth_pose_world[:, :2]).min() > W + 0.05


def test_the_map_page_quotes_the_limits_and_the_worlds_clearance():
    from pathlib import Path

    from ceilnav.sim.walls import MAX_WALL_SEGMENTS

    page = " ".join((Path(__file__).resolve().parents[1] / "docs" / "maps.md").read_text(
        encoding="utf-8").split())
    segments = f"{MAX_WALL_SEGMENTS:,}".replace(",", " ")
    assert (f"at most {MAX_WALL_VERTICES} vertices per wall or obstacle, {MAX_WALLS} walls and "
            f"{MAX_WALLS} obstacles, {segments} straight pieces in all") in page
    quoted = 0.45
    assert f"at least {quoted} m from the nearest wall face" in page
    least = min(walls_from_map(w).clearance_m(np.array(
        [p for a, b in w.links for p in np.linspace(
            (w.landmark(a).x_m, w.landmark(a).y_m), (w.landmark(b).x_m, w.landmark(b).y_m), 400)]
    )).min() for w in (RouteMap.load(shipped_world_path(n)) for n in SHIPPED_WORLDS))
    assert quoted <= least < quoted + 0.05
