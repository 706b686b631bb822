"""The pymunk sandbox: slip, roller drag, loads, lost steps, momentum, and the paper's mission."""

import functools

import numpy as np
import pytest

from ceilnav import kinematics as kin
from ceilnav.mission import run_mission
from ceilnav.motors import MotionProfile
from ceilnav.robot import RobotParams
from ceilnav.sim import KinematicSimulator
from ceilnav.sim.physics import (
    SURFACES,
    BodyParams,
    DriveParams,
    Floor,
    FloorZone,
    OmniBody,
    PhysicsSimulator,
    Surface,
)
from ceilnav.sim.substep import SUBSTEP_CYCLES

RECT = MotionProfile()
TRAP = MotionProfile(accel_m_s2=0.5)


def _moves(sim, moves=((1.0, 0.5), (0.0, -0.6), (-0.4, 0.2))):
    for d in moves:
        sim.move(kin.move_increments(np.array(d)), capture=False)
    return sim


def _path_length(moves=((1.0, 0.5), (0.0, -0.6), (-0.4, 0.2))):
    return float(sum(np.hypot(*d) for d in moves))


# -- parameters and floors -------------------------------------------------------------

def test_floor_presets_zones_and_map_dict():
    assert Floor.preset("tile").base.mu == SURFACES["tile"].mu
    assert Floor().surface_at(3.0, -2.0).name == "tile"
    floor = Floor.from_dict({"base": "carpet", "zones": [
        {"polygon_m": [[0, 0], [1, 0], [1, 1], [0, 1]], "surface": "wet"},
        {"polygon_m": [[0.5, 0.5], [2, 0.5], [2, 2]], "surface": {"mu": 0.2, "drift": 0.1,
                                                                    "drift_direction_deg": 90}},
    ]})
    assert floor.surface_at(0.2, 0.2).name == "wet"
    assert floor.surface_at(1.5, 0.8).mu == 0.2            # the later zone wins where they overlap
    assert floor.surface_at(1.5, 0.8).drift_direction_rad == pytest.approx(np.pi / 2)
    assert floor.surface_at(-1.0, 0.0).name == "carpet"
    assert Floor.from_dict("wet").base.mu == SURFACES["wet"].mu


@pytest.mark.parametrize("bad, match", [
    ({"base": "lava"}, "unknown surface 'lava'"),
    ({"zones": [{"polygon_m": [[0, 0], [1, 0]], "surface": "wet"}]}, "at least 3"),
    ({"zones": [{"polygon_m": [[0, 0], [1, 1], [2, 2]]}]}, "enclose an area"),
    ({"base": {"mu": 7}}, r"Surface.mu must be in \[0, 2\], got 7"),
    ({"base": "tile", "tiles": []}, "unknown keys"),
    ([1, 2], "preset name or an object"),
])
def test_floor_dict_errors_say_what_was_expected(bad, match):
    with pytest.raises(ValueError, match=match):
        Floor.from_dict(bad)


def test_parameter_bounds():
    with pytest.raises(ValueError, match="mass_kg"):
        BodyParams(mass_kg=-1)
    with pytest.raises(ValueError, match="payload_kg"):
        BodyParams(payload_kg=1e9)
    with pytest.raises(ValueError, match="wheel_radius_error"):
        BodyParams(wheel_radius_error=(0.0, 0.5, 0.0))
    with pytest.raises(ValueError, match="holding_torque_n_m"):
        DriveParams(holding_torque_n_m=float("nan"))
    with pytest.raises(ValueError, match="Surface.mu"):
        Surface(mu=-0.1)
    with pytest.raises(ValueError, match="tip over"):
        PhysicsSimulator(None, body=BodyParams(payload_kg=20, payload_offset_m=(0.3, 0.0)))
    with pytest.raises(ValueError, match="substep_hz must be between 240"):
        PhysicsSimulator(None, substep_hz=100)
    sim = PhysicsSimulator(None)
    assert sim.substep_hz == pytest.approx(2 * sim.params.max_step_rate_hz / SUBSTEP_CYCLES)
    assert PhysicsSimulator(None, substep_hz=2000).substep_hz >= 2000


