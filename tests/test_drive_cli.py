"""The servo drive within a user's reach: ``--drive`` on ``mission`` and ``survey`` (with
``--sim physics``), and a servo drive's following-error trip as an outcome the log, the
frames and the mission's reason show (not a traceback, not ``lost``).
"""

import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
import test_edges as edges

from ceilnav import cli
from ceilnav import kinematics as kin
from ceilnav.cli.drives import DRIVE_CHOICES, DRIVE_HELP, drive_params
from ceilnav.mission import run_mission
from ceilnav.robot import RobotParams
from ceilnav.sim import physics
from ceilnav.sim.physics import FollowingErrorFault, OmniBody, PhysicsSimulator
from ceilnav.sim.physics_params import MOTOR_DATASHEET, DriveParams, ServoParams

ROOT = Path(__file__).resolve().parents[1]
P = RobotParams()
#: A servo drive that trips on the paper's rectangular start (its lag reaches 84-113 steps).
TIGHT = DriveParams.datasheet_servo(servo=ServoParams(following_error_limit_steps=20.0))
#: Run first in a subprocess: ``--drive servo`` then gives the tight servo.
_TIGHT_WRAPPER = (
    "from ceilnav.sim.physics_params import DriveParams, ServoParams\n"
    "_servo = DriveParams.datasheet_servo\n"
    "DriveParams.datasheet_servo = classmethod(lambda cls, **kw: _servo(\n"
    "    servo=ServoParams(following_error_limit_steps=20.0)))\n"
)


#: ``python -m ceilnav`` in a subprocess, as tests/test_edges.py runs it (a physics mission
#: takes longer than its default timeout on a loaded machine)
ceilnav = functools.partial(edges.ceilnav, timeout=300)


def one_error(res, command, *needles):
    """Exit 2, one stderr line ``ceilnav <command>: ...`` with every needle, no traceback."""
    edges.one_error(res, 2, *needles, command=command)


