"""The command line: exit statuses, one-line errors (never a traceback), inputs and outputs
checked before the work.

Most commands run in this process (:func:`run`: ``ceilnav.cli.main`` with stdout and stderr
captured), which is what ``python -m ceilnav`` runs after start-up; a few run
``python -m ceilnav`` or the console script in a subprocess (:func:`run_process`) for what
only a real process shows: the program name, the exit status, no traceback on stderr. The
edge cases of files and interrupts are in ``tests/test_edges.py``, all in subprocesses.
"""

import contextlib
import io
import json
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import matplotlib
import pytest

from ceilnav.cli import main, readme
from ceilnav.cli.mission import format_summary

ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    """``ceilnav ARGS`` in this process: returncode, stdout and stderr as a subprocess's."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
            matplotlib.rc_context():  # a command's figure style must not leak into later tests
        rc = main([str(a) for a in args])
    return SimpleNamespace(returncode=rc, stdout=out.getvalue(), stderr=err.getvalue())


def run_process(*args, cwd=None):
    """``python -m ceilnav ARGS`` in a subprocess."""
    return subprocess.run([sys.executable, "-m", "ceilnav", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


def one_error(res, rc=2, *needles, command=None):
    """rc as expected, exactly one stderr line with the house prefix, no traceback."""
    assert res.returncode == rc, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1, lines
    if command is not None:
        assert lines[0].startswith(f"ceilnav {command}: ")
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def write_map(tmp_path, data, name="m.json"):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def two(length_m=1.6, **extra):
    return {"landmarks": [{"symbol": "K", "x_m": 0.0, "y_m": 0.0, "phi_deg": 10},
                          {"symbol": "P", "x_m": length_m, "y_m": 0.0, "phi_deg": 200}],
            "links": [["K", "P"]], **extra}


# -- seeds and counts name their flag -------------------------------------------
@pytest.mark.parametrize("args, flag", [
    (["recognize", "--seed", "-1", "--quick"], "--seed"),
    (["bench", "--seed", "-3", "--no-mission", "--frames", "2"], "--seed"),
    (["mission", "--seed", "-1"], "--seed"),
    (["mission", "--seed", str(2**63)], "--seed"),
    (["mission", "--seed", "1.5"], "--seed"),
    (["bench", "--frames", "0", "--no-mission"], "--frames"),
    (["bench", "--frames", "100000000", "--no-mission"], "--frames"),
    (["bench", "--repeats", "1000", "--no-mission"], "--repeats"),
])
def test_bad_numbers_name_the_flag(args, flag):
    line = one_error(run(*args), 2, flag, command=args[0])
    assert line.startswith(f"ceilnav {args[0]}: error: argument {flag}:")


def test_unknown_command_and_usage_errors_are_one_line():
    one_error(run("bogus"), 2, "invalid choice")
    one_error(run("mission", "--no-such-flag"), 2, "--no-such-flag", command="mission")


# -- every input bounded, refused up front ----------------------------------------
@pytest.mark.parametrize("args, needle", [
    (["--blur", "1e9"], "--blur must be in [0, 20]"),
    (["--blur", "nan"], "--blur"),
    (["--noise", "300"], "--noise must be in [0, 255]"),
    (["--noise", "-1"], "--noise"),
    (["--gain", "0"], "--gain must be in (0, 10]"),
    (["--gain", "1e6"], "--gain"),
])
def test_degradation_flags_are_bounded(args, needle):
    res = run("mission", *args)
    one_error(res, 2, needle, command="mission")
    assert res.stdout == ""  # refused before the run


def test_far_landmark_is_refused_at_load(tmp_path):
    far = write_map(tmp_path, two(1e300))
    one_error(run("mission", "--map", far, "--from", "K", "--to", "P"), 2,
              "'x_m' must be in [-10000, 10000] m", command="mission")
    ten_km = write_map(tmp_path, two(1e4), "ten_km.json")
    one_error(run("mission", "--map", ten_km, "--from", "K", "--to", "P"), 2,
              "misses its card", command="mission")


# -- map files that used to crash ----------------------------------------------
@pytest.mark.parametrize("text, needle", [
    ('{"landmarks": [{"symbol": "K", "x_m": 1' + "0" * 400 + ', "y_m": 0, "phi_deg": 0}],'
     ' "links": []}', "'x_m' must be"),
    ('{"notes": ' + "[" * 400 + "]" * 400 + ', "landmarks": []}', "nested more than"),
    ("[1, 2]", "got a JSON array"),
    ('{"landmarks": [}', "line 1, column 16: malformed JSON"),
])
def test_bad_map_files_are_one_line(tmp_path, text, needle):
    p = write_map(tmp_path, text)
    one_error(run("route-table", "--map", p), 2, needle, command="route-table")
    one_error(run("mission", "--map", p), 2, needle, command="mission")


def test_map_size_is_capped():
    one_error(run("route-table", "--map", "/dev/zero"), 2, "/dev/zero: is a device",
              command="route-table")


def test_empty_and_missing_map_paths(tmp_path):
    one_error(run("route-table", "--map", ""), 2, "path is empty", command="route-table")
    one_error(run("mission", "--map", tmp_path / "none.json"), 2, "none.json: cannot read: No "
              "such file", command="mission")
    one_error(run("mission", "--map", tmp_path), 2, "is a folder; expected a route map",
              command="mission")


def test_bom_map_is_accepted(tmp_path):
    p = tmp_path / "bom.json"
    p.write_bytes(b"\xef\xbb\xbf" + json.dumps(two()).encode())
    res = run("route-table", "--map", p)
    assert res.returncode == 0 and res.stderr == "" and "K" in res.stdout


def test_route_table_prints_or_fails_cleanly(tmp_path):
    res = run("route-table")
    assert res.returncode == 0 and "169 deg" in res.stdout and res.stderr == ""
    res = run("route-table", "--map", "corridor", "--computed")
    assert res.returncode == 0 and "(b) Route map landmark orientation" in res.stdout
    bad = write_map(tmp_path, '{"landmarks": [\n')
    res = run("route-table", "--map", bad)
    one_error(res, 2, "line 2", command="route-table")
    assert res.stdout == ""


def test_huge_phi_is_reduced_before_radians(tmp_path):
    d = two()
    d["landmarks"][0]["phi_deg"] = 3.6e18
    res = run("route-table", "--map", write_map(tmp_path, d))
    assert res.returncode == 0
    assert res.stdout.splitlines()[-1].split()[2:] == ["0", "deg", "200", "deg"]


# -- undrivable maps refused, marginal ones warned ---------------------------------
def test_theta_g_pointing_away_is_refused(tmp_path):
    d = two(2.0)
    d["routes"] = [{"current": "K", "targets": ["P"], "next": "P", "theta_g_deg": 180},
                   {"current": "P", "targets": ["K"], "next": "K"}]
    one_error(run("mission", "--map", write_map(tmp_path, d), "--from", "K", "--to", "P"), 2,
              "points 180.0 deg away from next landmark 'P'", command="mission")


def test_link_under_another_card_is_refused(tmp_path):
    d = {"landmarks": [{"symbol": s, "x_m": x, "y_m": 0.0, "phi_deg": 0}
                       for s, x in (("A", 0.0), ("B", 2.0), ("C", 4.0))],
         "links": [["A", "B"], ["B", "C"], ["A", "C"]]}
    one_error(run("mission", "--map", write_map(tmp_path, d), "--from", "A", "--to", "C"), 2,
              "link 'A'-'C' passes 0.000 m from landmark 'B'", command="mission")


def test_cards_overlapping_are_refused(tmp_path):
    one_error(run("route-table", "--map", write_map(tmp_path, two(0.05))), 2,
              "overlap on the ceiling", command="route-table")


def test_marginal_leg_needs_force(tmp_path):
    short = "8.000 m long"  # a leg that fails about 2 % of the time in its worst direction
    p = write_map(tmp_path, two(8.0))
    res = run("mission", "--map", p, "--from", "K", "--to", "P")
    one_error(res, 2, short, "--force", command="mission")
    assert res.stdout == ""
    res = run("mission", "--map", p, "--from", "K", "--to", "P", "--force", "--no-progress")
    line = one_error(res, 0, short, command="mission")
    assert line.startswith("ceilnav mission: warning:") and "reached" in res.stdout
    for extra in ([], ["--computed"]):  # a command that does not drive only warns, once
        res = run("route-table", "--map", p, *extra)
        one_error(res, 0, "warning", command="route-table")
    quiet = write_map(tmp_path, two(8.0, accept_marginal_legs=True), "quiet.json")
    res = run("route-table", "--map", quiet)
    assert res.returncode == 0 and res.stderr == ""


# -- exit statuses mean one thing ---------------------------------------------------
def test_mission_exit_statuses(tmp_path):
    res = run_process("mission", "--no-progress")  # the real process's exit status
    assert res.returncode == 0 and res.stderr == "" and ": reached" in res.stdout
    res = run("mission", "--gain", "0.02", "--no-progress")  # a dark room: stops short
    assert res.returncode == 1 and res.stderr == ""
    assert "NOT reached (no_landmark_at_startup)" in res.stdout
    one_error(run("mission", "--to", "Q"), 2, "'Q'", command="mission")
    one_error(run("mission", "--from", "X"), 2, "'X'", command="mission")
    islands = write_map(tmp_path, {
        "landmarks": [{"symbol": "A", "x_m": 0.0, "y_m": 0.0, "phi_deg": 0},
                      {"symbol": "B", "x_m": 2.0, "y_m": 0.0, "phi_deg": 90},
                      {"symbol": "C", "x_m": 0.0, "y_m": 5.0, "phi_deg": 45},
                      {"symbol": "D", "x_m": 2.0, "y_m": 5.0, "phi_deg": 135}],
        "links": [["A", "B"], ["C", "D"]]})
    one_error(run("mission", "--map", islands, "--from", "A", "--to", "D"), 2,
              command="mission")


def test_hand_written_map_json_run(tmp_path):
    res = run("mission", "--map", write_map(tmp_path, two()), "--from", "K", "--to", "P",
              "--seed", "5", "--json")
    assert res.returncode == 0 and res.stderr == ""
    d = json.loads(res.stdout)
    assert d["visited"] == ["K", "P"] and d["reached"] and d["final_position_error_m"] < 0.005


def test_internal_error_is_rc_3_and_one_line():
    code = ("import sys, ceilnav.cli.route_table as rt\n"
            "def boom(*a, **k):\n    raise RuntimeError('simulated bug')\n"
            "rt.load_map = boom\n"
            "from ceilnav.cli import main\nsys.exit(main(['route-table']))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    line = one_error(res, 3, "internal error: RuntimeError: simulated bug",
                     command="route-table")
    assert "error" in line


def test_usage_names_how_it_was_run():
    res = run_process("--help")
    assert res.returncode == 0 and res.stdout.startswith("usage: python -m ceilnav")
    script = "import sys; from ceilnav.cli import main; sys.exit(main())"  # the console script
    res = subprocess.run([sys.executable, "-c", script, "mission", "--help"],
                         capture_output=True, text=True)
    assert res.returncode == 0 and res.stdout.startswith("usage: ceilnav mission")


# -- outputs checked before the work ------------------------------------------------
@pytest.mark.parametrize("flag, value, needle", [
    ("--plot", "{tmp}/", "is a folder"),
    ("--plot", "{tmp}", "is a folder"),
    ("--plot", "{tmp}/missing/p.png", "does not exist"),
    ("--plot", "{tmp}/p.jpg", "unsupported extension '.jpg'"),
    ("--animate", "{tmp}/a.mp4", "unsupported extension '.mp4'"),
    ("--animate", "{tmp}/a.xyz", "expected .gif"),
])
def test_outputs_checked_before_the_run(tmp_path, flag, value, needle):
    res = run("mission", flag, value.format(tmp=tmp_path))
    one_error(res, 2, needle, command="mission")
    assert res.stdout == ""  # nothing ran, nothing printed


def test_plot_without_extension_gets_png(tmp_path):
    res = run("mission", "--map", "corridor", "--from", "A", "--to", "B", "--no-progress",
              "--plot", tmp_path / "noext")
    assert res.returncode == 0 and res.stderr == ""
    assert f"plot: {tmp_path / 'noext.png'}" in res.stdout
    assert (tmp_path / "noext.png").read_bytes().startswith(b"\x89PNG")


def test_print_landmarks_checks(tmp_path):
    one_error(run("print-landmarks", tmp_path / "cards.png"), 2, "expected .pdf",
              command="print-landmarks")
    one_error(run("print-landmarks", tmp_path / "c.pdf", "--symbols", "1122"), 2,
              "12 given more than once", command="print-landmarks")
    line = one_error(run("print-landmarks", tmp_path / "c.pdf", "--symbols", "1a"), 2,
                     "--symbols 1a: a not a card symbol", command="print-landmarks")
    assert "SYMBOLS" not in line and "0123456789ABCDEFGHIJKLMNOPQRSTUVWXYZ" in line
    one_error(run("print-landmarks", tmp_path / "c.pdf", "--paper", "B5"), 2, "--paper",
              command="print-landmarks")
    res = run("print-landmarks", tmp_path / "a3.pdf", "--symbols", "12", "--paper", "A3")
    assert res.returncode == 0 and (tmp_path / "a3.pdf").read_bytes().startswith(b"%PDF")
    assert not (tmp_path / "c.pdf").exists()


def test_print_landmarks_letter_paper_and_marks(tmp_path):
    import re

    res = run("print-landmarks", tmp_path / "l.pdf", "--symbols", "7", "--paper", "letter")
    assert res.returncode == 0 and res.stderr == "" and "Traceback" not in res.stdout
    data = (tmp_path / "l.pdf").read_bytes()
    box = re.findall(rb"/MediaBox\s*\[\s*0\s+0\s+([\d.]+)\s+([\d.]+)\s*\]", data)
    assert [sorted(float(v) for v in b) for b in box] == [[612.0, 792.0]]  # 8.5 x 11 in
    res = run("print-landmarks", tmp_path / "n.pdf", "--symbols", "7", "--no-marks")
    assert res.returncode == 0 and res.stderr == ""
    assert (tmp_path / "n.pdf").stat().st_size < len(data)


def test_print_landmarks_names_a_paper_that_fits(tmp_path, monkeypatch, capsys):
    import ceilnav.landmarks as lm
    from ceilnav.cli import main

    real = lm.cards_page_layout

    def only_a3(design=lm.DEFAULT_DESIGN, paper="A4", **kw):
        if paper != "A3":
            raise ValueError(f"the card does not fit on {paper}")
        return real(design, paper, **kw)

    monkeypatch.setattr(lm, "cards_page_layout", only_a3)
    assert main(["print-landmarks", str(tmp_path / "c.pdf")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "does not fit on A4" in err[0] and "use --paper A3" in err[0]


def test_shipped_maps_by_name():
    res = run("mission", "--map", "corridor", "--from", "A", "--to", "C", "--json")
    assert res.returncode == 0 and json.loads(res.stdout)["visited"] == ["A", "B", "C"]
    res = run("route-table", "--map", "paper")
    assert res.returncode == 0 and "349 deg" in res.stdout


def test_figures_command(tmp_path):
    res = run("figures", "--out", tmp_path, "--only", "kinematics_wheels", "--no-progress")
    assert res.returncode == 0 and (tmp_path / "kinematics_wheels.png").exists()
    one_error(run("figures", "--out", tmp_path, "--only", "no_such_figure"), 2,
              "no_such_figure", "kinematics_frames", command="figures")


# -- the quoted outputs of README.md and docs/ are the outputs ---------------------------------
def test_readme_quoted_outputs_are_current(tmp_path):
    # the commands run in a scratch folder (the survey writes map.json where it runs), which
    # sees the repository's committed results through a link
    (tmp_path / "figures").symlink_to(ROOT / "figures", target_is_directory=True)
    pages = readme.documents(ROOT)
    assert len(pages) > 3 and all(p.exists() for p in pages)
    blocks = {p.name: readme.quoted_outputs(p.read_text(encoding="utf-8")) for p in pages}
    assert [b.args[:1] for b in blocks["README.md"]][:1] == [("mission",)]  # the main command
    assert sum(map(len, blocks.values())) >= 4
    for name, found in blocks.items():
        for b in found:
            assert readme.run_command(b.args, cwd=tmp_path) == b.quoted, (
                f"{name} block for `ceilnav {' '.join(b.args)}` is stale: "
                f"run `python -m ceilnav.cli.readme` to refresh it")


def test_readme_refresh_rewrites_a_stale_block(tmp_path):
    p = tmp_path / "README.md"
    p.write_text("x\n<!-- output of: ceilnav route-table --map paper -->\n```\nold\n```\ny\n")
    assert readme.refresh(p, check=True) == ["ceilnav route-table --map paper"]
    assert "old" in p.read_text()
    assert readme.refresh(p) == ["ceilnav route-table --map paper"]
    assert readme.refresh(p, check=True) == [] and "349 deg" in p.read_text()


def test_summary_pluralises():
    res = SimpleNamespace(start="1", target="2", reached=False, reason="lost", visited=("1",),
                          planned=("1", "2"), time_s=0.1, frames=1, path_length_m=0.0,
                          final_position_error_m=float("nan"), detail="gone", slip_m=None)
    text = format_summary(res)
    assert "1 camera frame," in text and "frames" not in text
    assert "2 camera frames" in format_summary(SimpleNamespace(**{**vars(res), "frames": 2}))


def test_progress_on_stderr_when_not_a_terminal(tmp_path, monkeypatch, capsys):
    # the bar waits PROGRESS_DELAY_S (2 s) before it appears; with no delay it shows at once,
    # on a captured (non-terminal) stderr, and --no-progress silences it
    import matplotlib

    import ceilnav.cli._common as common
    from ceilnav.cli import main

    monkeypatch.setattr(common, "PROGRESS_DELAY_S", 0.0)
    assert main(["mission", "--map", "corridor", "--from", "A", "--to", "B"]) == 0
    captured = capsys.readouterr()
    assert "mission A -> B: " in captured.err and "s simulated" in captured.err
    assert captured.out.startswith("mission A -> B: reached")
    with matplotlib.rc_context():  # the figure style must not leak into later tests
        assert main(["figures", "--out", str(tmp_path), "--only", "kinematics_wheels"]) == 0
    assert "figures: " in capsys.readouterr().err
    assert main(["mission", "--map", "corridor", "--from", "A", "--to", "B",
                 "--no-progress"]) == 0
    assert capsys.readouterr().err == ""


# -- the physics sandbox from the command line ---------------------------------
@pytest.mark.parametrize("floor", ["tile", "carpet"])
def test_mission_on_the_physics_sandbox(floor):
    res = run("mission", "--sim", "physics", "--floor", floor, "--json", "--no-progress")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["reached"] and data["visited"] == ["2", "1", "6", "7"]
    assert data["final_position_error_m"] < 5e-3
    assert len(data["slip_m"]) == 3 and min(data["slip_m"]) > 0
    assert data["lost_steps"] == [0, 0, 0]


def test_ice_is_an_outcome_not_a_crash():
    res = run("mission", "--sim", "physics", "--floor", "ice", "--no-progress")
    assert res.returncode == 1, res.stderr                # stopped short: a real outcome
    assert "NOT reached" in res.stdout and "wheel slip:" in res.stdout
    assert "Traceback" not in res.stderr


def test_a_wet_floor_is_servoed_out_by_slower_retries():
    # a whole wet floor (mu 0.1): the paper's full-speed relative moves slip by about
    # 2 mm whatever their length; from the third move on the guidance halves the speed
    res = run("mission", "--sim", "physics", "--floor", "wet", "--json", "--no-progress")
    assert res.returncode == 0, res.stderr
    data = json.loads(res.stdout)
    assert data["visited"] == ["2", "1", "6", "7"] and data["final_position_error_m"] < 2e-3
    assert min(data["slip_m"]) > 0


def test_trapezoidal_profile_servos_out_low_friction():
    res = run("mission", "--sim", "physics", "--mu", "0.3", "--profile", "trapezoidal",
              "--json", "--no-progress")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["final_position_error_m"] < 5e-3


@pytest.mark.parametrize("args, needle", [
    (["--floor", "wet"], "--floor needs --sim physics"),
    (["--sim", "physics", "--mu", "3"], "--mu"),
    (["--sim", "physics", "--floor", "lava"], "--floor"),
    (["--sim", "physics", "--floor", "tile", "--mu", "0.5"], "not allowed with"),
    (["--sim", "physics", "--wheel-radius-error", "50"], "--wheel-radius-error"),
    (["--sim", "physics", "--payload-offset", "1,2"], "--payload-offset"),
    (["--sim", "physics", "--payload-offset", "0.25,0.25", "--payload-kg", "20"], "tip over"),
    (["--sim", "physics", "--profile", "sine"], "--profile"),
])
def test_physics_flags_are_checked_before_the_run(args, needle):
    one_error(run("mission", *args), 2, needle, command="mission")


@pytest.mark.parametrize("args, needle", [
    (["--gyro"], "--gyro needs --estimator ekf"),
    (["--compass"], "--compass needs --estimator ekf"),
    (["--estimator", "kalman"], "--estimator"),
])
def test_estimation_flags_are_checked_before_the_run(args, needle):
    one_error(run("mission", *args), 2, needle, command="mission")


def test_ekf_aided_mission_in_the_physics_sandbox_reaches_the_target():
    res = run("mission", "--sim", "physics", "--estimator", "ekf", "--gyro", "--json")
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["reached"] and out["visited"] == ["2", "1", "6", "7"]
    assert out["final_position_error_m"] < 0.005  # the paper's 5 mm
    assert out["estimator"] == "EkfEstimator"
    std = out["final_estimate_std"]
    assert len(std) == 3 and all(0 < s < 0.005 for s in std)
    assert out["final_estimate_error_m"] < 3 * math.hypot(std[0], std[1])


def test_ekf_mission_with_compass_on_the_kinematic_simulator_text_summary():
    res = run("mission", "--estimator", "ekf", "--gyro", "--compass")
    assert res.returncode == 0, res.stderr
    assert "reached" in res.stdout and "estimator EkfEstimator: final estimate off by" in res.stdout