def test_loads_follow_the_centre_of_mass():
    plain = PhysicsSimulator(None).body.normal_loads_n
    body = BodyParams(payload_kg=6.0, payload_offset_m=(0.1, 0.0))
    shifted = PhysicsSimulator(None, body=body).body.normal_loads_n
    g, m = 9.80665, BodyParams().mass_kg
    assert plain == pytest.approx([m * g / 3] * 3)
    assert shifted.sum() == pytest.approx((m + 6.0) * g)
    # wheels at 210, 90, 330 deg: a payload at +x loads wheel 3, unloads wheel 1
    assert shifted[2] > shifted[1] > shifted[0]


# -- agreement, slip, profiles -----------------------------------------------------------

@pytest.mark.parametrize("profile", [RECT, TRAP], ids=["rectangular", "trapezoidal"])
def test_high_friction_agrees_with_the_kinematic_simulator(profile):
    floor = Floor.uniform(1.0)
    ps = _moves(PhysicsSimulator(None, floor=floor, profile=profile))
    ks = _moves(KinematicSimulator(None, profile=profile))
    d = ps.pose_world - ks.pose_world
    assert np.hypot(d[0], d[1]) < 0.01 * _path_length()
    assert abs(d[2]) < 0.01 * _path_length() / 0.22746   # 1 % of travel at the wheel radius W
    assert ps.time_s == ks.time_s                          # the same drive and clock
    np.testing.assert_array_equal(ps.log.commanded_steps[-1], ks.log.commanded_steps[-1])


def _slip_profile(profile, mu):
    sim = PhysicsSimulator(None, floor=Floor.uniform(mu), profile=profile)
    move = sim._drive.plan(kin.move_increments(np.array([0.6, 0.0])), profile)
    sim.run_move(move, capture=True)
    sim.drive([0.0, 0.0, 0.0], 0.5)                      # the body slides on after the stop
    log = sim.physics_log
    return log.time_s, log.slip_m.sum(axis=1), move.duration_s


def test_rectangular_profile_slips_at_start_and_stop_trapezoidal_less():
    t, slip, dur = _slip_profile(RECT, 0.3)
    t_trap, slip_trap, _ = _slip_profile(TRAP, 0.3)
    total = slip[-1]
    assert total > 2e-3                                   # millimetres, not micrometres
    start = np.interp(0.4, t, slip)
    cruise = np.interp(dur - 0.4, t, slip) - start
    stop = total - np.interp(dur - 0.4, t, slip)
    assert start > 0.3 * total and stop > 0.3 * total     # the slip is at the two ends
    assert cruise < 0.05 * total
    assert slip_trap[-1] < 0.1 * total


def test_a_wheel_over_a_wet_patch_turns_the_robot():
    cmd = kin.move_increments(np.array([1.2, 0.0]))
    dry = PhysicsSimulator(None)
    dry.move(cmd, capture=False)
    # a wet strip under wheel 2 only (wheel 2 sits at +W on the robot's y axis)
    patch = Floor(zones=(FloorZone(((-1.0, 0.1), (2.0, 0.1), (2.0, 1.0), (-1.0, 1.0)),
                                   SURFACES["wet"]),))
    wet = PhysicsSimulator(None, floor=patch)
    wet.move(cmd, capture=False)
    # the rectangular start/stop yaws even a dry robot by a few mrad; the patch by ten times more
    assert abs(dry.pose_world[2]) < 6e-3
    assert abs(wet.pose_world[2]) > 5 * abs(dry.pose_world[2])
    assert wet.slip_m[1] > 3 * dry.slip_m[1]


def test_a_payload_offset_changes_the_slip():
    cmd = kin.move_increments(np.array([0.8, 0.3]))
    runs = []
    for body in (BodyParams(), BodyParams(payload_kg=8.0, payload_offset_m=(0.12, -0.05))):
        sim = PhysicsSimulator(None, floor=Floor.uniform(0.3), body=body)
        sim.move(cmd, capture=False)
        runs.append(sim)
    assert not np.allclose(runs[0].slip_m, runs[1].slip_m, rtol=0.05)
    assert not np.allclose(runs[0].pose_world, runs[1].pose_world, atol=1e-4)