# -- the flag ------------------------------------------------------------------------------
def test_a_servo_mission_reaches_its_target_from_the_command_line():
    res = ceilnav("mission", "--sim", "physics", "--drive", "servo", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["reached"] and out["visited"] == ["2", "1", "6", "7"]
    assert out["lost_steps"] == [0, 0, 0]            # the servo recovers its lag
    assert out["final_position_error_m"] < 0.01


@pytest.mark.parametrize("command, extra", [("mission", []), ("survey", ["--out", "MAP"])])
def test_drive_without_the_physics_sandbox_is_one_line_and_exit_2(tmp_path, command, extra):
    extra = [str(tmp_path / "m.json") if e == "MAP" else e for e in extra]
    for value in DRIVE_CHOICES:                      # the default's name too: it needs physics
        one_error(ceilnav(command, "--drive", value, *extra, timeout=120), command,
                  "--drive needs --sim physics")
    assert not list(tmp_path.iterdir())              # refused before anything was written


@pytest.mark.parametrize("command, extra", [("mission", []), ("survey", ["--out", "MAP"])])
def test_a_bad_drive_is_one_line_and_exit_2(tmp_path, command, extra):
    extra = [str(tmp_path / "m.json") if e == "MAP" else e for e in extra]
    one_error(ceilnav(command, "--sim", "physics", "--drive", "stepper", *extra, timeout=120),
              command, "--drive", "'stepper'", "synchronous", "servo")
    with pytest.raises(cli.drives.UserError, match="--drive must be one of servo, synchronous"):
        drive_params("stepper")


def test_the_help_says_what_each_drive_is_with_the_datasheets_numbers():
    servo, drive = ServoParams(), DriveParams.datasheet_servo()
    assert "3564 K 024 B" in MOTOR_DATASHEET["motor"]
    for needle in ("servo (default)", "synchronous, ", "Faulhaber 3564 K 024 B",
                   f"{servo.stall_torque_n_m:g} N m stall",
                   f"{servo.no_load_speed_rpm:,.0f} rpm no-load".replace(",", " "),
                   f"{drive.rotor_inertia_kg_m2 * 1e7:g} g cm^2 rotor",
                   f"{P.gear_ratio:g}:1 gears",
                   f"{drive.gearbox_torque_limit_n_m:g} N m planetary gearhead",
                   f"position loop ({servo.position_gain:.0f} 1/s)",
                   f"{servo.velocity_bandwidth_hz:g} Hz velocity loop",
                   f"{servo.following_error_limit_steps:g} steps of following error",
                   "loses 4 steps", "not a real part"):
        assert needle in DRIVE_HELP, needle
    for command in ("mission", "survey"):
        res = ceilnav(command, "--help", timeout=120)
        assert res.returncode == 0
        text = " ".join(res.stdout.split())
        assert "--drive {servo,synchronous}" in text
        assert " ".join(DRIVE_HELP.split()) in text


def test_the_choices_name_the_drives():
    assert drive_params(None) is None                # the sandbox's default, the servo
    assert drive_params("servo") == DriveParams.datasheet_servo() == DriveParams()
    assert drive_params("synchronous") == DriveParams.synchronous()
    assert DriveParams.synchronous().servo is None


def test_the_mission_passes_the_chosen_drive_to_the_sandbox(monkeypatch, capsys):
    built = []

    class Recording(PhysicsSimulator):
        def __init__(self, *args, drive=None, **kwargs):
            built.append(drive)
            super().__init__(*args, drive=drive, **kwargs)

    monkeypatch.setattr(physics, "PhysicsSimulator", Recording)
    status = cli.main(["mission", "--sim", "physics", "--drive", "synchronous", "--floor",
                       "carpet"])
    out = capsys.readouterr().out
    assert status == 0 and out.startswith("mission 2 -> 7: reached")
    assert "lost steps: 0, 0, 0" in out
    assert built and all(d == DriveParams.synchronous() for d in built)


def test_the_survey_passes_the_chosen_drive_to_the_sandbox(monkeypatch, tmp_path, capsys):
    import ceilnav.mapping as mapping

    seen = {}

    def survey(world, area, params, *, simulator, **kwargs):
        seen["factory"] = simulator
        raise ValueError("stopped by the test before the survey")

    monkeypatch.setattr(mapping, "survey", survey)
    for flags, drive in ((["--drive", "servo"], DriveParams.datasheet_servo()),
                         (["--drive", "synchronous"], DriveParams.synchronous()), ([], None)):
        status = cli.main(["survey", "--sim", "physics", *flags, "--out",
                           str(tmp_path / "map.json")])
        assert status == 2 and "stopped by the test" in capsys.readouterr().err
        factory = seen.pop("factory")
        assert factory.func is PhysicsSimulator and factory.keywords["drive"] == drive


# -- a trip is an outcome ------------------------------------------------------------------
def test_a_trip_is_in_the_log_and_the_frames_and_the_body_still_raises():
    sim = PhysicsSimulator(None, drive=TIGHT)
    assert sim.drive_fault_detail is None and not sim.drive_fault.any()
    slow = 0.05 * np.asarray(kin.heading_wheel_rates(0.0, 0.0, P))   # within the limit
    frames = sim.drive(slow, 0.5) + sim.move(kin.move_increments(np.array([0.5, 0.0])))
    log = sim.physics_log
    tripped = log.drive_fault.any(axis=1)
    assert not tripped[0] and tripped[-1]
    assert np.all(np.diff(log.drive_fault.astype(int), axis=0) >= 0)      # latched
    assert np.all(np.abs(log.following_error_steps[~tripped]) <= 20.0)
    t_trip = float(re.search(r"tripped at t = ([0-9.]+) s", sim.drive_fault_detail).group(1))
    assert log.fault_time_s >= t_trip - 1e-4 and log.time_s[~tripped].max() < t_trip + 1e-4
    errors = json.loads(re.search(r"following error (\[[-0-9, ]+\])",
                                  sim.drive_fault_detail).group(1))
    assert max(abs(e) for e in errors) > 20          # the error that tripped it
    # every frame carries the drives' alarm outputs: raised from the trip on
    alarms = np.array([f.readings["drive_fault"] for f in frames])
    assert alarms.shape == (len(frames), 3) and alarms[-1].any()
    assert [f.time_s >= log.fault_time_s for f in frames] == [a.any() for a in alarms]
    assert not alarms[0].any()
    # the synchronous drive has no alarm output, and its log no fault
    plain = PhysicsSimulator(None, drive=DriveParams.synchronous())
    frames = plain.move(kin.move_increments(np.array([0.5, 0.0])))
    assert "drive_fault" not in frames[-1].readings
    assert not plain.physics_log.drive_fault.any() and plain.drive_fault_detail is None
    # the one-robot body used directly still raises, after the substep that tripped
    body = OmniBody(P, (0.0, 0.0, 0.0), drive=TIGHT)
    per = np.asarray(kin.heading_wheel_rates(0.0, 0.0, P)) * P.steps_per_wheel_rad
    dt = 8 / (2 * P.max_step_rate_hz)
    with pytest.raises(FollowingErrorFault, match="exceeds the drive's limit of 20 steps"):
        for k in range(1, 2000):
            body.advance(list(per * k * dt), dt)
    assert body.drive_fault.any() and body.time_s == pytest.approx(k * dt)


def test_a_mission_whose_drive_trips_ends_with_a_reason_that_says_so():
    sims = []

    def factory(camera, params, pose_world, rng):
        sims.append(PhysicsSimulator(camera, params, pose_world, rng, drive=TIGHT))
        return sims[-1]

    res = run_mission(None, "2", "7", simulator=factory)
    assert not res.reached and res.reason == "drive_fault"
    assert res.detail.startswith("the servo drive of wheel(s) [")
    assert "exceeds the drive's limit of 20 steps" in res.detail
    assert f"stopped: {res.guidance.reason}" in res.detail     # and how the guidance ended
    # the guidance read the alarm in the first frame that carried it, and stopped there
    assert res.guidance.reason == "drive_fault"
    assert "drive alarm of wheel(s) [" in res.guidance.detail

    sim, = sims
    assert res.detail.startswith(sim.drive_fault_detail)
    assert sim.physics_log.drive_fault[-1].any()
    t_trip = sim.physics_log.fault_time_s
    assert 0.0 < t_trip <= res.time_s
    # ... within one frame of the trip (the first frame that carries the alarm)
    assert t_trip <= res.guidance.log.t_s[-1] <= t_trip + 1.0 / P.frame_rate_hz + 1e-6
    # the result's own record of the run is whole: the guidance's log runs to the end
    assert res.guidance.log.t_s[-1] == pytest.approx(res.time_s, abs=0.2)
    assert math.isfinite(res.final_position_error_m)
    assert res.to_json_dict()["reason"] == "drive_fault"
    # the same mission on the datasheet's servo with its own limit does not trip
    ok = run_mission(None, "2", "7", simulator=functools.partial(
        PhysicsSimulator, drive=DriveParams.datasheet_servo()))
    assert ok.reached and ok.reason == "reached"


def test_a_tripping_mission_on_the_command_line_says_so_without_a_traceback():
    res = ceilnav("mission", "--sim", "physics", "--drive", "servo", wrapper=_TIGHT_WRAPPER)
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr and "internal error" not in res.stderr
    lines = res.stdout.splitlines()
    assert lines[0] == "mission 2 -> 7: NOT reached (drive_fault)"
    reason = [ln for ln in lines if ln.startswith("reason: ")]
    assert len(reason) == 1
    assert re.match(r"reason: the servo drive of wheel\(s\) \[[123, ]+\] tripped at t = "
                    r"[0-9.]+ s: following error \[[-0-9, ]+\] steps exceeds the drive's "
                    r"limit of 20 steps", reason[0])


def test_the_physics_page_quotes_the_start_of_both_drives():
    """The drive paragraph's table is what ``convergence`` gives at the default substep."""
    from ceilnav.sim.batch import convergence
    from ceilnav.sim.floor import SURFACES
    from ceilnav.sim.substep import SUBSTEP_CYCLES

    text = " ".join((ROOT / "docs" / "physics.md").read_text(encoding="utf-8").split())
    table = text[text.index("| rectangular start | servo (default)"):]
    table = table[:table.index("Parts estimate")]
    for floor, label in (("tile", "tile: start yaw / sideways offset"), ("wet", "wet tile"),
                         ("carpet", "carpet")):
        cells = []
        for drive in (None, DriveParams.synchronous()):
            row, = convergence((SUBSTEP_CYCLES,), surface=SURFACES[floor], drive=drive)
            cells.append(f"{math.degrees(row.yaw_rad):.3f}° / {1e3 * row.lateral_m:.3f} mm")
        assert f"| {label} | {cells[0]} | {cells[1]} |" in table, (label, cells)