def test_carpet_drift_pushes_along_the_pile():
    cmd = kin.move_increments(np.array([1.5, 0.0]))
    pile = Surface("pile", mu=0.9, roller_mu=0.02, drift=0.05, drift_direction_rad=np.pi / 2)
    sim = PhysicsSimulator(None, floor=Floor(base=pile), profile=TRAP)
    sim.move(cmd, capture=False)
    assert sim.pose_world[1] > 0.01                       # pushed towards +y by centimetres
    calm = PhysicsSimulator(None, floor=Floor.uniform(0.9, roller_mu=0.02), profile=TRAP)
    calm.move(cmd, capture=False)
    # without the pile only the creep moves the robot sideways (the wheels carry the
    # rollers' drag with unequal slips): a tenth of the pile's push at most
    assert abs(calm.pose_world[1]) < 0.1 * sim.pose_world[1]


def test_a_radius_error_scales_the_distance():
    cmd = kin.move_increments(np.array([1.0, 0.0]))
    sim = PhysicsSimulator(None, body=BodyParams(wheel_radius_error=(0.02, 0.02, 0.02)),
                           profile=TRAP)
    sim.move(cmd, capture=False)
    assert sim.pose_world[0] == pytest.approx(1.02, abs=2e-3)


# -- motors ----------------------------------------------------------------------------

def test_past_the_pull_out_torque_steps_are_lost_and_match_the_wheel():
    weak = DriveParams.synchronous(holding_torque_n_m=0.02)
    sim = PhysicsSimulator(None, drive=weak, floor=Floor.uniform(1.0))
    sim.move(kin.move_increments(np.array([0.5, 0.2])), capture=False)
    sim.drive([0.0, 0.0, 0.0], 0.5, capture=False)       # settle
    lost = sim.lost_steps
    assert np.abs(lost).sum() >= 8
    assert np.all(lost % 4 == 0)                          # whole electrical periods
    short = sim.commanded_steps - sim.body.wheel_angle_rad * sim.params.steps_per_wheel_rad
    np.testing.assert_allclose(short, lost, atol=2.0)     # lost = commanded - actual wheel
    for strong_drive in (DriveParams.synchronous(), DriveParams()):   # and the default servo
        strong = PhysicsSimulator(None, drive=strong_drive, floor=Floor.uniform(1.0))
        strong.move(kin.move_increments(np.array([0.5, 0.2])), capture=False)
        np.testing.assert_array_equal(strong.lost_steps, 0)
    assert weak.pull_out_torque_n_m(0.0) > weak.pull_out_torque_n_m(7872.0)


def test_motors_off_momentum_kept_on_ice_lost_on_tile():
    off = DriveParams(powered=False)
    ice = PhysicsSimulator(None, floor=Floor.preset("ice"), drive=off)
    impulse = (0.1 * BodyParams().mass_kg, 0.0)           # the robot at 0.1 m/s
    ice.push(impulse)
    ice.drive([0.0, 0.0, 0.0], 2.0, capture=False)
    assert ice.pose_world[0] == pytest.approx(0.2, rel=1e-6)
    tile = PhysicsSimulator(None, floor=Floor.preset("tile"), drive=off)
    tile.push(impulse)
    tile.drive([0.0, 0.0, 0.0], 2.0, capture=False)
    x1 = tile.pose_world[0]
    tile.drive([0.0, 0.0, 0.0], 1.0, capture=False)
    assert 0.0 < x1 < 0.1
    assert tile.pose_world[0] - x1 < 1e-6                # it has stopped


# -- the seam ---------------------------------------------------------------------------

def test_deterministic_and_encoders_count_what_the_wheels_did():
    runs = []
    for _ in range(2):
        sim = PhysicsSimulator(None, floor=Floor.uniform(0.3), encoder_ticks_per_rev=4096)
        frames = sim.move(kin.move_increments(np.array([0.5, 0.4])))
        runs.append((sim.log.pose_world, frames[-1].readings["wheel_ticks"]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    sim = PhysicsSimulator(None, floor=Floor.uniform(0.3), encoder_ticks_per_rev=4096)
    sim.move(kin.move_increments(np.array([0.5, 0.4])), capture=False)
    ticks = sim.body.wheel_angle_rad / (2 * np.pi) * 4096
    commanded = sim.commanded_steps / sim.params.steps_per_wheel_rev * 4096
    assert np.all(np.abs(ticks) < np.abs(commanded) + 1)  # slip: the wheel did not do more
    # no encoders asked for: the default servo's frames carry only its drives' alarm outputs
    readings = PhysicsSimulator(None).step_frame([0, 0, 0]).readings
    assert set(readings) == {"drive_fault"} and not any(readings["drive_fault"])
    sync = PhysicsSimulator(None, drive=DriveParams.synchronous())
    assert sync.step_frame([0, 0, 0]).readings == {}


@pytest.mark.parametrize("floor", ["tile", "carpet"])
def test_the_paper_mission_is_reached_on_real_floors(floor):
    sim = functools.partial(PhysicsSimulator, floor=Floor.preset(floor))
    result = run_mission(None, "2", "7", simulator=sim, seed=0)
    assert result.reached, result.reason
    assert result.visited == ("2", "1", "6", "7")
    assert result.final_position_error_m < 5e-3


def test_mission_json_reports_slip_and_lost_steps():
    result = run_mission(None, "2", "1", simulator=PhysicsSimulator, seed=1)
    data = result.to_json_dict()
    assert result.reached
    assert len(data["slip_m"]) == 3 and min(data["slip_m"]) > 0.0
    assert data["lost_steps"] == [0, 0, 0]
    kinematic = run_mission(None, "2", "1", seed=1).to_json_dict()
    assert kinematic["slip_m"] is None and kinematic["lost_steps"] is None


# -- one model whatever the floor's layout ------------------------------------------------

def _drive_a_while(sim):
    sim.move(kin.move_increments(np.array([0.3, -0.2])))
    for k in range(12):
        sim.step_frame(kin.heading_wheel_rates(0.2 * k, 0.0, sim.params) * (0.4 + 0.05 * k))
    sim.drive([0.0, 0.0, 0.0], 0.3, capture=False)
    return (sim.pose_world.tolist(), sim.slip_m.tolist(), sim.lost_steps.tolist(),
            sim.body.wheel_angle_rad.tolist(), sim.body.wheel_rate_rad_s.tolist())


@pytest.mark.parametrize("surface", ["wet", "carpet"])
def test_a_zone_under_the_whole_run_is_that_floor(surface):
    # the zone lookup feeds the same contact model the same coefficients, to the last bit
    everywhere = FloorZone(((-5, -5), (5, -5), (5, 5), (-5, 5)), SURFACES[surface])
    far_away = FloorZone(((50, 50), (51, 50), (51, 51)), SURFACES["ice"])
    zoned = PhysicsSimulator(None, pose_world=(0.2, -0.1, 0.7),
                             floor=Floor(zones=(far_away, everywhere)))
    plain = PhysicsSimulator(None, pose_world=(0.2, -0.1, 0.7), floor=Floor.preset(surface))
    assert _drive_a_while(zoned) == _drive_a_while(plain)
    assert plain.slip_m.sum() > 0


def test_load_transfer_moves_load_while_accelerating_only():
    p = PhysicsSimulator(None).params
    rates = kin.heading_wheel_rates(0.0, 0.0, p)          # full speed along x, from standstill
    dt = 31 / (2 * p.max_step_rate_hz)
    static = None
    for height in (0.2, 0.0):
        body = OmniBody(p, (0.0, 0.0, 0.0), body=BodyParams(com_height_m=height))
        static = body.normal_loads_n
        loads = []
        for k in range(1, 400):
            body.advance(list(rates * p.steps_per_wheel_rad * k * dt), dt)
            loads.append(body.normal_loads_n)
        loads = np.array(loads)
        np.testing.assert_allclose(loads.sum(axis=1), body.model.mass_kg * 9.80665,
                                   rtol=1e-9)                             # the weight
        if height:
            assert np.abs(loads[:20] - static).max() > 0.05 * static.max()     # the hard start
            # then cruising: only the creep's slow steady turn (a centripetal v omega of
            # micrometres per s^2) still shifts load
            v, omega = body.velocity_robot[0], body.velocity_robot[2]
            shift = body.model.mass_kg * height * abs(v * omega) / 0.1     # lever >= 0.1 m
            np.testing.assert_allclose(loads[-1], static, atol=max(shift, 1e-9))
        else:
            np.testing.assert_array_equal(loads, np.tile(static, (len(loads), 1)))


def test_the_sandbox_uses_only_pymunks_public_api():
    import ast
    import pathlib

    import ceilnav.sim

    for path in pathlib.Path(ceilnav.sim.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            for name in names:
                parts = name.split(".")
                assert not (parts[0] == "pymunk" and any(p.startswith("_") for p in parts)), (
                    f"{path.name} imports {name}")
            if isinstance(node, ast.Attribute) and node.attr in ("_body", "_space"):
                raise AssertionError(f"{path.name} reads pymunk's private {node.attr}")


def test_a_datasheet_motor_loses_steps_at_the_abrupt_start_not_on_a_ramp():
    # the representative servomotor's rotor, reflected through 246:1, cannot reach f_max
    # within two steps of lag: the synchronous drive slips poles at the rectangular start
    cmd = kin.move_increments(np.array([0.5, 0.0]))
    drive = DriveParams.datasheet(gearbox_torque_limit_n_m=None)
    abrupt = PhysicsSimulator(None, drive=drive)
    abrupt.move(cmd, capture=False)
    ramped = PhysicsSimulator(None, drive=drive, profile=TRAP)
    ramped.move(cmd, capture=False)
    assert np.abs(abrupt.lost_steps).max() >= 100
    assert np.all(abrupt.lost_steps % 4 == 0)
    np.testing.assert_array_equal(ramped.lost_steps, 0)


def test_the_body_defaults_are_the_parts_estimate_with_load_transfer_on():
    from ceilnav.sim.physics_params import (
        PARTS,
        parts_com_height_m,
        parts_inertia_kg_m2,
        parts_mass_kg,
    )
    body = BodyParams()
    assert body.mass_kg == parts_mass_kg() == pytest.approx(
        sum(p.count * p.mass_kg for p in PARTS))
    assert body.com_height_m == parts_com_height_m() > 0.0   # load transfer on
    assert body.inertia_about_com(RobotParams()) == pytest.approx(parts_inertia_kg_m2())
    # a heavier robot of the same build: the inertia scales with the mass
    heavy = BodyParams(mass_kg=2 * body.mass_kg)
    assert heavy.inertia_about_com(RobotParams()) == pytest.approx(2 * parts_inertia_kg_m2())


@pytest.mark.parametrize("floor", ["tile", "carpet"])
def test_at_constant_speed_the_wheels_creep_under_the_rollers_drag(floor):
    # the rigid contact was exactly kinematic at constant speed; with creep each wheel keeps
    # a steady slip ratio of about roller_mu / C, the rollers' drag over the slip stiffness
    from ceilnav.sim.batch import BatchOmni

    p, surface = RobotParams(), SURFACES[floor]
    rates = np.array([kin.heading_wheel_rates(0.4, 0.0, p)])
    batch = BatchOmni(p, np.zeros((1, 3)), [BodyParams()], [surface])
    batch.drive_rates(rates, 4.0)
    before = batch.slip_m.copy()
    batch.drive_rates(rates, 1.0)
    ratio = (batch.slip_m - before).max() / p.max_linear_speed_m_s
    expected = surface.roller_mu / surface.slip_stiffness
    assert 0.5 * expected < ratio < 2.0 * expected
